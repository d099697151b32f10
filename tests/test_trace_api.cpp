// The embedding side of the tracer: cameras given as the host's matrices, model transforms,
// the hardware-depth output, optional targets.
#include <cmath>
#include <cstring>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "gpu/context_internal.h"
#include "gpu/frame_plan.h"
#include "support.h"
#include "vkadf/adf.h"
#include "vkadf/build.h"
#include "vkadf/exact_render.h"
#include "vkadf/offscreen.h"
#include "vkadf/tracer.h"

using namespace vkadf;

namespace {

struct Scene {
    std::unique_ptr<Context> context;
    std::unique_ptr<Tracer> tracer;
    std::unique_ptr<OffscreenRenderer> renderer;
    Adf adf;
    GpuAdf gpu;
    ~Scene() {
        renderer.reset();
        tracer.reset();
        if (context) destroy_gpu_adf(*context, gpu);
    }
};

constexpr int kSize = 96;

std::unique_ptr<Scene> make_scene() {
    auto scene = std::make_unique<Scene>();
    auto mesh = load_gltf(test::sample_mesh());
    EXPECT_TRUE(mesh.ok());
    auto oracle = DistanceOracle::create(mesh.value());
    BuildParams params;
    params.max_level = 6;
    auto adf = build_adf(*oracle.value(), params);
    EXPECT_TRUE(adf.ok());
    scene->adf = std::move(adf.value());
    scene->context = test::validated_context();
    if (!scene->context) return nullptr;
    auto gpu = upload_adf(*scene->context, scene->adf);
    EXPECT_TRUE(gpu.ok()) << gpu.message();
    scene->gpu = gpu.value();
    auto tracer = Tracer::create(*scene->context);
    EXPECT_TRUE(tracer.ok()) << tracer.message();
    scene->tracer = std::move(tracer.value());
    auto renderer = OffscreenRenderer::create(*scene->context, *scene->tracer, kSize, kSize);
    EXPECT_TRUE(renderer.ok()) << renderer.message();
    scene->renderer = std::move(renderer.value());
    return scene;
}

Camera orbit(const Adf& adf) { return orbit_camera(*parse_orbit("orbit:30,20,1.6"), adf.bbox_min, adf.bbox_max); }

glm::mat4 vulkan_projection(const Camera& camera, float aspect, float near, float far) {
    glm::mat4 p = glm::perspectiveRH_ZO(glm::radians(camera.fov_degrees), aspect, near, far);
    p[1][1] *= -1.0f;
    return p;
}

}  // namespace

TEST(TraceApi, HostMatricesGiveTheSameImageAsTheOrbitCamera) {
    auto scene = make_scene();
    ASSERT_TRUE(scene);
    const Camera camera = orbit(scene->adf);
    auto reference = scene->renderer->render(scene->gpu, camera, TraceOptions{});
    ASSERT_TRUE(reference.ok()) << reference.message();
    const glm::mat4 view = glm::lookAtRH(camera.eye, camera.target, camera.up);
    auto from_matrices = trace_camera(view, vulkan_projection(camera, 1.0f, 0.1f, 1000.0f));
    ASSERT_TRUE(from_matrices.ok()) << from_matrices.message();
    auto frame = scene->renderer->render(scene->gpu, from_matrices.value(), TraceOptions{});
    ASSERT_TRUE(frame.ok()) << frame.message();
    std::size_t hits = 0, differ = 0;
    double worst = 0.0;  // relative depth difference
    for (std::size_t p = 0; p < frame->depth.size(); ++p) {
        const bool a = std::isfinite(frame->depth[p]), b = std::isfinite(reference->depth[p]);
        differ += a != b;
        if (a && b) {
            ++hits;
            worst = std::max(worst, double(std::fabs(frame->depth[p] - reference->depth[p])) / reference->depth[p]);
        }
    }
    std::printf("host matrices: %zu pixels hit in both, %zu differ, depth within %.3g (relative)\n", hits, differ,
                worst);
    // Measured: 1,711 pixels hit in both, none differ, depth within 3.1e-6 (float rounding of
    // the two cameras' rays).
    EXPECT_GT(hits, 1660u);
    EXPECT_EQ(differ, 0u);
    EXPECT_LT(worst, 4.1e-6);
    EXPECT_FALSE(trace_camera(glm::mat4(0.0f), glm::mat4(1.0f)).ok());
    test::expect_validation_clean(*scene->context);
}

