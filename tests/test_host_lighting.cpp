// The host-geometry pass (vkadf/host_lighting.h): soft shadows and occlusion from the ADF
// instances onto geometry the host rasterizes itself, here a ground plane whose depth buffer is
// made on the CPU. Held against exact shadow rays (Embree) in the hard-shadow limit, and checked
// for contact occlusion, for the normals it derives from depth, and for bad input.
#include <cmath>
#include <cstring>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "gpu/context_internal.h"
#include "gpu/resources.h"
#include "shaders/layout.h"
#include "support.h"
#include "vkadf/distance.h"
#include "vkadf/host_lighting.h"
#include "vkadf/mesh.h"

using namespace vkadf;

namespace {

constexpr std::uint32_t kSize = 128;
const glm::vec3 kLight = glm::normalize(glm::vec3(0.4f, 1.0f, 0.6f));  // towards the light

// The bunny standing on the plane y = 0 (at the origin), the host's camera above it looking
// down at the plane, the plane's depth buffer as the host's raster would write it.
struct Ground {
    Adf adf;
    std::unique_ptr<DistanceOracle> oracle;
    glm::dmat4 model{1.0};
    glm::mat4 view{1.0f}, projection{1.0f};
    float extent = 0.0f;            // the plane covers |x|, |z| <= extent
    std::vector<float> depth;       // clip z / clip w, 1 where the pixel sees no plane
    std::vector<glm::vec3> points;  // the plane's world point of each pixel
};

Ground make_ground() {
    Ground g;
    BuildParams params;
    params.max_level = 7;
    g.adf = test::build_mesh_adf(test::sample_mesh(), params, &g.oracle);
    const glm::vec3 lo = g.adf.bbox_min, hi = g.adf.bbox_max;
    const float size = glm::length(hi - lo);
    g.model = glm::translate(glm::dmat4(1.0), -glm::dvec3(0.5 * (lo.x + hi.x), lo.y, 0.5 * (lo.z + hi.z)));
    g.extent = 1.5f * size;
    g.view = glm::lookAtRH(glm::vec3(0.3f, 1.6f, 1.4f) * size, glm::vec3(0.0f), glm::vec3(0, 1, 0));
    g.projection = glm::perspectiveRH_ZO(glm::radians(50.0f), 1.0f, 0.01f * size, 10.0f * size);
    g.projection[1][1] *= -1.0f;
    const glm::mat4 vp = g.projection * g.view, inverse = glm::inverse(vp);
    g.depth.assign(kSize * kSize, 1.0f);
    g.points.assign(kSize * kSize, glm::vec3(NAN));
    for (std::uint32_t j = 0; j < kSize; ++j)
        for (std::uint32_t i = 0; i < kSize; ++i) {
            const glm::vec2 ndc = 2.0f * (glm::vec2(i, j) + 0.5f) / float(kSize) - 1.0f;
            glm::vec4 a = inverse * glm::vec4(ndc, 0.0f, 1.0f), b = inverse * glm::vec4(ndc, 1.0f, 1.0f);
            const glm::vec3 near = glm::vec3(a) / a.w, far = glm::vec3(b) / b.w;
            if (!(near.y > 0.0f && far.y < 0.0f)) continue;
            const glm::vec3 p = near + (far - near) * (near.y / (near.y - far.y));
            if (std::abs(p.x) > g.extent || std::abs(p.z) > g.extent) continue;
            const glm::vec4 clip = vp * glm::vec4(p, 1.0f);
            g.depth[j * kSize + i] = clip.z / clip.w;
            g.points[j * kSize + i] = p;
        }
    return g;
}

struct Pass {
    std::unique_ptr<Context> context;
    GpuAdf gpu;
    GpuImage depth, normal, output;
    std::unique_ptr<HostLighting> lighting;
    ~Pass() {
        if (!context) return;
        lighting.reset();
        for (GpuImage* image : {&depth, &normal, &output}) destroy_image(*context, *image);
        destroy_gpu_adf(*context, gpu);
    }
};

// The pass set up on a validated context, the depth (and, if given, normals) uploaded.
void set_up(Pass& pass, const Ground& g, const std::vector<glm::vec4>* normals = nullptr,
            CornerPath corners = CornerPath::hash) {
    pass.context = test::validated_context();
    ASSERT_TRUE(pass.context);
    Context& context = *pass.context;
    auto gpu = upload_adf(context, g.adf, corners);
    ASSERT_TRUE(gpu.ok()) << gpu.message();
    pass.gpu = *gpu;
    auto depth = create_image(context, VK_IMAGE_TYPE_2D, VK_FORMAT_R32_SFLOAT, {kSize, kSize, 1},
                              VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, "test depth");
    ASSERT_TRUE(depth.ok()) << depth.message();
    pass.depth = *depth;
    ASSERT_TRUE(upload_image_3d(context, pass.depth, g.depth.data(), g.depth.size() * sizeof(float)));
    if (normals) {
        auto normal = create_image(context, VK_IMAGE_TYPE_2D, VK_FORMAT_R32G32B32A32_SFLOAT, {kSize, kSize, 1},
                                   VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, "test normals");
        ASSERT_TRUE(normal.ok()) << normal.message();
        pass.normal = *normal;
        ASSERT_TRUE(upload_image_3d(context, pass.normal, normals->data(), normals->size() * sizeof(glm::vec4)));
    }
    auto output = create_image(context, VK_IMAGE_TYPE_2D, VK_FORMAT_R8G8B8A8_UNORM, {kSize, kSize, 1},
                               VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "test light");
    ASSERT_TRUE(output.ok()) << output.message();
    pass.output = *output;
    auto lighting = HostLighting::create(context);
    ASSERT_TRUE(lighting.ok()) << lighting.message();
    pass.lighting = std::move(*lighting);
}

// Runs the pass once; r = shadow, g = occlusion per pixel (bytes).
std::vector<std::uint8_t> run(Pass& pass, const Ground& g, const HostLightingOptions& options,
                              std::span<const TraceInstance> instances) {
    Context& context = *pass.context;
    HostLightingTargets targets;
    targets.width = targets.height = kSize;
    targets.depth = pass.depth.view;
    targets.depth_layout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
    targets.normal = pass.normal.view;
    targets.output = {pass.output.view, VK_FORMAT_R8G8B8A8_UNORM};
    auto binding = pass.lighting->bind(pass.gpu, targets, std::uint32_t(instances.size()));
    EXPECT_TRUE(binding.ok()) << binding.message();
    if (!binding) return {};
    Result<void> recorded = success();
    Result<void> ran = submit_and_wait(context, [&](VkCommandBuffer cmd) {
        image_barrier(cmd, pass.output.image, kImageUndefined, kImageComputeStorageWrite);
        recorded = pass.lighting->record(cmd, *binding, pass.gpu, g.view, g.projection, options, instances);
        image_barrier(cmd, pass.output.image, kImageComputeStorageWrite, kImageTransferSrc);
    });
    EXPECT_TRUE(recorded.ok()) << recorded.message();
    EXPECT_TRUE(ran.ok()) << ran.message();
    std::vector<std::uint8_t> bytes;
    EXPECT_TRUE(read_image_2d(context, pass.output, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, bytes));
    pass.lighting->unbind(*binding);
    return bytes;
}

}  // namespace

