// The image corner path (shaders/layout.h: "bricks in a 3D image") against the hash path and the
// C++ reference, on lavapipe under the validation layer: the bricks hold the hash's values, both
// paths give the same hits, the image path's probe equals the reference, scenes of several ADFs
// read their own bricks, and bricks past the device's 3D-image limit are refused clearly.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "format/gpu_layout.h"
#include "format/octree.h"
#include "gpu/probe.h"
#include "shaders/layout.h"
#include "support.h"
#include "vkadf/build.h"
#include "vkadf/offscreen.h"
#include "vkadf/reconstruct.h"
#include "vkadf/tracer.h"

using namespace vkadf;

namespace {

Adf bunny(Mode mode, int level, Gradients gradients = Gradients::oct16) {
    BuildParams params;
    params.mode = mode;
    params.max_level = level;
    params.gradients = gradients;
    return test::build_mesh_adf(test::sample_mesh(), params);
}

struct Variant {
    Mode mode;
    Gradients gradients;
};
constexpr Variant kVariants[] = {{Mode::trilinear, Gradients::oct16},      {Mode::pseudo_tricubic, Gradients::oct16},
                                 {Mode::tricubic, Gradients::oct16},       {Mode::trilinear_normals, Gradients::oct16},
                                 {Mode::pseudo_tricubic, Gradients::fp16}, {Mode::tricubic, Gradients::fp16}};

// Depth agreement of two frames: pixels where exactly one hits, and the largest |t - t'| over the
// diagonal where both do.
struct Agreement {
    std::size_t hit_miss = 0, both = 0;
    double depth_max = 0.0;
};
Agreement agreement(const Frame& a, const Frame& b, double diag) {
    Agreement r;
    for (std::size_t p = 0; p < a.depth.size(); ++p) {
        const bool ha = std::isfinite(a.depth[p]), hb = std::isfinite(b.depth[p]);
        if (ha != hb) ++r.hit_miss;
        if (!(ha && hb)) continue;
        ++r.both;
        r.depth_max = std::max(r.depth_max, std::fabs(double(a.depth[p]) - double(b.depth[p])) / diag);
    }
    return r;
}

}  // namespace

TEST(CornerImage, TheDeviceTypePicksThePath) {
    EXPECT_EQ(preferred_corner_path(VK_PHYSICAL_DEVICE_TYPE_CPU), CornerPath::hash);
    EXPECT_EQ(preferred_corner_path(VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU), CornerPath::image);
    EXPECT_EQ(preferred_corner_path(VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU), CornerPath::image);
    EXPECT_EQ(preferred_corner_path(VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU), CornerPath::hash);
    EXPECT_TRUE(parse_corner_path("image").ok());
    auto bad = parse_corner_path("texture");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.message().find("hash or image"), std::string::npos) << bad.message();
}

// Every corner of every leaf reads from its brick what the hash gives at its position.
TEST(CornerImage, BricksHoldTheHashValues) {
    for (Variant v : kVariants) {
        const Adf adf = bunny(v.mode, 6, v.gradients);
        auto hash = encode_gpu_layout(adf, CornerPath::hash);
        auto image = encode_gpu_layout(adf, CornerPath::image);
        ASSERT_TRUE(hash && image);
        ASSERT_TRUE(validate(*image).ok()) << validate(*image).message();
        EXPECT_EQ(hash->nodes, image->nodes);
        EXPECT_EQ(hash->entries, image->entries);
        const std::uint32_t n = values_per_corner(v.mode);
        std::size_t checked = 0, differ = 0;
        std::mt19937 rng(7);
        std::uniform_real_distribution<float> u(0.0f, 1.0f);
        for (int s = 0; s < 4000; ++s) {
            const glm::vec3 local(u(rng), u(rng), u(rng));
            const GpuLeaf leaf = gpu_find_leaf(*image, local);
            for (std::uint32_t c = 0; c < 8; ++c) {
                const glm::uvec3 corner(c & 1u, (c >> 1) & 1u, (c >> 2) & 1u);
                const glm::uvec3 p = (leaf.cell + corner) << (layout::MAX_LEVEL - leaf.level);
                float from_hash[8], from_brick[8];
                gpu_corner_values(*hash, gpu_corner_slot(*hash, p), from_hash);
                gpu_brick_values(*image, leaf.brick, (leaf.cell & 1u) + corner, from_brick);
                for (std::uint32_t k = 0; k < n; ++k) differ += from_brick[k] != from_hash[k];
                ++checked;
            }
        }
        EXPECT_EQ(differ, 0u) << to_string(v.mode) << "/" << to_string(v.gradients) << ": of " << checked;
    }
}