TEST(TraceApi, ModelTransformMovesTheAdfRigidly) {
    auto scene = make_scene();
    ASSERT_TRUE(scene);
    const Camera camera = orbit(scene->adf);
    auto reference = scene->renderer->render(scene->gpu, camera, TraceOptions{});
    ASSERT_TRUE(reference.ok());
    // Move, turn and double the model, and the camera with it: the picture stays, the
    // depths double and the normals turn.
    glm::mat4 model = glm::translate(glm::mat4(1.0f), glm::vec3(3.0f, -1.0f, 2.0f));
    model = glm::rotate(model, 0.7f, glm::normalize(glm::vec3(0.3f, 1.0f, -0.2f)));
    model = glm::scale(model, glm::vec3(2.0f));
    Camera moved = camera;
    moved.eye = glm::vec3(model * glm::vec4(camera.eye, 1.0f));
    moved.target = glm::vec3(model * glm::vec4(camera.target, 1.0f));
    moved.up = glm::normalize(glm::vec3(model * glm::vec4(camera.up, 0.0f)));
    auto frame =
        scene->renderer->render(scene->gpu, trace_camera(moved, kSize, kSize), TraceOptions{}, nullptr, true, model);
    ASSERT_TRUE(frame.ok()) << frame.message();
    const glm::mat3 rotation = glm::mat3(model) / 2.0f;
    std::size_t compared = 0, differ = 0;
    double worst_depth = 0.0, worst_normal = 0.0;  // relative depth difference, 1 - cos(angle)
    for (std::size_t p = 0; p < frame->depth.size(); ++p) {
        const bool a = std::isfinite(frame->depth[p]), b = std::isfinite(reference->depth[p]);
        differ += a != b;
        if (!a || !b) continue;
        ++compared;
        worst_depth = std::max(
            worst_depth, double(std::fabs(frame->depth[p] - 2.0f * reference->depth[p])) / (2.0 * reference->depth[p]));
        worst_normal =
            std::max(worst_normal, 1.0 - double(glm::dot(frame->normal[p], rotation * reference->normal[p])));
    }
    std::printf(
        "model transform: %zu pixels hit in both, %zu differ, depth within %.3g (relative), normals within "
        "1 - cos = %.3g\n",
        compared, differ, worst_depth, worst_normal);
    // Measured: 1,711 compared, none differ, depth within 3.0e-6, normals within 2.4e-7.
    EXPECT_GT(compared, 1660u);
    EXPECT_EQ(differ, 0u);
    EXPECT_LT(worst_depth, 3.9e-6);
    EXPECT_LT(worst_normal, 3.1e-7);
    // A transform that flattens the ADF: refused (shears and non-uniform scales render: test_scene).
    auto flattened = scene->renderer->render(scene->gpu, trace_camera(camera, kSize, kSize), TraceOptions{}, nullptr,
                                             true, glm::scale(glm::mat4(1.0f), glm::vec3(1.0f, 0.0f, 1.0f)));
    EXPECT_FALSE(flattened.ok());
    test::expect_validation_clean(*scene->context);
}