// In the hard-shadow limit (a large sharpness: the penumbra shrinks to nothing) the pass says
// shadowed exactly where a shadow ray from the plane towards the light hits the mesh.
TEST(HostLighting, MatchesExactShadowRaysInTheHardShadowLimit) {
    const Ground g = make_ground();
    Pass pass;
    ASSERT_NO_FATAL_FAILURE(set_up(pass, g));
    HostLightingOptions options;
    options.light_direction = kLight;
    options.shadow_sharpness = 1e4f;
    options.ambient_occlusion = false;
    const TraceInstance instance{0, g.model, 7, glm::vec3(1.0f)};
    const std::vector<std::uint8_t> light = run(pass, g, options, std::span(&instance, 1));
    ASSERT_EQ(light.size(), 4u * kSize * kSize);

    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh.ok());
    auto caster = ExactRayCaster::create(*mesh);
    ASSERT_TRUE(caster.ok()) << caster.message();
    const glm::dmat4 to_mesh = glm::inverse(g.model);
    const float offset = 0.01f * 0.05f * float(g.adf.root_size);  // HostLightingOptions' default
    std::size_t plane = 0, agree = 0, shadowed = 0, lit_but_not = 0;
    for (std::size_t p = 0; p < g.points.size(); ++p) {
        if (!(g.depth[p] < 1.0f)) {
            EXPECT_EQ(light[4 * p], 255) << "no geometry: lit";
            continue;
        }
        ++plane;
        const glm::vec3 start = g.points[p] + offset * glm::vec3(0, 1, 0);
        const glm::vec3 origin = glm::vec3(to_mesh * glm::dvec4(start, 1.0));
        const bool exact = std::isfinite(caster.value()->intersect(origin, kLight).t);
        const bool gpu = light[4 * p] < 128;
        agree += exact == gpu;
        shadowed += exact;
        lit_but_not += gpu && !exact;
    }
    const double agreement = double(agree) / double(plane);
    std::printf(
        "host lighting, hard-shadow limit: %zu plane pixels, %zu in shadow, agreement %.4f "
        "(%zu shadowed only by the ADF)\n",
        plane, shadowed, agreement, lit_but_not);
    ASSERT_GT(plane, kSize * kSize / 2);
    EXPECT_GT(shadowed, plane / 50) << "the shadow must be there to be compared";
    EXPECT_GE(agreement, 0.99) << "the issue's goal: >= 99% of the host's pixels";
    test::expect_validation_clean(*pass.context);
}