// The bar: the same hits (hit/miss 0), depth within 1e-6 of the diagonal. The bricks hold
// the hash slots' words, so the frames are equal bit for bit.
TEST(CornerImage, BothPathsGiveTheSameHits) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    const int size = 128;
    test::Offscreen rig = test::offscreen(*context, size, size);
    ASSERT_TRUE(rig.renderer);
    for (Variant v : kVariants) {
        const Adf adf = bunny(v.mode, 7, v.gradients);
        const double diag = glm::length(adf.bbox_max - adf.bbox_min);
        const Camera camera = orbit_camera(*parse_orbit("orbit:30,20,1.6"), adf.bbox_min, adf.bbox_max);
        Frame frames[2];
        for (CornerPath path : {CornerPath::hash, CornerPath::image}) {
            auto gpu = upload_adf(*context, adf, path);
            ASSERT_TRUE(gpu.ok()) << gpu.message();
            GpuAdf gpu_adf = gpu.value();
            EXPECT_EQ(gpu_adf.corner_path, path);
            TraceOptions options;
            options.soft_shadows = options.ambient_occlusion = false;
            auto frame = rig.renderer->render(gpu_adf, camera, options);
            destroy_gpu_adf(*context, gpu_adf);
            ASSERT_TRUE(frame.ok()) << frame.message();
            frames[int(path)] = std::move(frame.value());
        }
        const Agreement a = agreement(frames[1], frames[0], diag);
        std::printf("%s/%s: image vs hash: %zu pixels hit by one only, %zu by both, depth max %.3g of the diagonal\n",
                    to_string(v.mode), to_string(v.gradients), a.hit_miss, a.both, a.depth_max);
        EXPECT_GT(a.both, std::size_t(size * size / 8));
        EXPECT_EQ(a.hit_miss, 0u) << to_string(v.mode);
        EXPECT_LE(a.depth_max, 1e-6) << to_string(v.mode);
        EXPECT_EQ(frames[1].depth, frames[0].depth) << to_string(v.mode) << ": the same words, the same hits";
        EXPECT_EQ(frames[1].colour, frames[0].colour) << to_string(v.mode);
        EXPECT_EQ(frames[1].normal, frames[0].normal) << to_string(v.mode);
    }
    rig.renderer.reset();
    test::expect_validation_clean(*context);
}