TEST(TraceApi, HardwareDepthIsTheProjectedHitPoint) {
    auto scene = make_scene();
    ASSERT_TRUE(scene);
    const Camera camera = orbit(scene->adf);
    const TraceCamera tc = trace_camera(camera, kSize, kSize);
    TraceOptions options;
    options.hw_depth = true;
    auto frame = scene->renderer->render(scene->gpu, tc, options);
    ASSERT_TRUE(frame.ok()) << frame.message();
    const RayFrame rays = ray_frame(camera, kSize, kSize);
    std::size_t hits = 0;
    double worst_hw = 0.0;
    for (int j = 0; j < kSize; ++j)
        for (int i = 0; i < kSize; ++i) {
            const std::size_t p = std::size_t(j) * kSize + i;
            if (!std::isfinite(frame->depth[p])) {
                EXPECT_EQ(frame->hw_depth[p], 1.0f);
                continue;
            }
            ++hits;
            const glm::vec3 hit = rays.origin + frame->depth[p] * ray_direction(rays, i, j, kSize, kSize);
            const glm::vec4 clip = tc.view_projection * glm::vec4(hit, 1.0f);
            worst_hw = std::max(worst_hw, double(std::fabs(frame->hw_depth[p] - clip.z / clip.w)));
            EXPECT_GT(frame->hw_depth[p], 0.0f);
            EXPECT_LT(frame->hw_depth[p], 1.0f);
        }
    std::printf("hardware depth: %zu hits, within %.3g of the projected hit point\n", hits, worst_hw);
    // Measured: 1,711 hits, within 1.8e-7.
    EXPECT_GT(hits, 1660u);
    EXPECT_LT(worst_hw, 2.3e-7);
    test::expect_validation_clean(*scene->context);
}

TEST(TraceApi, OnlyTheColourTargetIsRequired) {
    auto scene = make_scene();
    ASSERT_TRUE(scene);
    TraceTargets targets;
    EXPECT_FALSE(scene->tracer->bind(scene->gpu, targets).ok());  // no colour view
    test::expect_validation_clean(*scene->context);
}

// Soft shadows and ambient occlusion only ever darken, and do darken the knot where its tube
// passes under itself.
TEST(TraceApi, ShadowsAndOcclusionDarkenWhereTheKnotCoversItself) {
    VKADF_REQUIRE_SHARED();
    auto mesh = load_gltf(test::shared_mesh("knot"));
    ASSERT_TRUE(mesh.ok());
    auto oracle = DistanceOracle::create(mesh.value());
    BuildParams params;
    params.max_level = 6;
    auto adf = build_adf(*oracle.value(), params);
    ASSERT_TRUE(adf.ok());
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto gpu = upload_adf(*context, adf.value());
    ASSERT_TRUE(gpu.ok());
    GpuAdf gpu_adf = gpu.value();
    {
        auto tracer = Tracer::create(*context);
        ASSERT_TRUE(tracer.ok());
        auto renderer = OffscreenRenderer::create(*context, *tracer.value(), kSize, kSize);
        ASSERT_TRUE(renderer.ok());
        const Camera camera = orbit(adf.value());
        TraceOptions plain, effects;
        effects.soft_shadows = effects.ambient_occlusion = true;
        auto a = renderer.value()->render(gpu_adf, camera, plain);
        auto b = renderer.value()->render(gpu_adf, camera, effects);
        ASSERT_TRUE(a.ok() && b.ok());
        std::size_t darker = 0, brighter = 0;
        for (std::size_t p = 0; p < a->depth.size(); ++p) {
            if (!std::isfinite(a->depth[p])) continue;
            const int da = a->colour[4 * p], db = b->colour[4 * p];
            darker += db < da - 8;
            brighter += db > da + 1;
        }
        std::printf("knot: %zu pixels darker with shadows and occlusion, %zu brighter\n", darker, brighter);
        // Measured 162 (207 with the occlusion from 5 distances along the normal, which also
        // darkened the tube's small relief; 1,762 while it read half an empty leaf's side in
        // empty leaves, which darkened most of the surface: tests/test_effects.cpp).
        EXPECT_GT(darker, 120u);
        EXPECT_EQ(brighter, 0u);
    }
    destroy_gpu_adf(*context, gpu_adf);
    test::expect_validation_clean(*context);
}

