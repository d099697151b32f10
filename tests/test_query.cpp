// GPU batch distance queries (vkadf/query.h) against their C++ reference, on lavapipe, with the
// validation layer (synchronization validation on) watching: one ADF of each reconstruction, and
// a scene of several instances (similar, non-uniformly scaled, mirrored), at points near the
// surface, anywhere in the root cube, outside it and far away; and what hostile calls get.
#include <cmath>
#include <cstring>
#include <cstdio>
#include <random>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "analytic.h"
#include "gpu/context_internal.h"
#include "gpu/frame_plan.h"
#include "gpu/resources.h"
#include "support.h"
#include "vkadf/build.h"
#include "vkadf/query.h"

using namespace vkadf;

namespace {

Adf bunny(Mode mode, int level) {
    BuildParams params;
    params.mode = mode;
    params.max_level = level;
    params.max_error = 1e-3;
    return test::build_mesh_adf(test::mesh_path("bunny"), params);
}

Adf sphere(Mode mode, int level) {
    auto oracle = test::sphere_oracle(glm::dvec3(0.2, -0.1, 0.3), 0.7);
    BuildParams params;
    params.mode = mode;
    params.max_level = level;
    auto adf = build_adf(*oracle, params);
    EXPECT_TRUE(adf) << adf.message();
    return std::move(adf.value());
}

// Points of an ADF's space: near its surface (within two finest cells, found by the reference),
// anywhere in the root cube, around it (up to half a root side out) and far away.
std::vector<glm::dvec3> adf_points(const Adf& adf, std::size_t per_kind, std::mt19937& rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double root = adf.root_size, cell = root / double(1u << adf.max_level);
    std::vector<glm::dvec3> points;
    for (std::size_t near = 0; near < per_kind;) {
        const glm::dvec3 p = adf.root_min + root * glm::dvec3(u(rng), u(rng), u(rng));
        if (std::fabs(sample(adf, glm::vec3(p))) > 2.0 * cell) continue;
        points.push_back(p);
        ++near;
    }
    for (std::size_t i = 0; i < per_kind; ++i)
        points.push_back(adf.root_min + root * glm::dvec3(u(rng), u(rng), u(rng)));
    for (std::size_t i = 0; i < per_kind; ++i)
        points.push_back(adf.root_min + root * (glm::dvec3(u(rng), u(rng), u(rng)) * 2.0 - 0.5));
    for (std::size_t i = 0; i < per_kind / 10; ++i)
        points.push_back(adf.root_min + root * (glm::dvec3(u(rng), u(rng), u(rng)) * 200.0 - 100.0));
    return points;
}

// The gradients' difference, as a fraction of their length: 1.3x the most measured (9.0e-6, the
// scene; 2.3e-6 for one ADF).
constexpr double kGradientBound = 1.2e-5;

// Float rounding of the distance itself, which far from the surface outgrows any fraction of a
// cell: 4 ulp of it.
constexpr double kDistanceUlps = 4.0 * 1.19e-7;

struct Agreement {
    double near = 0.0;      // max |GPU - C++| of the distance over the finest cell size (world),
                            // within 2 finest cells of the surface
    double value = 0.0;     // max |GPU - C++| / (1e-5 finest cells + kDistanceUlps |distance|), all points
    double gradient = 0.0;  // max |GPU - C++| of the gradient, over the reference gradient's length
    std::size_t nan_mismatches = 0;
};

// finest_cell(i): the finest cell size (world units) of point i's nearest instance.
template <typename FinestCell>
Agreement compare(const std::vector<glm::vec4>& gpu, const std::vector<glm::vec4>& reference, FinestCell finest) {
    Agreement a;
    for (std::size_t i = 0; i < gpu.size(); ++i) {
        if (std::isnan(reference[i].x)) {
            a.nan_mismatches +=
                !(std::isnan(gpu[i].x) && std::isnan(gpu[i].y) && std::isnan(gpu[i].z) && std::isnan(gpu[i].w));
            continue;
        }
        const double finest_cell = finest(i);
        const double e = std::fabs(double(gpu[i].x) - double(reference[i].x)), d = std::fabs(reference[i].x);
        if (d <= 2.0 * finest_cell) a.near = std::max(a.near, e / finest_cell);
        a.value = std::max(a.value, e / (1e-5 * finest_cell + kDistanceUlps * d));
        const glm::dvec3 g(gpu[i].y, gpu[i].z, gpu[i].w), r(reference[i].y, reference[i].z, reference[i].w);
        const double ge = glm::length(g - r) / std::max(glm::length(r), 1e-30);
        a.gradient = std::max(a.gradient, ge);
    }
    return a;
}

std::vector<glm::vec3> to_float(const std::vector<glm::dvec3>& points) {
    std::vector<glm::vec3> out;
    for (const glm::dvec3& p : points) out.push_back(glm::vec3(p));
    return out;
}

}  // namespace