// The image path's probe (the tracer's own descent and cell loading) against the C++ reference
// reconstruction of the same ADF, in surface and empty leaves.
TEST(CornerImage, ProbeEqualsTheReference) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    for (Variant v : kVariants) {
        const Adf adf = bunny(v.mode, 7, v.gradients);
        std::mt19937 rng(42);
        std::uniform_real_distribution<float> u(0.02f, 0.98f);
        std::vector<glm::vec3> points;
        for (int i = 0; i < 8000; ++i)
            points.push_back(glm::vec3(adf.root_min) + glm::vec3(u(rng), u(rng), u(rng)) * float(adf.root_size));
        ProbeResults probed[2];
        for (CornerPath path : {CornerPath::hash, CornerPath::image}) {
            auto gpu = upload_adf(*context, adf, path);
            ASSERT_TRUE(gpu.ok()) << gpu.message();
            GpuAdf gpu_adf = gpu.value();
            auto result = probe_field(*context, gpu_adf, points);
            destroy_gpu_adf(*context, gpu_adf);
            ASSERT_TRUE(result.ok()) << result.message();
            probed[int(path)] = std::move(result.value());
        }
        double worst = 0.0, worst_vs_hash = 0.0, worst_gradient = 0.0;
        std::size_t other_leaf = 0;
        for (std::size_t i = 0; i < points.size(); ++i) {
            const glm::vec3 local = (points[i] - glm::vec3(adf.root_min)) / float(adf.root_size);
            const LeafLookup cell = find_leaf(adf, local);
            // Points on a face may go either way in float: only points well inside are held.
            if (glm::any(glm::lessThan(cell.uvw, glm::vec3(0.02f))) ||
                glm::any(glm::greaterThan(cell.uvw, glm::vec3(0.98f))))
                continue;
            other_leaf += glm::uvec4(std::uint32_t(cell.level), cell.cell) != probed[1].leaf_cells[i];
            glm::vec3 g;
            const float value = sample(adf, points[i], &g);
            const double h = cell.size * adf.root_size;
            const glm::vec4 image = probed[1].values[i], hash = probed[0].values[i];
            worst_vs_hash = std::max(worst_vs_hash, std::fabs(double(image.x) - double(hash.x)) / h);
            worst = std::max(worst, std::fabs(double(value) - double(image.x)) / h);
            worst_gradient = std::max(worst_gradient, double(glm::length(g - glm::vec3(image.y, image.z, image.w))));
        }
        std::printf("%s/%s: image path: max |GPU - C++| %.2g of the cell, gradient %.2g; |image - hash| %.2g\n",
                    to_string(v.mode), to_string(v.gradients), worst, worst_gradient, worst_vs_hash);
        EXPECT_EQ(other_leaf, 0u) << to_string(v.mode);
        // The hash path's bounds over all schemes (test_gpu.cpp: 1.3x what it measured there);
        // this test also holds points in clear and empty leaves.
        EXPECT_LE(worst, 1.22e-6) << to_string(v.mode);
        EXPECT_LE(worst_gradient, 2.0e-6) << to_string(v.mode);
        EXPECT_EQ(worst_vs_hash, 0.0) << to_string(v.mode) << ": the same words, the same values";
    }
    test::expect_validation_clean(*context);
}

// Two ADFs in one GpuAdf on the image path: one brick image, bricks numbered on; each instance
// reads its own ADF's bricks, and the scene looks as it does on the hash path.
TEST(CornerImage, SceneOfTwoAdfsReadsItsOwnBricks) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    const int size = 128;
    test::Offscreen rig = test::offscreen(*context, size, size);
    ASSERT_TRUE(rig.renderer);
    const Adf adfs[2] = {bunny(Mode::pseudo_tricubic, 6), bunny(Mode::pseudo_tricubic, 7)};
    std::vector<TraceInstance> instances;
    for (std::uint32_t i = 0; i < 2; ++i) {
        const glm::dmat4 m = glm::translate(glm::dmat4(1.0), glm::dvec3(0.12 * i, 0.0, 0.0));
        instances.push_back({i, m, i, glm::vec3(1.0f)});
    }
    glm::vec3 lo = adfs[0].bbox_min, hi = adfs[0].bbox_max + glm::vec3(0.12f, 0.0f, 0.0f);
    const Camera camera = orbit_camera(*parse_orbit("orbit:30,20,1.6"), lo, hi);
    const TraceCamera trace = trace_camera(camera, size, size);
    Frame frames[2];
    for (CornerPath path : {CornerPath::hash, CornerPath::image}) {
        auto gpu = upload_adfs(*context, adfs, path);
        ASSERT_TRUE(gpu.ok()) << gpu.message();
        GpuAdf gpu_adf = gpu.value();
        if (path == CornerPath::image) {
            const auto first = encode_gpu_layout(adfs[0], CornerPath::image);
            ASSERT_TRUE(first);
            EXPECT_EQ(gpu_adf.adfs[0].corner_base, 0u);
            EXPECT_EQ(gpu_adf.adfs[1].corner_base, first->brick_count);
        }
        TraceOptions options;
        options.instance = true;
        auto frame = rig.renderer->render(gpu_adf, trace, options, instances);
        destroy_gpu_adf(*context, gpu_adf);
        ASSERT_TRUE(frame.ok()) << frame.message();
        frames[int(path)] = std::move(frame.value());
    }
    std::size_t seen[2] = {0, 0};
    for (std::uint32_t word : frames[1].instance)
        if (layout::instance_target_id(word) < 2) ++seen[layout::instance_target_id(word)];
    EXPECT_GT(seen[0], 100u);
    EXPECT_GT(seen[1], 100u);
    EXPECT_EQ(frames[1].depth, frames[0].depth) << "the same words in both paths";
    EXPECT_EQ(frames[1].instance, frames[0].instance);
    rig.renderer.reset();
    test::expect_validation_clean(*context);
}