// Vulkan may hand out the same handle values again after a destroy: an offscreen renderer
// (or a host) must never trace a new upload through a binding made for an old one.
TEST(TraceApi, ANewUploadIsNeverTracedThroughAStaleBinding) {
    auto scene = make_scene();
    ASSERT_TRUE(scene);
    const Camera camera = orbit(scene->adf);
    auto first = scene->renderer->render(scene->gpu, camera, TraceOptions{});
    ASSERT_TRUE(first.ok()) << first.message();
    for (Mode mode : {Mode::trilinear, Mode::tricubic, Mode::pseudo_tricubic}) {
        destroy_gpu_adf(*scene->context, scene->gpu);
        auto mesh = load_gltf(test::sample_mesh());
        auto oracle = DistanceOracle::create(mesh.value());
        BuildParams params;
        params.mode = mode;
        params.max_level = 5;
        auto adf = build_adf(*oracle.value(), params);
        ASSERT_TRUE(adf.ok());
        auto gpu = upload_adf(*scene->context, adf.value());
        ASSERT_TRUE(gpu.ok());
        scene->gpu = gpu.value();
        auto frame = scene->renderer->render(scene->gpu, camera, TraceOptions{});
        ASSERT_TRUE(frame.ok()) << to_string(mode) << ": " << frame.message();
    }
    test::expect_validation_clean(*scene->context);
}

// Tile culling traces only the tiles whose rays can reach the ADF's box and writes misses
// elsewhere: every output must be the image of tracing every tile, bit for bit, whatever the
// camera: in the middle, in a corner, cut by the image edge, from inside the box, looking away.
TEST(TraceApi, TileCullingChangesNoPixel) {
    auto scene = make_scene();
    ASSERT_TRUE(scene);
    const Camera centred = orbit(scene->adf);
    const glm::vec3 centre = 0.5f * (scene->adf.bbox_min + scene->adf.bbox_max);
    const float diagonal = glm::length(scene->adf.bbox_max - scene->adf.bbox_min);
    std::vector<Camera> cameras = {centred};
    Camera corner = centred;  // the model in the lower right of the image
    corner.target = centre + glm::normalize(glm::cross(centred.eye - centre, centred.up)) * 0.45f * diagonal +
                    centred.up * 0.3f * diagonal;
    cameras.push_back(corner);
    Camera edge = centred;  // half the model outside the image
    edge.target = centre + glm::normalize(glm::cross(centred.up, centred.eye - centre)) * 0.6f * diagonal;
    cameras.push_back(edge);
    Camera inside = centred;  // the eye inside the box: every tile is traced
    inside.eye = centre + glm::vec3(0.0f, 0.0f, 0.05f * diagonal);
    cameras.push_back(inside);
    Camera away = centred;  // the model behind the eye: no tile is traced
    away.target = 2.0f * centred.eye - centre;
    cameras.push_back(away);
    Camera far = centred;  // a few pixels
    far.eye = centre + 30.0f * (centred.eye - centre);
    cameras.push_back(far);

    TraceOptions culled;
    culled.stats = true;
    TraceOptions everything = culled;
    everything.cull_tiles = false;
    std::size_t hits_seen = 0, work_saved = 0;
    for (std::size_t c = 0; c < cameras.size(); ++c) {
        // The steps heat map colours misses too (the misses-only variant has that colour
        // converted at compile time, the tracer at run time).
        TraceOptions heat_culled = culled, heat_everything = everything;
        heat_culled.view = heat_everything.view = View::steps_heatmap;
        auto heat_a = scene->renderer->render(scene->gpu, cameras[c], heat_culled);
        auto heat_b = scene->renderer->render(scene->gpu, cameras[c], heat_everything);
        ASSERT_TRUE(heat_a.ok() && heat_b.ok()) << heat_a.message() << heat_b.message();
        EXPECT_EQ(heat_a->colour, heat_b->colour) << "camera " << c << ", steps heat map";

        auto a = scene->renderer->render(scene->gpu, cameras[c], culled);
        auto b = scene->renderer->render(scene->gpu, cameras[c], everything);
        ASSERT_TRUE(a.ok() && b.ok()) << a.message() << b.message();
        EXPECT_EQ(a->colour, b->colour) << "camera " << c;
        std::size_t depth_differs = 0, normal_differs = 0;
        for (std::size_t p = 0; p < a->depth.size(); ++p) {
            depth_differs += std::memcmp(&a->depth[p], &b->depth[p], sizeof(float)) != 0;
            normal_differs += a->normal[p] != b->normal[p];
            hits_seen += std::isfinite(a->depth[p]);
            // A culled pixel does no work at all; a traced one at least as much as before.
            EXPECT_LE(a->stats[p], b->stats[p]);
            work_saved += a->stats[p] < b->stats[p];
        }
        EXPECT_EQ(depth_differs, 0u) << "camera " << c;
        EXPECT_EQ(normal_differs, 0u) << "camera " << c;
    }
    // Measured: 12,570 hit pixels, 1,531 rays spared (some culled rays did walk cells before;
    // most miss the root cube, or the instance's box in the tracer's BVH, anyway).
    EXPECT_GT(hits_seen, 12190u);
    EXPECT_GT(work_saved, 1485u);
    std::printf("tile culling: %zu hit pixels compared, %zu rays spared\n", hits_seen, work_saved);
    test::expect_validation_clean(*scene->context);
}