// One ADF, placed by the identity, of each reconstruction: near the surface the GPU's distance
// is within 1e-5 of the finest cell size of the reference (measured: 0 trilinear, 1.0e-6 the
// others), elsewhere within that plus 4 ulp of the distance (far away a float distance rounds by
// more than 1e-5 of a cell); the gradient within kGradientBound; NaN and infinite coordinates give
// NaN.
TEST(Query, OneAdfOfEveryModeMatchesTheReference) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto query = Query::create(*context);
    ASSERT_TRUE(query) << query.message();
    for (Mode mode : {Mode::trilinear, Mode::pseudo_tricubic, Mode::tricubic}) {
        const Adf adf = bunny(mode, 7);
        std::mt19937 rng(7);
        std::vector<glm::vec3> points = to_float(adf_points(adf, 3000, rng));
        const float nan = std::nanf(""), inf = HUGE_VALF;
        for (glm::vec3 p : {glm::vec3(nan, 0.0f, 0.0f), glm::vec3(0.0f, 0.0f, inf), glm::vec3(-inf, nan, 1.0f)})
            points.push_back(p);
        auto gpu = upload_adf(*context, adf);
        ASSERT_TRUE(gpu) << gpu.message();
        GpuAdf gpu_adf = gpu.value();
        const TraceInstance instance{};
        auto queried = query_points(*context, *query.value(), gpu_adf, std::span(&instance, 1), points);
        destroy_gpu_adf(*context, gpu_adf);
        ASSERT_TRUE(queried) << queried.message();
        auto reference = query_reference(std::span(&adf, 1), std::span(&instance, 1), points);
        ASSERT_TRUE(reference) << reference.message();
        const double cell = adf.root_size / double(1u << adf.max_level);
        const Agreement a = compare(*queried, *reference, [&](std::size_t) { return cell; });
        std::printf(
            "%s: %zu points, max |GPU - C++| near the surface %.3g of the finest cell, elsewhere %.3g of "
            "the bound, gradient %.3g\n",
            to_string(mode), points.size(), a.near, a.value, a.gradient);
        EXPECT_EQ(a.nan_mismatches, 0u) << to_string(mode);
        EXPECT_LE(a.near, 1e-5) << to_string(mode);
        EXPECT_LE(a.value, 1.0) << to_string(mode);
        EXPECT_LE(a.gradient, kGradientBound) << to_string(mode);
    }
}

// Both corner paths (the hash and the 3D image of bricks) decode the same corner words, so the
// query reads the same results from either, bit for bit, for every reconstruction.
TEST(Query, BothCornerPathsGiveTheSameResults) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto query = Query::create(*context);
    ASSERT_TRUE(query) << query.message();
    for (Mode mode : {Mode::trilinear, Mode::pseudo_tricubic, Mode::tricubic}) {
        const Adf adf = bunny(mode, 6);
        std::mt19937 rng(11);
        const std::vector<glm::vec3> points = to_float(adf_points(adf, 2000, rng));
        const TraceInstance instance{};
        std::vector<glm::vec4> results[2];
        for (CornerPath path : {CornerPath::hash, CornerPath::image}) {
            auto gpu = upload_adf(*context, adf, path);
            ASSERT_TRUE(gpu) << gpu.message();
            GpuAdf gpu_adf = gpu.value();
            auto queried = query_points(*context, *query.value(), gpu_adf, std::span(&instance, 1), points);
            destroy_gpu_adf(*context, gpu_adf);
            ASSERT_TRUE(queried) << queried.message();
            results[std::size_t(path)] = *queried;
        }
        ASSERT_EQ(results[0].size(), results[1].size());
        EXPECT_EQ(std::memcmp(results[0].data(), results[1].data(), results[0].size() * sizeof(glm::vec4)), 0)
            << to_string(mode);
    }
    test::expect_validation_clean(*context);
}