// Occlusion darkens the plane where the bunny stands on it and nowhere far from it; derived
// normals (from depth) give the same factors as the plane's own normals.
TEST(HostLighting, OccludesNearContactOnlyAndDerivesNormalsFromDepth) {
    const Ground g = make_ground();
    const std::vector<glm::vec4> up(kSize * kSize, glm::vec4(0, 1, 0, 0));
    HostLightingOptions options;
    options.light_direction = kLight;
    const TraceInstance instance{0, g.model, 7, glm::vec3(1.0f)};
    std::vector<std::uint8_t> derived, given;
    {
        Pass pass;
        ASSERT_NO_FATAL_FAILURE(set_up(pass, g));
        derived = run(pass, g, options, std::span(&instance, 1));
        test::expect_validation_clean(*pass.context);
    }
    {
        Pass pass;
        ASSERT_NO_FATAL_FAILURE(set_up(pass, g, &up));
        given = run(pass, g, options, std::span(&instance, 1));
        test::expect_validation_clean(*pass.context);
    }
    ASSERT_EQ(derived.size(), given.size());
    ASSERT_FALSE(derived.empty());
    const float radius = vkadf::layout::OCCLUSION_RADIUS * float(g.adf.root_size);
    const glm::vec3 lo = glm::vec3(g.model * glm::dvec4(glm::dvec3(g.adf.bbox_min), 1.0));
    const glm::vec3 hi = glm::vec3(g.model * glm::dvec4(glm::dvec3(g.adf.bbox_max), 1.0));
    std::size_t far = 0, far_open = 0, near = 0, same = 0, plane = 0;
    double near_sum = 0.0;
    for (std::size_t p = 0; p < g.points.size(); ++p) {
        if (!(g.depth[p] < 1.0f)) continue;
        ++plane;
        same += std::abs(int(derived[4 * p + 1]) - int(given[4 * p + 1])) <= 2 &&
                std::abs(int(derived[4 * p]) - int(given[4 * p])) <= 2;
        const glm::vec3 q = g.points[p];
        const float gap = glm::length(glm::max(glm::max(lo - q, q - hi), glm::vec3(0.0f)));
        if (gap > 2.0f * radius) {
            ++far;
            far_open += given[4 * p + 1] == 255;
        } else if (gap == 0.0f) {
            ++near;
            near_sum += given[4 * p + 1] / 255.0;
        }
    }
    std::printf(
        "host lighting, occlusion: %zu far pixels (%zu open), %zu under the bunny's box (mean %.3f); "
        "derived vs given normals: %zu of %zu pixels within 2/255\n",
        far, far_open, near, near ? near_sum / double(near) : 0.0, same, plane);
    ASSERT_GT(far, 100u);
    ASSERT_GT(near, 20u);
    EXPECT_EQ(far_open, far) << "nothing within the radius: open";
    EXPECT_LT(near_sum / double(near), 0.9) << "contact occlusion under the bunny";
    EXPECT_GE(double(same) / double(plane), 0.98);
}

// Two instances: the second one's shadow appears where the first alone cast none, and the pass
// takes the instances of the frame, not of the trace.
TEST(HostLighting, EveryInstanceCastsItsShadow) {
    const Ground g = make_ground();
    Pass pass;
    ASSERT_NO_FATAL_FAILURE(set_up(pass, g));
    HostLightingOptions options;
    options.light_direction = kLight;
    options.ambient_occlusion = false;
    const double shift = 0.6 * g.extent;
    const TraceInstance first{0, g.model, 1, glm::vec3(1.0f)};
    // Non-uniformly scaled: traced conservatively in its own root units like the tracer's.
    const TraceInstance second{
        0,
        glm::scale(glm::translate(glm::dmat4(1.0), glm::dvec3(-shift, 0.0, -shift)), glm::dvec3(1.0, 0.6, 1.3)) *
            g.model,
        2, glm::vec3(1.0f)};
    const TraceInstance both[] = {first, second};
    const std::vector<std::uint8_t> one = run(pass, g, options, std::span(&first, 1));
    const std::vector<std::uint8_t> two = run(pass, g, options, both);
    ASSERT_EQ(one.size(), two.size());
    std::size_t darker = 0, lighter = 0;
    for (std::size_t p = 0; p < g.points.size(); ++p) {
        darker += two[4 * p] + 8 < one[4 * p];
        lighter += two[4 * p] > one[4 * p] + 1;
    }
    std::printf("host lighting, two instances: %zu pixels darker than with one, %zu lighter\n", darker, lighter);
    EXPECT_GT(darker, 50u);
    EXPECT_EQ(lighter, 0u) << "another instance only takes light away";
    test::expect_validation_clean(*pass.context);
}