// The tile list is dispatched in runs of at most maxComputeWorkGroupCount[0] workgroups
// (65535 on lavapipe): an image of 257 x 256 tiles needs two dispatches for the traced tiles
// (culling off) or for the misses (culling on, the model a few pixels wide). Every pixel must
// still be written exactly once, the same either way.
TEST(TraceApi, TileListsLongerThanOneDispatchCoverEveryPixel) {
    auto scene = make_scene();
    ASSERT_TRUE(scene);
    const std::uint32_t width = 257 * 8, height = 256 * 8;
    ASSERT_GT(std::uint64_t(width / 8) * (height / 8),
              std::uint64_t(scene->context->properties().limits.maxComputeWorkGroupCount[0]));
    auto renderer = OffscreenRenderer::create(*scene->context, *scene->tracer, width, height);
    ASSERT_TRUE(renderer.ok()) << renderer.message();
    Camera camera = orbit(scene->adf);
    const glm::vec3 centre = 0.5f * (scene->adf.bbox_min + scene->adf.bbox_max);
    camera.eye = centre + 40.0f * (camera.eye - centre);  // the model in the middle, small
    TraceOptions culled;
    culled.normal = false;
    TraceOptions everything = culled;
    everything.cull_tiles = false;
    auto a = renderer.value()->render(scene->gpu, camera, culled);
    auto b = renderer.value()->render(scene->gpu, camera, everything);
    ASSERT_TRUE(a.ok() && b.ok()) << a.message() << b.message();
    std::size_t unwritten = 0, hits = 0;
    for (std::size_t p = 0; p < a->depth.size(); ++p) {
        unwritten += a->colour[4 * p + 3] != 255;  // every pixel, hit or miss, has alpha 1
        hits += std::isfinite(a->depth[p]);
    }
    EXPECT_EQ(unwritten, 0u);
    EXPECT_GT(hits, 0u);
    EXPECT_EQ(a->colour, b->colour);
    EXPECT_EQ(0, std::memcmp(a->depth.data(), b->depth.data(), a->depth.size() * sizeof(float)));
    renderer.value().reset();
    test::expect_validation_clean(*scene->context);
}

// A telephoto view from far away: the eye 40 diagonals out, a 1-degree field of view. Ray
// parameters then reach ~60 root sides, where a float step of 1e-6 past a cell face rounds
// away and rays used to stall at the first face they met (and miss). The tracer counts t from
// where the ray enters the root cube; the picture must match exact ray casting as a near one does.
TEST(TraceApi, FarEyeWithNarrowFieldOfViewMatchesExactRayCasting) {
    auto scene = make_scene();
    ASSERT_TRUE(scene);
    Orbit far = *parse_orbit("orbit:30,20,40");
    const Camera camera = orbit_camera(far, scene->adf.bbox_min, scene->adf.bbox_max, 1.0f);
    auto frame = scene->renderer->render(scene->gpu, camera, TraceOptions{});
    ASSERT_TRUE(frame.ok()) << frame.message();
    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh.ok());
    auto caster = ExactRayCaster::create(mesh.value());
    ASSERT_TRUE(caster.ok()) << caster.message();
    auto exact = render_exact(*caster.value(), camera, kSize, kSize);
    ASSERT_TRUE(exact.ok()) << exact.message();
    auto c = compare_frames(frame.value(), exact.value(), glm::length(scene->adf.bbox_max - scene->adf.bbox_min));
    ASSERT_TRUE(c.ok()) << c.message();
    std::printf("far eye: %zu pixels hit in both, hit/miss disagreement %.3g, depth p99 %.3g\n", c->both_hit,
                c->hit_miss_disagreement, c->depth_error_p99);
    // Measured: 4,611 pixels hit in both, hit/miss 1.95e-3 (18 pixels; level 6, a coarse ADF),
    // depth p99 1.3e-3. A flipped y-tangent in the shader's value (an error of 0.33 of a cell)
    // measured 1.055% hit/miss.
    EXPECT_GT(c->both_hit, 4470u);
    EXPECT_LT(c->hit_miss_disagreement, 2.5e-3);
    EXPECT_LT(c->depth_error_p99, 1.7e-3);
    test::expect_validation_clean(*scene->context);
}