// Bricks that cannot fit the device's 3D images: a clear refusal that names the limit and the way
// out, never an image larger than the limit.
TEST(CornerImage, BricksPastTheImageLimitAreRefused) {
    for (std::uint64_t bricks : {1ull, 7ull, 1000ull, 123457ull, 5000000ull}) {
        auto shape = brick_image_shape(bricks, 2048);
        ASSERT_TRUE(shape.ok()) << shape.message();
        const glm::uvec3 e = shape->extent;
        EXPECT_LE(std::max({e.x, e.y, e.z}), 2048u);
        const std::uint64_t per_slice = std::uint64_t(1) << (shape->row_shift_x + shape->row_shift_y);
        EXPECT_GE(per_slice * (e.z / layout::BRICK_SIDE), bricks);
        EXPECT_EQ(e.x, layout::BRICK_SIDE << shape->row_shift_x);
    }
    auto refused = brick_image_shape(1ull << 32, 2048);
    ASSERT_FALSE(refused.ok());
    EXPECT_EQ(refused.error().kind, ErrorKind::limit);
    EXPECT_NE(refused.message().find("maxImageDimension3D"), std::string::npos) << refused.message();
    EXPECT_NE(refused.message().find("--corners hash"), std::string::npos) << refused.message();
    EXPECT_FALSE(brick_image_shape(1, 2).ok());  // not one brick wide
    // On the device: an ADF whose bricks exceed a small limit (as lavapipe's own limit cannot be
    // reached by a test-sized ADF, the shape is checked with the limit a small device would have).
    const Adf adf = bunny(Mode::pseudo_tricubic, 7);
    auto image = encode_gpu_layout(adf, CornerPath::image);
    ASSERT_TRUE(image);
    EXPECT_FALSE(brick_image_shape(image->brick_count, 30).ok());
    // A layout whose bricks do not match its nodes is refused before upload.
    GpuLayout short_bricks = image.value();
    short_bricks.bricks.pop_back();
    EXPECT_FALSE(validate(short_bricks).ok());
    GpuLayout few_bricks = image.value();
    --few_bricks.brick_count;
    EXPECT_FALSE(validate(few_bricks).ok());
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    const std::uint32_t limit = context->properties().limits.maxImageDimension3D;
    std::printf("this device's maxImageDimension3D: %u\n", limit);
    EXPECT_TRUE(brick_image_shape(image->brick_count, limit).ok());
    EXPECT_FALSE(brick_image_shape(std::uint64_t(limit) * limit * limit, limit).ok());
    EXPECT_EQ(preferred_corner_path(*context), CornerPath::hash) << "lavapipe is a CPU device";
    auto gpu = upload_adf(*context, adf);
    ASSERT_TRUE(gpu.ok()) << gpu.message();
    EXPECT_EQ(gpu->corner_path, CornerPath::hash);
    GpuAdf gpu_adf = gpu.value();
    destroy_gpu_adf(*context, gpu_adf);
    test::expect_validation_clean(*context);
}