// The corners read from the hash or from the 3D image of bricks are the same words, so the
// factors are the same bytes on both paths.
TEST(HostLighting, BothCornerPathsGiveTheSameFactors) {
    const Ground g = make_ground();
    HostLightingOptions options;
    options.light_direction = kLight;
    const TraceInstance instance{0, g.model, 7, glm::vec3(1.0f)};
    std::vector<std::uint8_t> light[2];
    for (CornerPath path : {CornerPath::hash, CornerPath::image}) {
        Pass pass;
        ASSERT_NO_FATAL_FAILURE(set_up(pass, g, nullptr, path));
        light[std::size_t(path)] = run(pass, g, options, std::span(&instance, 1));
        test::expect_validation_clean(*pass.context);
    }
    ASSERT_FALSE(light[0].empty());
    EXPECT_EQ(light[0], light[1]);
}

TEST(HostLighting, RefusesBadInput) {
    const Ground g = make_ground();
    Pass pass;
    ASSERT_NO_FATAL_FAILURE(set_up(pass, g));
    HostLightingOptions bad;
    bad.light_direction = glm::vec3(NAN, 1, 0);
    EXPECT_FALSE(validate(bad));
    bad = {};
    bad.light_direction = glm::vec3(0.0f);
    EXPECT_FALSE(validate(bad));
    bad = {};
    bad.shadow_sharpness = 0.0f;
    EXPECT_FALSE(validate(bad));
    bad = {};
    bad.occlusion_radius = -1.0f;
    EXPECT_FALSE(validate(bad));
    EXPECT_TRUE(validate(HostLightingOptions{}));

    HostLightingTargets targets;
    targets.width = targets.height = kSize;
    targets.depth = pass.depth.view;
    targets.depth_layout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
    targets.output = {pass.output.view, VK_FORMAT_R32_SFLOAT};
    auto wrong_format = pass.lighting->bind(pass.gpu, targets);
    EXPECT_FALSE(wrong_format.ok());
    targets.output.format = VK_FORMAT_R8G8B8A8_UNORM;
    targets.depth = VK_NULL_HANDLE;
    EXPECT_FALSE(pass.lighting->bind(pass.gpu, targets).ok());
    targets.depth = pass.depth.view;
    EXPECT_FALSE(pass.lighting->bind(GpuAdf{}, targets).ok()) << "an ADF that is not uploaded";
    auto binding = pass.lighting->bind(pass.gpu, targets, 1);
    ASSERT_TRUE(binding.ok()) << binding.message();
    // Bad instances and cameras are refused before anything is recorded.
    const TraceInstance singular{0, glm::dmat4(0.0), 0, glm::vec3(1.0f)};
    const TraceInstance wrong_adf{3, glm::dmat4(1.0), 0, glm::vec3(1.0f)};
    const TraceInstance fine{0, g.model, 0, glm::vec3(1.0f)};
    const TraceInstance two[] = {fine, fine};
    Result<void> results[5] = {success(), success(), success(), success(), success()};
    ASSERT_TRUE(submit_and_wait(*pass.context, [&](VkCommandBuffer cmd) {
        results[0] = pass.lighting->record(cmd, *binding, pass.gpu, g.view, g.projection, {}, std::span(&singular, 1));
        results[1] = pass.lighting->record(cmd, *binding, pass.gpu, g.view, g.projection, {}, std::span(&wrong_adf, 1));
        results[2] = pass.lighting->record(cmd, *binding, pass.gpu, g.view, g.projection, {}, two);
        results[3] = pass.lighting->record(cmd, *binding, pass.gpu, g.view, glm::mat4(0.0f), {}, std::span(&fine, 1));
        results[4] = pass.lighting->record(cmd, *binding, pass.gpu, g.view, g.projection, {}, {});
    }));
    for (const Result<void>& r : results) EXPECT_FALSE(r.ok());
    std::printf("refused: %s | %s | %s | %s | %s\n", results[0].message().c_str(), results[1].message().c_str(),
                results[2].message().c_str(), results[3].message().c_str(), results[4].message().c_str());
    pass.lighting->unbind(*binding);
    test::expect_validation_clean(*pass.context);
}