// Rays along an axis whose origin lies on cell planes: an odd-sized image looking straight down
// -z from the root's centre line, so the middle column's rays have d.x = 0 exactly and start at
// x = 1/2 in root units, a plane of every level (and the middle row's, d.y = 0 at y = 1/2 too).
// 1/d is infinite there and (plane - o) is 0: the slab tests must not see 0 * inf = NaN
// (safe_inverse in shaders/numerics.glsl). The picture must match exact ray casting.
TEST(TraceApi, AxisAlignedRaysFromCellPlanesMatchExactRayCasting) {
    auto scene = make_scene();
    ASSERT_TRUE(scene);
    constexpr int kOdd = 97;
    const GpuAdfInfo& root = scene->gpu.adfs[0];
    // The world eye whose root-unit eye (as the tracer computes it) is exactly (1/2, 1/2, z).
    Camera camera;
    camera.fov_degrees = 40.0f;
    camera.up = glm::vec3(0.0f, 1.0f, 0.0f);
    camera.eye = glm::vec3(root.root_min + glm::dvec3(0.5, 0.5, 2.5) * root.root_size);
    const TraceInstance identity{0, glm::dmat4(1.0), 0, glm::vec3(1.0f)};
    for (int axis = 0; axis < 2; ++axis) {
        for (int tries = 0; tries < 64; ++tries) {
            camera.target = camera.eye - glm::vec3(0.0f, 0.0f, 1.0f);
            auto plan = plan_instances(scene->gpu, trace_camera(camera, kOdd, kOdd), std::span(&identity, 1));
            ASSERT_TRUE(plan.ok()) << plan.message();
            const float e = plan->cameras[0].eye[axis];
            if (e == 0.5f) break;
            camera.eye[axis] = std::nextafter(camera.eye[axis], e < 0.5f ? 1e30f : -1e30f);
        }
    }
    camera.target = camera.eye - glm::vec3(0.0f, 0.0f, 1.0f);
    auto plan = plan_instances(scene->gpu, trace_camera(camera, kOdd, kOdd), std::span(&identity, 1));
    ASSERT_TRUE(plan.ok());
    const RayCamera& local = plan->cameras[0];
    ASSERT_EQ(local.eye.x, 0.5f);
    ASSERT_EQ(local.eye.y, 0.5f);
    ASSERT_EQ(local.forward.x, 0.0f);
    ASSERT_EQ(local.forward.y, 0.0f);
    ASSERT_EQ(local.up.x, 0.0f);
    ASSERT_EQ(local.right.y, 0.0f);

    auto renderer = OffscreenRenderer::create(*scene->context, *scene->tracer, kOdd, kOdd);
    ASSERT_TRUE(renderer.ok()) << renderer.message();
    auto frame = renderer.value()->render(scene->gpu, camera, TraceOptions{});
    ASSERT_TRUE(frame.ok()) << frame.message();
    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh.ok());
    auto caster = ExactRayCaster::create(mesh.value());
    ASSERT_TRUE(caster.ok()) << caster.message();
    auto exact = render_exact(*caster.value(), camera, kOdd, kOdd);
    ASSERT_TRUE(exact.ok()) << exact.message();
    const float diagonal = glm::length(scene->adf.bbox_max - scene->adf.bbox_min);
    auto c = compare_frames(frame.value(), exact.value(), diagonal);
    ASSERT_TRUE(c.ok()) << c.message();
    // The middle column and row, pixel by pixel: the rays on the planes.
    std::size_t line_hits = 0, line_disagree = 0, line_far = 0;
    for (int i = 0; i < kOdd; ++i)
        for (std::size_t p : {std::size_t(i) * kOdd + kOdd / 2, std::size_t(kOdd / 2) * kOdd + i}) {
            const bool gpu_hit = std::isfinite(frame->depth[p]), exact_hit = std::isfinite(exact->depth[p]);
            line_disagree += gpu_hit != exact_hit;
            if (gpu_hit && exact_hit) {
                ++line_hits;
                line_far += std::fabs(frame->depth[p] - exact->depth[p]) > 5e-3f * diagonal;
            }
        }
    std::printf(
        "axis-aligned: %zu pixels hit in both, hit/miss %.3g, depth p99 %.3g; on the planes %zu hits, "
        "%zu disagree, %zu far\n",
        c->both_hit, c->hit_miss_disagreement, c->depth_error_p99, line_hits, line_disagree, line_far);
    // Measured: 2,881 pixels hit in both, hit/miss 9.6e-4, depth p99 1.55e-3; on the planes 109
    // hits, none disagreeing.
    EXPECT_GT(c->both_hit, 2700u);
    EXPECT_LT(c->hit_miss_disagreement, 2.5e-3);
    EXPECT_LT(c->depth_error_p99, 2e-3);
    EXPECT_GT(line_hits, 60u);
    EXPECT_LE(line_disagree, 2u);  // a silhouette pixel of the coarse (level 6) ADF at most
    EXPECT_EQ(line_far, 0u);
    test::expect_validation_clean(*scene->context);
}