// The query's four modules (points from a storage buffer or a texel view, each for one instance
// without the BVH walk or for more with it) give the same bits, distance and gradient: one bunny
// alone, and the same bunny with a copy farther from every point (1e5 away) than the bunny is.
TEST(Query, EveryModuleGivesTheSameBits) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    const Adf adf = bunny(Mode::pseudo_tricubic, 6);
    auto gpu = upload_adf(*context, adf);
    ASSERT_TRUE(gpu) << gpu.message();
    GpuAdf gpu_adf = gpu.value();
    auto made = Query::create(*context, {{query_kind(gpu_adf)}});
    ASSERT_TRUE(made) << made.message();
    EXPECT_TRUE(made.value()->prepared(query_kind(gpu_adf)));
    std::mt19937 rng(5);
    std::vector<glm::vec3> xyz = to_float(adf_points(adf, 1500, rng));
    xyz.push_back(glm::vec3(std::nanf(""), 0.0f, 0.0f));
    xyz.push_back(glm::vec3(0.0f, HUGE_VALF, 0.0f));
    const std::size_t n = xyz.size();
    auto points =
        create_host_buffer(*context, n * kQueryPointBytes,
                           VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT, "points");
    auto results = create_host_buffer(*context, n * kQueryResultBytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "results");
    ASSERT_TRUE(points && results);
    for (std::size_t i = 0; i < n; ++i) static_cast<glm::vec4*>(points->mapped)[i] = glm::vec4(xyz[i], 0.0f);
    const TraceInstance alone{0, glm::dmat4(1.0), 0, glm::vec3(1.0f)};
    const TraceInstance far{0, glm::translate(glm::dmat4(1.0), glm::dvec3(1e5, 0.0, 0.0)), 1, glm::vec3(1.0f)};
    const std::vector<TraceInstance> pair = {alone, far};
    auto run = [&](bool texel_view, std::span<const TraceInstance> instances) {
        std::vector<glm::vec4> got;
        const QueryBuffers buffers{points->buffer.buffer, n * kQueryPointBytes, results->buffer.buffer,
                                   n * kQueryResultBytes, texel_view};
        auto bound = made.value()->bind(gpu_adf, buffers, 2);
        EXPECT_TRUE(bound) << bound.message();
        if (!bound) return got;
        EXPECT_EQ(bound->point_texels != VK_NULL_HANDLE, texel_view);
        Result<void> recorded = success();
        Result<void> ran = submit_and_wait(*context, [&](VkCommandBuffer cmd) {
            recorded = made.value()->record(cmd, *bound, gpu_adf, instances, n);
            buffer_barrier(cmd, results->buffer.buffer, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                           VK_ACCESS_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
        });
        EXPECT_TRUE(ran && recorded);
        const auto* mapped = static_cast<const glm::vec4*>(results->mapped);
        got.assign(mapped, mapped + n);
        made.value()->unbind(*bound);
        return got;
    };
    const std::vector<glm::vec4> expected = run(false, std::span(&alone, 1));
    ASSERT_EQ(expected.size(), n);
    EXPECT_TRUE(std::isfinite(expected[0].x));
    EXPECT_TRUE(std::isnan(expected[n - 2].x) && std::isnan(expected[n - 1].w));
    for (bool texel_view : {false, true})
        for (std::size_t count : {std::size_t(1), std::size_t(2)}) {
            const std::vector<glm::vec4> got = run(texel_view, std::span(pair).first(count));
            ASSERT_EQ(got.size(), n);
            EXPECT_EQ(std::memcmp(got.data(), expected.data(), n * sizeof(glm::vec4)), 0)
                << "points " << (texel_view ? "through a texel view" : "in a storage buffer") << ", " << count
                << " instance(s)";
        }
    destroy_host_buffer(*context, points.value());
    destroy_host_buffer(*context, results.value());
    destroy_gpu_adf(*context, gpu_adf);
    test::expect_validation_clean(*context);
}