// Limits a smaller device has, reached by lowering them on this one (Context::Internals): each
// is a clear ErrorKind::limit, or work split so that the result is the same.
TEST(TraceApi, DeviceLimitsAreCheckedOrWorkIsSplit) {
    auto scene = make_scene();
    ASSERT_TRUE(scene);
    Context& context = *scene->context;
    VkPhysicalDeviceLimits& limits = Context::Internals::limits(context);
    const VkPhysicalDeviceLimits saved = limits;

    limits.maxTexelBufferElements = 1000;  // fewer than the corner slots
    auto refused = upload_adf(context, scene->adf);
    ASSERT_FALSE(refused.ok());
    EXPECT_EQ(refused.error().kind, ErrorKind::limit);
    EXPECT_NE(refused.message().find("maxTexelBufferElements"), std::string::npos) << refused.message();
    limits = saved;

    limits.maxPerStageDescriptorStorageImages = 4;  // the spec's minimum; the tracer binds 6
    auto no_tracer = Tracer::create(context);
    ASSERT_FALSE(no_tracer.ok());
    EXPECT_EQ(no_tracer.error().kind, ErrorKind::limit);
    EXPECT_NE(no_tracer.message().find("maxPerStageDescriptorStorageImages"), std::string::npos) << no_tracer.message();
    limits = saved;

    // Dispatches of a few workgroups, or of a few ray steps: the same image as one dispatch.
    const Camera camera = orbit(scene->adf);
    TraceOptions options;
    options.stats = true;
    auto whole = scene->renderer->render(scene->gpu, camera, options);
    ASSERT_TRUE(whole.ok()) << whole.message();
    limits.maxComputeWorkGroupCount[0] = 7;
    auto few_groups = scene->renderer->render(scene->gpu, camera, options);
    limits = saved;
    context.internals().max_dispatch_ray_steps = 64 * 256 * 5;  // five tiles of 256 steps
    auto few_steps = scene->renderer->render(scene->gpu, camera, options);
    context.internals().max_dispatch_ray_steps = std::uint64_t(1) << 30;
    ASSERT_TRUE(few_groups.ok() && few_steps.ok()) << few_groups.message() << few_steps.message();
    for (const Frame* split : {&few_groups.value(), &few_steps.value()}) {
        EXPECT_EQ(split->colour, whole->colour);
        EXPECT_EQ(std::memcmp(split->depth.data(), whole->depth.data(), whole->depth.size() * sizeof(float)), 0);
        EXPECT_EQ(split->stats, whole->stats);
    }
    test::expect_validation_clean(context);
}