// Several instances of two ADFs: a bunny as it is, a bunny turned and scaled by 1.5, a sphere
// scaled 0.5, 1.2, 0.8 (its distances a lower bound through the smallest singular value) and a
// mirrored sphere. The nearest instance decides; the GPU's BVH walk passes over boxes farther
// than the best, the reference over bounding boxes: the same results, wherever a point comes in
// the order of the points.
TEST(Query, SceneOfSeveralInstancesMatchesTheReference) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    const std::vector<Adf> adfs = {bunny(Mode::pseudo_tricubic, 7), sphere(Mode::pseudo_tricubic, 6)};
    glm::dmat4 turned = glm::translate(glm::dmat4(1.0), glm::dvec3(0.6, 0.1, -0.2));
    turned = glm::scale(glm::rotate(turned, 0.9, glm::normalize(glm::dvec3(1.0, 2.0, 0.5))), glm::dvec3(1.5));
    const glm::dmat4 stretched =
        glm::scale(glm::translate(glm::dmat4(1.0), glm::dvec3(-0.7, 0.0, 0.3)), glm::dvec3(0.5, 1.2, 0.8));
    const glm::dmat4 mirrored =
        glm::scale(glm::translate(glm::dmat4(1.0), glm::dvec3(0.2, -0.9, 0.1)), glm::dvec3(-0.4, 0.4, 0.4));
    const std::vector<TraceInstance> instances = {
        {0, glm::dmat4(1.0), 0, glm::vec3(1.0f)},
        {0, turned, 1, glm::vec3(1.0f)},
        {1, stretched, 2, glm::vec3(1.0f)},
        {1, mirrored, 3, glm::vec3(1.0f)},
    };
    std::mt19937 rng(11);
    std::vector<glm::dvec3> world;
    std::vector<double> finest_cells;  // in world units, by the least stretch of the instance's map
    for (const TraceInstance& instance : instances) {
        const Adf& adf = adfs[instance.adf];
        for (const glm::dvec3& p : adf_points(adf, 1500, rng))
            world.push_back(glm::dvec3(instance.transform * glm::dvec4(p, 1.0)));
        finest_cells.push_back(double(least_world_per_root(instance.transform, adf.root_min, adf.root_size)) /
                               double(1u << adf.max_level));
    }
    const std::vector<glm::vec3> points = to_float(world);
    auto uploaded = upload_adfs(*context, adfs);
    ASSERT_TRUE(uploaded) << uploaded.message();
    GpuAdf gpu_adf = uploaded.value();
    auto query = Query::create(*context, {{query_kind(gpu_adf)}});
    ASSERT_TRUE(query) << query.message();
    auto queried = query_points(*context, *query.value(), gpu_adf, instances, points);
    // query_points sends a scene's points in Morton order and puts the results back: points that
    // are not finite go first, and still get NaN in their own places.
    std::vector<glm::vec3> odd = points;
    odd.insert(odd.begin() + 7, glm::vec3(std::nanf(""), 0.0f, 0.0f));
    odd.push_back(glm::vec3(0.0f, -HUGE_VALF, 0.0f));
    auto odd_queried = query_points(*context, *query.value(), gpu_adf, instances, odd);
    destroy_gpu_adf(*context, gpu_adf);
    ASSERT_TRUE(queried) << queried.message();
    ASSERT_TRUE(odd_queried) << odd_queried.message();
    ASSERT_EQ(odd_queried->size(), points.size() + 2);
    for (std::size_t i = 0, j = 0; i < odd.size(); ++i) {
        const glm::vec4 got = (*odd_queried)[i];
        if (i == 7 || i + 1 == odd.size()) {
            EXPECT_TRUE(std::isnan(got.x) && std::isnan(got.y) && std::isnan(got.z) && std::isnan(got.w)) << i;
            continue;
        }
        EXPECT_EQ(std::memcmp(&got, &(*queried)[j++], sizeof(glm::vec4)), 0) << i;
    }
    std::vector<std::uint32_t> nearest;
    auto reference = query_reference(adfs, instances, points, &nearest);
    ASSERT_TRUE(reference) << reference.message();
    std::vector<std::size_t> nearest_count(instances.size(), 0);
    for (std::uint32_t k : nearest) ++nearest_count[k];
    for (std::size_t k = 0; k < instances.size(); ++k) EXPECT_GT(nearest_count[k], 1000u) << k;
    const Agreement a = compare(*queried, *reference, [&](std::size_t i) { return finest_cells[nearest[i]]; });
    std::printf(
        "%zu instances, %zu points: max |GPU - C++| near the surface %.3g of the finest cell, elsewhere "
        "%.3g of the bound, gradient %.3g\n",
        instances.size(), points.size(), a.near, a.value, a.gradient);
    EXPECT_LE(a.near, 1e-5);
    EXPECT_LE(a.value, 1.0);
    EXPECT_LE(a.gradient, kGradientBound);
    // The stretched sphere's gradient is the lower bound's: not a unit vector.
    std::size_t nearest_stretched = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
        const double length = glm::length(glm::vec3((*reference)[i].y, (*reference)[i].z, (*reference)[i].w));
        nearest_stretched += length < 0.9;
    }
    EXPECT_GT(nearest_stretched, 0u);
}

// The host's own command buffer: two queries into one command buffer through one binding (the
// second's instance update waits for the first's reads), split into dispatches of 5 workgroups;
// count 0 records nothing; and every hostile call is an error that records nothing.
TEST(Query, RecordsIntoTheHostsCommandBufferAndRefusesHostileCalls) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    const Adf adf = sphere(Mode::trilinear, 5);
    auto gpu = upload_adf(*context, adf);
    ASSERT_TRUE(gpu) << gpu.message();
    GpuAdf gpu_adf = gpu.value();
    auto made = Query::create(*context, {{query_kind(gpu_adf)}, 2});
    ASSERT_TRUE(made) << made.message();
    Query& query = *made.value();
    constexpr std::size_t n = 1000;
    auto points = create_host_buffer(*context, n * kQueryPointBytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "points");
    auto results = create_host_buffer(*context, n * kQueryResultBytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "results");
    ASSERT_TRUE(points && results);
    std::vector<glm::vec3> xyz(n);
    for (std::size_t i = 0; i < n; ++i) {
        xyz[i] = glm::vec3(-1.0f + 2.0f * float(i) / n, 0.1f, 0.2f);
        static_cast<glm::vec4*>(points->mapped)[i] = glm::vec4(xyz[i], 0.0f);
    }
    const QueryBuffers buffers{points->buffer.buffer, n * kQueryPointBytes, results->buffer.buffer,
                               n * kQueryResultBytes};
    auto bound = query.bind(gpu_adf, buffers, 2);
    ASSERT_TRUE(bound) << bound.message();
    QueryBinding binding = bound.value();
    EXPECT_EQ(binding.max_points, n);

    const TraceInstance near{0, glm::dmat4(1.0), 0, glm::vec3(1.0f)};
    const TraceInstance moved{0, glm::translate(glm::dmat4(1.0), glm::dvec3(5.0, 0.0, 0.0)), 1, glm::vec3(1.0f)};
    const std::vector<TraceInstance> both = {moved, near};
    VkPhysicalDeviceLimits& limits = Context::Internals::limits(*context);
    const std::uint32_t device_groups = limits.maxComputeWorkGroupCount[0];
    limits.maxComputeWorkGroupCount[0] = 5;
    Result<void> first = success(), second = success(), empty = success();
    Result<void> run = submit_and_wait(*context, [&](VkCommandBuffer cmd) {
        first = query.record(cmd, binding, gpu_adf, std::span(&moved, 1), n);
        buffer_barrier(cmd, results->buffer.buffer, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                       VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT);
        second = query.record(cmd, binding, gpu_adf, both, n);
        empty = query.record(cmd, binding, gpu_adf, both, 0);
        buffer_barrier(cmd, results->buffer.buffer, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    });
    limits.maxComputeWorkGroupCount[0] = device_groups;
    ASSERT_TRUE(run) << run.message();
    ASSERT_TRUE(first && second && empty);
    auto reference = query_reference(std::span(&adf, 1), both, xyz);
    ASSERT_TRUE(reference);
    const auto* got = static_cast<const glm::vec4*>(results->mapped);
    const double cell = adf.root_size / double(1u << adf.max_level);
    double worst = 0.0;
    for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, std::fabs(double(got[i].x - (*reference)[i].x)) / cell);
    EXPECT_LE(worst, 1e-5);

    // Hostile: too many points, too many instances, a bad ADF index or transform, another
    // ADF, too small or too large buffers, too many bindings.
    auto record_error = [&](std::span<const TraceInstance> instances, std::uint64_t count) {
        Result<void> r = success();
        EXPECT_TRUE(submit_and_wait(
            *context, [&](VkCommandBuffer cmd) { r = query.record(cmd, binding, gpu_adf, instances, count); }));
        return r.ok() ? std::string() : r.message();
    };
    EXPECT_NE(record_error(both, n + 1).find("buffers hold 1000"), std::string::npos);
    const std::vector<TraceInstance> three = {near, near, near};
    EXPECT_NE(record_error(three, n).find("at most 2"), std::string::npos);
    TraceInstance bad = near;
    bad.adf = 1;
    EXPECT_NE(record_error(std::span(&bad, 1), n).find("names ADF 1"), std::string::npos);
    bad = near;
    bad.transform = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 0.0, 1.0));
    EXPECT_NE(record_error(std::span(&bad, 1), n).find("singular"), std::string::npos);
    bad.transform[1][1] = std::nan("");
    EXPECT_NE(record_error(std::span(&bad, 1), n).find("finite"), std::string::npos);
    GpuAdf other = gpu_adf;
    other.upload_id += 1000;
    Result<void> wrong_adf = query.record(VK_NULL_HANDLE, binding, other, both, n);
    EXPECT_FALSE(wrong_adf);
    QueryBuffers small = buffers;
    small.points_bytes = 8;
    EXPECT_FALSE(query.bind(gpu_adf, small));
    QueryBuffers huge = buffers;
    huge.results_bytes = VkDeviceSize(context->properties().limits.maxStorageBufferRange) + 16;
    auto too_large = query.bind(gpu_adf, huge);
    ASSERT_FALSE(too_large);
    EXPECT_EQ(too_large.error().kind, ErrorKind::limit);
    EXPECT_FALSE(query.bind(gpu_adf, QueryBuffers{}));
    // Through a texel view the points buffer holds at most maxTexelBufferElements points.
    const std::uint32_t device_texels = limits.maxTexelBufferElements;
    limits.maxTexelBufferElements = n - 1;
    QueryBuffers viewed = buffers;
    viewed.points_texel_view = true;
    auto too_many_texels = query.bind(gpu_adf, viewed);
    limits.maxTexelBufferElements = device_texels;
    ASSERT_FALSE(too_many_texels);
    EXPECT_EQ(too_many_texels.error().kind, ErrorKind::limit);
    EXPECT_NE(too_many_texels.message().find("points_texel_view"), std::string::npos) << too_many_texels.message();
    auto second_binding = query.bind(gpu_adf, buffers);
    ASSERT_TRUE(second_binding);
    auto third_binding = query.bind(gpu_adf, buffers);
    EXPECT_FALSE(third_binding);
    query.unbind(second_binding.value());
    EXPECT_EQ(query.live_bindings(), 1u);
    auto none = query_points(*context, query, gpu_adf, both, {});
    ASSERT_TRUE(none);
    EXPECT_TRUE(none->empty());

    query.unbind(binding);
    destroy_host_buffer(*context, points.value());
    destroy_host_buffer(*context, results.value());
    destroy_gpu_adf(*context, gpu_adf);
}
