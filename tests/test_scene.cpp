// Scenes on the GPU: several ADFs in one GpuAdf, many instances of them in one trace
// (shaders/layout.h, "Scenes"). The nearest hit over all instances must be what exact ray casting
// of the flattened scene gives, each ADF must read as it reads alone, moving one instance may
// change only its own pixels, and bad instances are refused before anything is recorded.
#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <random>
#include <set>
#include <string>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "gpu/context_internal.h"
#include "gpu/frame_plan.h"
#include "gpu/resources.h"
#include "shaders/layout.h"
#include "support.h"
#include "vkadf/analytic.h"
#include "vkadf/exact_render.h"
#include "vkadf/offscreen.h"
#include "vkadf/tracer.h"

using namespace vkadf;

namespace {

constexpr std::uint32_t kSize = 128;

struct Gpu {
    std::unique_ptr<Context> context;
    std::unique_ptr<Tracer> tracer;
    std::unique_ptr<OffscreenRenderer> renderer;
    std::deque<GpuAdf> uploads;  // references to them stay valid
    ~Gpu() {
        renderer.reset();
        tracer.reset();
        for (GpuAdf& g : uploads) destroy_gpu_adf(*context, g);
    }
};

std::unique_ptr<Gpu> make_gpu(std::uint32_t size = kSize) {
    auto gpu = std::make_unique<Gpu>();
    gpu->context = test::validated_context();
    if (!gpu->context) return nullptr;
    auto tracer = Tracer::create(*gpu->context);
    EXPECT_TRUE(tracer) << tracer.message();
    if (!tracer) return nullptr;
    gpu->tracer = std::move(tracer.value());
    auto renderer = OffscreenRenderer::create(*gpu->context, *gpu->tracer, size, size);
    EXPECT_TRUE(renderer) << renderer.message();
    if (!renderer) return nullptr;
    gpu->renderer = std::move(renderer.value());
    return gpu;
}

GpuAdf& upload(Gpu& gpu, std::span<const Adf> adfs) {
    auto uploaded = upload_adfs(*gpu.context, adfs);
    EXPECT_TRUE(uploaded) << uploaded.message();
    gpu.uploads.push_back(uploaded ? std::move(uploaded.value()) : GpuAdf{});
    return gpu.uploads.back();
}

Adf bunny(int level) {
    BuildParams params;
    params.max_level = level;
    return test::build_mesh_adf(test::sample_mesh(), params);
}

Adf sphere(int level) {
    auto oracle = make_sphere_oracle(glm::dvec3(0.2, -0.1, 0.3), 0.7);
    EXPECT_TRUE(oracle);
    BuildParams params;
    params.max_level = level;
    auto adf = build_adf(*oracle.value(), params);
    EXPECT_TRUE(adf) << adf.message();
    return std::move(adf.value());
}

// The instances' meshes in world space, as one mesh: what exact ray casting sees.
Mesh flatten(const Mesh& mesh, std::span<const TraceInstance> instances) {
    Mesh out;
    for (const TraceInstance& instance : instances) {
        const std::uint32_t base = std::uint32_t(out.positions.size());
        for (const glm::vec3& p : mesh.positions)
            out.positions.push_back(glm::vec3(instance.transform * glm::dvec4(glm::dvec3(p), 1.0)));
        // A mirror turns the winding, and with it the exact caster's normals: turn it back.
        const bool mirrored = glm::determinant(glm::dmat3(instance.transform)) < 0.0;
        for (const glm::uvec3& t : mesh.triangles)
            out.triangles.push_back(mirrored ? glm::uvec3(t.x, t.z, t.y) + base : t + base);
    }
    out.bbox_min = out.bbox_max = out.positions[0];
    for (const glm::vec3& p : out.positions) {
        out.bbox_min = glm::min(out.bbox_min, p);
        out.bbox_max = glm::max(out.bbox_max, p);
    }
    out.source = "flattened scene";
    return out;
}

FrameComparison against_exact(Gpu& gpu, const GpuAdf& adf, std::span<const TraceInstance> instances, const Mesh& mesh,
                              const Camera& camera, std::uint32_t size = kSize) {
    const Mesh world = flatten(mesh, instances);
    auto caster = ExactRayCaster::create(world);
    EXPECT_TRUE(caster) << caster.message();
    auto exact = render_exact(*caster.value(), camera, int(size), int(size));
    EXPECT_TRUE(exact) << exact.message();
    auto frame = gpu.renderer->render(adf, trace_camera(camera, size, size), TraceOptions{}, instances);
    EXPECT_TRUE(frame) << frame.message();
    auto c = compare_frames(frame.value(), exact.value(), glm::length(world.bbox_max - world.bbox_min));
    EXPECT_TRUE(c) << c.message();
    return c.value();
}

glm::dmat4 place(glm::dvec3 at, double angle, glm::dvec3 axis, double scale) {
    glm::dmat4 m = glm::translate(glm::dmat4(1.0), at);
    m = glm::rotate(m, angle, glm::normalize(axis));
    return glm::scale(m, glm::dvec3(scale));
}

// Twelve instances of ADF 0 in a grid, each turned and scaled at random, some placed through a
// parent transform.
std::vector<TraceInstance> twelve_turned_instances() {
    std::mt19937 random(17);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const glm::dmat4 parent = place({3.0, -1.0, 2.0}, 0.4, {0.2, 1.0, 0.1}, 1.5);
    std::vector<TraceInstance> instances;
    for (int i = 0; i < 12; ++i) {
        const glm::dvec3 at(12.0 * (i % 4), 0.0, 12.0 * (i / 4));
        glm::dmat4 m =
            place(at, 6.283 * unit(random), {unit(random) - 0.5, 1.0, unit(random) - 0.5}, 0.6 + 0.5 * unit(random));
        if (i % 3 == 0) m = parent * m;  // a hierarchy: child placed in its parent's frame
        instances.push_back({0, m, std::uint32_t(100 + i), glm::vec3(1.0f)});
    }
    return instances;
}

}  // namespace

// Each ADF of a GpuAdf reads exactly as it reads uploaded alone: the same frame, bit for bit,
// whichever position it has in the buffers.
TEST(Scene, EachAdfOfAGpuAdfRendersAsItRendersAlone) {
    auto gpu = make_gpu(96);
    ASSERT_TRUE(gpu);
    const std::vector<Adf> adfs = {sphere(5), bunny(6), bunny(5)};
    GpuAdf& together = upload(*gpu, adfs);
    ASSERT_EQ(together.adfs.size(), 3u);
    EXPECT_GT(together.adfs[2].node_base, together.adfs[1].node_base);
    EXPECT_GT(together.adfs[2].corner_base, together.adfs[1].corner_base);
    TraceOptions options;
    options.stats = true;
    for (std::uint32_t a = 0; a < adfs.size(); ++a) {
        GpuAdf& alone = upload(*gpu, std::span<const Adf>(&adfs[a], 1));
        const Camera camera = orbit_camera({}, adfs[a].bbox_min, adfs[a].bbox_max);
        const TraceCamera trace = trace_camera(camera, 96, 96);
        const TraceInstance instance{a, glm::dmat4(1.0), 7, glm::vec3(1.0f)};
        auto one = gpu->renderer->render(together, trace, options, std::span<const TraceInstance>(&instance, 1));
        auto other = gpu->renderer->render(alone, trace, options);
        ASSERT_TRUE(one && other) << (one ? other.message() : one.message());
        EXPECT_EQ(one->colour, other->colour) << "ADF " << a;
        EXPECT_EQ(one->depth, other->depth) << "ADF " << a;
        EXPECT_EQ(one->normal, other->normal) << "ADF " << a;
        EXPECT_EQ(one->stats, other->stats) << "ADF " << a;
    }
    test::expect_validation_clean(*gpu->context);
}

// Twelve bunnies in a grid, each turned and scaled at random, some placed through a parent
// transform: one trace gives the nearest hit over all of them, as exact ray casting of the
// flattened scene does, as accurately as one bunny alone at the same level.
TEST(Scene, ManyInstancesInOneTraceMatchExactRayCastingOfTheFlattenedScene) {
    auto gpu = make_gpu();
    ASSERT_TRUE(gpu);
    const Adf adf = bunny(7);
    GpuAdf& uploaded = upload(*gpu, std::span<const Adf>(&adf, 1));
    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh);

    // One bunny alone, for the accuracy to match.
    const TraceInstance single{0, glm::dmat4(1.0), 0, glm::vec3(1.0f)};
    const FrameComparison alone = against_exact(*gpu, uploaded, std::span<const TraceInstance>(&single, 1), *mesh,
                                                orbit_camera({}, adf.bbox_min, adf.bbox_max));

    const std::vector<TraceInstance> instances = twelve_turned_instances();
    const Mesh world = flatten(*mesh, instances);
    const Camera camera = orbit_camera(*parse_orbit("orbit:20,35,1.1"), world.bbox_min, world.bbox_max);
    const FrameComparison scene = against_exact(*gpu, uploaded, instances, *mesh, camera);
    std::printf("alone: hit/miss %.5f depth p99 %.2e normal mean %.2f; scene: %.5f %.2e %.2f (%zu pixels hit)\n",
                alone.hit_miss_disagreement, alone.depth_error_p99, alone.normal_angle_mean,
                scene.hit_miss_disagreement, scene.depth_error_p99, scene.normal_angle_mean, scene.both_hit);
    EXPECT_GT(scene.both_hit, std::size_t(kSize * kSize / 8));
    // Measured: alone 0.00037 / 1.21e-3 / 3.11 deg, the scene 0.00085 / 3.27e-4 / 3.35 deg. Depth
    // errors are relative to the diagonal of what is shown, ~5x the bunny's for the scene; the
    // scene's silhouettes are more pixels of its image (twelve smaller bunnies), hence more
    // hit/miss disagreement; normals are per surface, as alone.
    EXPECT_LT(scene.hit_miss_disagreement, 1.1e-3);
    EXPECT_LT(scene.depth_error_p99, 4.3e-4);
    EXPECT_LT(scene.normal_angle_mean, 1.3 * alone.normal_angle_mean);
    test::expect_validation_clean(*gpu->context);
}

// The walk through an instance's leaves always moves on: a straight line crosses at most
// 3 x 2^L + 1 cells of a level-L grid, so no ray visits more leaves than that in each instance it
// enters, however it grazes their faces (where rounding can put the point back inside the leaf it
// is leaving, or a leaf's exit behind the point). Turned instances make such grazing rays.
TEST(Scene, NoRayVisitsMoreLeavesOfAnInstanceThanAStraightLineCrosses) {
    auto gpu = make_gpu();
    ASSERT_TRUE(gpu);
    const int level = 5;
    const Adf adf = bunny(level);
    GpuAdf& uploaded = upload(*gpu, std::span<const Adf>(&adf, 1));
    const std::vector<TraceInstance> instances = twelve_turned_instances();
    std::size_t entered = 0, most = 0, rays = 0;
    for (const char* view : {"orbit:20,35,1.1", "orbit:110,15,0.8", "orbit:250,60,1.4"}) {
        glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
        for (const TraceInstance& instance : instances)
            for (int c = 0; c < 8; ++c) {
                const glm::dvec3 corner(c & 1 ? adf.bbox_max.x : adf.bbox_min.x,
                                        c & 2 ? adf.bbox_max.y : adf.bbox_min.y,
                                        c & 4 ? adf.bbox_max.z : adf.bbox_min.z);
                const glm::vec3 p(instance.transform * glm::dvec4(corner, 1.0));
                lo = glm::min(lo, p);
                hi = glm::max(hi, p);
            }
        const Camera camera = orbit_camera(*parse_orbit(view), lo, hi);
        TraceOptions options;
        options.stats = true;
        options.instance = true;
        auto frame = gpu->renderer->render(uploaded, trace_camera(camera, kSize, kSize), options, instances);
        ASSERT_TRUE(frame) << frame.message();
        for (std::size_t p = 0; p < frame->stats.size(); ++p) {
            const std::uint32_t visits = layout::instance_target_visits(frame->instance[p]);
            const std::uint32_t cells = layout::stats_cells(frame->stats[p]);
            entered += visits > 0;
            most = std::max<std::size_t>(most, cells);
            rays += 1;
            ASSERT_LE(cells, visits * ((3u << level) + 1u))
                << view << ", pixel " << p << ": " << visits << " instances";
        }
    }
    std::printf("%zu of %zu rays entered an instance; at most %zu leaves on one ray\n", entered, rays, most);
    EXPECT_GT(entered, rays / 8);
    test::expect_validation_clean(*gpu->context);
}

// Transforms that are not similarities (non-uniform scale, shear, a mirror) are traced exactly in
// the ADF's root units: the picture is the exact ray casting of the transformed mesh.
TEST(Scene, ShearsNonUniformScalesAndMirrorsRenderLikeTheTransformedMesh) {
    auto gpu = make_gpu();
    ASSERT_TRUE(gpu);
    const Adf adf = bunny(7);
    GpuAdf& uploaded = upload(*gpu, std::span<const Adf>(&adf, 1));
    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh);
    const TraceInstance single{0, glm::dmat4(1.0), 0, glm::vec3(1.0f)};
    const FrameComparison alone = against_exact(*gpu, uploaded, std::span<const TraceInstance>(&single, 1), *mesh,
                                                orbit_camera({}, adf.bbox_min, adf.bbox_max));
    glm::dmat4 shear(1.0);
    shear[1][0] = 0.4;  // x += 0.4 y
    for (const glm::dmat4& m : {glm::scale(glm::dmat4(1.0), glm::dvec3(2.0, 0.7, 1.0)), shear,
                                glm::scale(glm::dmat4(1.0), glm::dvec3(-1.0, 1.0, 1.0))}) {
        const TraceInstance instance{0, m, 0, glm::vec3(1.0f)};
        const Mesh world = flatten(*mesh, std::span<const TraceInstance>(&instance, 1));
        const FrameComparison c = against_exact(*gpu, uploaded, std::span<const TraceInstance>(&instance, 1), *mesh,
                                                orbit_camera({}, world.bbox_min, world.bbox_max));
        std::printf("hit/miss %.5f depth p99 %.2e normal mean %.2f\n", c.hit_miss_disagreement, c.depth_error_p99,
                    c.normal_angle_mean);
        // Measured (scale, shear, mirror): hit/miss 0.00018 / 0.00079 / 0.00031, depth p99 9.1e-4 /
        // 1.30e-3 / 1.48e-3, normal mean 3.19 / 3.46 / 3.51 deg; alone 0.00037, 1.21e-3, 3.11 deg.
        EXPECT_LT(c.hit_miss_disagreement, 1.0e-3);
        EXPECT_LT(c.depth_error_p99, 1.6 * alone.depth_error_p99);
        EXPECT_LT(c.normal_angle_mean, 1.5 * alone.normal_angle_mean);
    }
    test::expect_validation_clean(*gpu->context);
}

// Moving one instance changes only the pixels it covered or covers now (the instance target
// says which are whose), and the instance target names the instance hit.
TEST(Scene, MovingOneInstanceChangesOnlyItsOwnPixels) {
    auto gpu = make_gpu();
    ASSERT_TRUE(gpu);
    const std::vector<Adf> adfs = {bunny(6), sphere(5)};
    GpuAdf& uploaded = upload(*gpu, adfs);
    std::vector<TraceInstance> instances = {{0, place({0, 0, 0}, 0.3, {0, 1, 0}, 1.0), 10, glm::vec3(1.0f)},
                                            {1, place({9, 3, 0}, 0.0, {0, 1, 0}, 4.0), 11, glm::vec3(1.0f, 0.5f, 0.5f)},
                                            {0, place({-9, 0, 2}, 2.0, {0, 1, 0}, 0.8), 12, glm::vec3(1.0f)}};
    const Camera camera{{0.0f, 8.0f, 40.0f}, {0.0f, 3.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, 40.0f};
    TraceOptions options;
    options.instance = true;
    const TraceCamera trace = trace_camera(camera, kSize, kSize);
    auto before = gpu->renderer->render(uploaded, trace, options, instances);
    ASSERT_TRUE(before) << before.message();
    std::size_t seen[3] = {};
    for (std::uint32_t word : before->instance) {
        const std::uint32_t id = layout::instance_target_id(word);
        if (id != layout::INSTANCE_MISS) {
            ASSERT_GE(id, 10u);
            ASSERT_LE(id, 12u);
            ++seen[id - 10];
        }
    }
    for (std::size_t count : seen) EXPECT_GT(count, 50u);
    for (std::size_t p = 0; p < before->depth.size(); ++p)
        EXPECT_EQ(std::isfinite(before->depth[p]),
                  layout::instance_target_id(before->instance[p]) != layout::INSTANCE_MISS);

    instances[1].transform = place({7, 1, -3}, 0.5, {1, 0, 0}, 4.0);
    auto after = gpu->renderer->render(uploaded, trace, options, instances);
    ASSERT_TRUE(after) << after.message();
    std::size_t changed = 0;
    for (std::size_t p = 0; p < after->depth.size(); ++p) {
        const bool differs = before->colour[4 * p] != after->colour[4 * p] ||
                             before->colour[4 * p + 1] != after->colour[4 * p + 1] ||
                             before->depth[p] != after->depth[p];
        if (!differs) continue;
        ++changed;
        const bool moved_one = layout::instance_target_id(before->instance[p]) == 11 ||
                               layout::instance_target_id(after->instance[p]) == 11;
        EXPECT_TRUE(moved_one) << "pixel " << p << " changed though the moved instance is in neither frame";
    }
    EXPECT_GT(changed, 100u);
    test::expect_validation_clean(*gpu->context);
}

// A command buffer recorded once (record_replayable) and submitted again after write_frame()
// with a new camera and moved instances renders what record() renders for them, bit for bit,
// under validation; so does a frame with culling off, and one that culls every tile; with the
// tiles culled on the GPU (the recorded culling pass) or on the CPU (write_frame).
void expect_replays_match_record(bool cull_on_gpu) {
    auto gpu = make_gpu();
    ASSERT_TRUE(gpu);
    Context& context = *gpu->context;
    const std::vector<Adf> adfs = {bunny(6), sphere(5)};
    GpuAdf& uploaded = upload(*gpu, adfs);
    std::vector<TraceInstance> instances = {{0, place({0, 0, 0}, 0.3, {0, 1, 0}, 1.0), 10, glm::vec3(1.0f)},
                                            {1, place({9, 3, 0}, 0.0, {0, 1, 0}, 4.0), 11, glm::vec3(1.0f, 0.5f, 0.5f)},
                                            {0, place({-9, 0, 2}, 2.0, {0, 1, 0}, 0.8), 12, glm::vec3(1.0f)}};
    TraceOptions options;
    options.normal = false;
    options.instance = true;
    options.cull_tiles_on_gpu = cull_on_gpu;

    // The host's targets, a replayable binding, and its command buffer, recorded once.
    std::vector<GpuImage> images;
    for (VkFormat format : {VK_FORMAT_R8G8B8A8_UNORM, VK_FORMAT_R32_SFLOAT, VK_FORMAT_R32_UINT}) {
        auto image = create_image(context, VK_IMAGE_TYPE_2D, format, {kSize, kSize, 1},
                                  VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "replay target");
        ASSERT_TRUE(image) << image.message();
        images.push_back(*image);
    }
    TraceTargets targets;
    targets.width = targets.height = kSize;
    targets.colour = {images[0].view, VK_FORMAT_R8G8B8A8_UNORM};
    targets.depth = {images[1].view, VK_FORMAT_R32_SFLOAT};
    targets.instance = {images[2].view, VK_FORMAT_R32_UINT};
    auto binding = gpu->tracer->bind(uploaded, targets, 3, Recording::replayable);
    ASSERT_TRUE(binding) << binding.message();
    const VkDeviceSize plane = VkDeviceSize(kSize) * kSize * 4;
    auto readback = create_host_buffer(context, 3 * plane, VK_BUFFER_USAGE_TRANSFER_DST_BIT, "replay read-back");
    ASSERT_TRUE(readback) << readback.message();
    VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO, nullptr, 0, context.queue_family()};
    VkCommandPool pool = VK_NULL_HANDLE;
    ASSERT_EQ(vkCreateCommandPool(context.device(), &pool_info, nullptr, &pool), VK_SUCCESS);
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO, nullptr, pool,
                                      VK_COMMAND_BUFFER_LEVEL_PRIMARY, 1};
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    ASSERT_EQ(vkAllocateCommandBuffers(context.device(), &alloc, &cmd), VK_SUCCESS);
    VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO, nullptr, 0};
    VkFence fence = VK_NULL_HANDLE;
    ASSERT_EQ(vkCreateFence(context.device(), &fence_info, nullptr, &fence), VK_SUCCESS);
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO, nullptr, 0, nullptr};
    ASSERT_EQ(vkBeginCommandBuffer(cmd, &begin), VK_SUCCESS);
    const ImageUse after_copy{VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_TRANSFER_BIT, 0};  // the last replay's
    for (const GpuImage& image : images) image_barrier(cmd, image.image, after_copy, kImageComputeStorageWrite);
    Result<void> recorded = gpu->tracer->record_replayable(cmd, *binding, uploaded, options);
    for (std::size_t k = 0; k < images.size(); ++k) {
        image_barrier(cmd, images[k].image, kImageComputeStorageWrite, kImageTransferSrc);
        record_image_copy(cmd, images[k], readback->buffer.buffer, k * plane);
    }
    buffer_barrier(cmd, readback->buffer.buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                   VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    ASSERT_EQ(vkEndCommandBuffer(cmd), VK_SUCCESS);
    ASSERT_TRUE(recorded) << recorded.message();

    // Each frame: write_frame, submit the same command buffer, compare with record()'s frame.
    auto replay_matches_record = [&](const Camera& camera, const TraceOptions& frame_options) {
        const TraceCamera trace = trace_camera(camera, kSize, kSize);
        Result<void> written = gpu->tracer->write_frame(*binding, uploaded, trace, frame_options, instances);
        ASSERT_TRUE(written) << written.message();
        VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
        submit.commandBufferCount = 1;
        submit.pCommandBuffers = &cmd;
        ASSERT_EQ(vkQueueSubmit(context.queue(), 1, &submit, fence), VK_SUCCESS);
        ASSERT_EQ(vkWaitForFences(context.device(), 1, &fence, VK_TRUE, UINT64_MAX), VK_SUCCESS);
        ASSERT_EQ(vkResetFences(context.device(), 1, &fence), VK_SUCCESS);
        auto expected = gpu->renderer->render(uploaded, trace, frame_options, instances);
        ASSERT_TRUE(expected) << expected.message();
        const auto* bytes = static_cast<const std::uint8_t*>(readback->mapped);
        EXPECT_EQ(std::memcmp(bytes, expected->colour.data(), plane), 0) << "colour";
        EXPECT_EQ(std::memcmp(bytes + plane, expected->depth.data(), plane), 0) << "depth";
        EXPECT_EQ(std::memcmp(bytes + 2 * plane, expected->instance.data(), plane), 0) << "instance";
        std::size_t hits = 0;
        for (float d : expected->depth) hits += std::isfinite(d);
        std::printf("replayed frame: %zu hit pixels\n", hits);
    };
    const Camera first{{0.0f, 8.0f, 40.0f}, {0.0f, 3.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, 40.0f};
    replay_matches_record(first, options);
    instances[1].transform = place({7, 1, -3}, 0.5, {1, 0, 0}, 4.0);
    instances[2].transform = place({-6, 2, 5}, 1.0, {0, 0, 1}, 1.1);
    const Camera second{{-20.0f, 15.0f, 30.0f}, {0.0f, 2.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, 45.0f};
    replay_matches_record(second, options);
    TraceOptions unculled = options;
    unculled.cull_tiles = false;
    replay_matches_record(second, unculled);
    const Camera away{{0.0f, 8.0f, 40.0f}, {0.0f, 8.0f, 80.0f}, {0.0f, 1.0f, 0.0f}, 40.0f};  // nothing in view
    replay_matches_record(away, options);

    // What cannot be replayed is refused before anything runs.
    TraceOptions with_effects = options;
    with_effects.soft_shadows = true;
    EXPECT_FALSE(
        gpu->tracer->write_frame(*binding, uploaded, trace_camera(first, kSize, kSize), with_effects, instances))
        << "recorded without effects";
    TraceOptions other_culling = options;
    other_culling.cull_tiles_on_gpu = !cull_on_gpu;
    EXPECT_FALSE(
        gpu->tracer->write_frame(*binding, uploaded, trace_camera(first, kSize, kSize), other_culling, instances))
        << "recorded with the other culling";
    EXPECT_FALSE(gpu->tracer->record(cmd, *binding, uploaded, trace_camera(first, kSize, kSize), options, instances))
        << "a replayable binding is not for record()";

    vkDestroyFence(context.device(), fence, nullptr);
    vkDestroyCommandPool(context.device(), pool, nullptr);
    gpu->tracer->unbind(*binding);
    destroy_host_buffer(context, *readback);
    for (GpuImage& image : images) destroy_image(context, image);
    test::expect_validation_clean(context);
}

TEST(Scene, AReplayedCommandBufferCulledOnTheGpuRendersWhatRecordRenders) { expect_replays_match_record(true); }
TEST(Scene, AReplayedCommandBufferCulledOnTheCpuRendersWhatRecordRenders) { expect_replays_match_record(false); }

// The GPU's tile culling traces every tile the CPU's would (plan_tiles), over random scenes and
// cameras (inside boxes, behind, far, sheared instances, images of partial tiles): the tile list
// it writes holds every tile once, the traced ones first, and the indirect commands count them.
TEST(Scene, GpuTileCullingNeverDropsATileTheCpuTraces) {
    auto gpu = make_gpu();
    ASSERT_TRUE(gpu);
    Context& context = *gpu->context;
    const std::vector<Adf> adfs = {bunny(5), sphere(4)};
    GpuAdf& uploaded = upload(*gpu, adfs);
    constexpr std::uint32_t kWidth = 100, kHeight = 68, kMaxInstances = 24;  // partial tiles on both sides
    constexpr std::uint32_t kTiles = ((kWidth + 7) / 8) * ((kHeight + 7) / 8);
    auto image = create_image(context, VK_IMAGE_TYPE_2D, VK_FORMAT_R8G8B8A8_UNORM, {kWidth, kHeight, 1},
                              VK_IMAGE_USAGE_STORAGE_BIT, "culling target");
    ASSERT_TRUE(image) << image.message();
    TraceTargets targets;
    targets.width = kWidth;
    targets.height = kHeight;
    targets.colour = {image->view, VK_FORMAT_R8G8B8A8_UNORM};
    auto binding = gpu->tracer->bind(uploaded, targets, kMaxInstances, Recording::replayable);
    ASSERT_TRUE(binding) << binding.message();
    TraceOptions options;
    options.depth = options.normal = false;
    options.max_steps = 4;  // the tiles are what is tested, not the image
    options.cull_tiles_on_gpu = true;
    auto readback = create_host_buffer(context, (kTiles + 8) * sizeof(std::uint32_t), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                       "culling read-back");
    ASSERT_TRUE(readback) << readback.message();

    VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO, nullptr, 0, context.queue_family()};
    VkCommandPool pool = VK_NULL_HANDLE;
    ASSERT_EQ(vkCreateCommandPool(context.device(), &pool_info, nullptr, &pool), VK_SUCCESS);
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO, nullptr, pool,
                                      VK_COMMAND_BUFFER_LEVEL_PRIMARY, 1};
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    ASSERT_EQ(vkAllocateCommandBuffers(context.device(), &alloc, &cmd), VK_SUCCESS);
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO, nullptr, 0, nullptr};
    ASSERT_EQ(vkBeginCommandBuffer(cmd, &begin), VK_SUCCESS);
    // The last replay's image writes and read-back copies come before this one's writes.
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0,
                         nullptr, 0, nullptr);
    image_barrier(cmd, image->image, {VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0},
                  kImageComputeStorageWrite);
    Result<void> recorded = gpu->tracer->record_replayable(cmd, *binding, uploaded, options);
    // What the culling pass wrote, copied out: the tile list, then the two indirect commands.
    for (VkBuffer buffer : {binding->tiles.buffer, binding->indirect.buffer})
        buffer_barrier(cmd, buffer, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                       VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
    const VkBufferCopy tiles_copy{0, 0, kTiles * sizeof(std::uint32_t)};
    const VkBufferCopy indirect_copy{0, kTiles * sizeof(std::uint32_t), 8 * sizeof(std::uint32_t)};
    vkCmdCopyBuffer(cmd, binding->tiles.buffer, readback->buffer.buffer, 1, &tiles_copy);
    vkCmdCopyBuffer(cmd, binding->indirect.buffer, readback->buffer.buffer, 1, &indirect_copy);
    buffer_barrier(cmd, readback->buffer.buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                   VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    ASSERT_EQ(vkEndCommandBuffer(cmd), VK_SUCCESS);
    ASSERT_TRUE(recorded) << recorded.message();
    VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO, nullptr, 0};
    VkFence fence = VK_NULL_HANDLE;
    ASSERT_EQ(vkCreateFence(context.device(), &fence_info, nullptr, &fence), VK_SUCCESS);

    std::mt19937 random(18);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    auto point = [&](double radius) { return glm::dvec3(unit(random), unit(random), unit(random)) * radius; };
    std::size_t cpu_traced = 0, gpu_traced = 0, frames = 0;
    for (int frame = 0; frame < 40; ++frame) {
        std::vector<TraceInstance> instances(1 + random() % kMaxInstances);
        for (std::uint32_t k = 0; k < instances.size(); ++k) {
            glm::dmat4 m = place(point(12.0), 3.0 * unit(random), point(1.0) + glm::dvec3(0.0, 0.0, 1.5),
                                 0.5 + 0.4 * (unit(random) + 1.0));
            if (k % 3 == 1) m = m * glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 0.3 + unit(random) * 0.2 + 0.5, 1.6));
            if (k % 5 == 2) m[1][0] += 0.4 * unit(random);  // a shear
            instances[k] = TraceInstance{k % 2, m, k, glm::vec3(1.0f)};
        }
        // Cameras far and near, inside the scene (boxes around and behind the eye), and away.
        const double distance = frame % 4 == 0 ? 3.0 : (frame % 4 == 1 ? 30.0 : 40.0 + 60.0 * (unit(random) + 1.0));
        const glm::vec3 eye(point(1.0) * distance / glm::sqrt(3.0));
        const glm::vec3 target(frame % 7 == 3 ? glm::vec3(eye) * 2.0f : glm::vec3(point(5.0)));
        const Camera camera{eye, target, {0.0f, 1.0f, 0.0f}, float(15.0 + 35.0 * (unit(random) + 1.0))};
        const TraceCamera trace = trace_camera(camera, kWidth, kHeight);
        Result<void> written = gpu->tracer->write_frame(*binding, uploaded, trace, options, instances);
        ASSERT_TRUE(written) << written.message();
        VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
        submit.commandBufferCount = 1;
        submit.pCommandBuffers = &cmd;
        ASSERT_EQ(vkQueueSubmit(context.queue(), 1, &submit, fence), VK_SUCCESS);
        ASSERT_EQ(vkWaitForFences(context.device(), 1, &fence, VK_TRUE, UINT64_MAX), VK_SUCCESS);
        ASSERT_EQ(vkResetFences(context.device(), 1, &fence), VK_SUCCESS);

        const auto* words = static_cast<const std::uint32_t*>(readback->mapped);
        const std::uint32_t* indirect = words + kTiles;
        const std::uint32_t traced = indirect[0];
        ASSERT_EQ(traced + indirect[4], kTiles) << "frame " << frame;
        EXPECT_EQ(indirect[1] * indirect[2] * indirect[5] * indirect[6], 1u);
        std::set<std::uint32_t> on_gpu(words, words + traced), every(words, words + kTiles);
        EXPECT_EQ(every.size(), std::size_t(kTiles)) << "each tile once, frame " << frame;
        auto planned = plan_instances(uploaded, trace, instances);
        ASSERT_TRUE(planned) << planned.message();
        const TileList cpu = plan_tiles(kWidth, kHeight, trace, uploaded, instances, *planned, true);
        for (std::uint32_t k = 0; k < cpu.traced; ++k)
            EXPECT_TRUE(on_gpu.count(cpu.codes[k])) << "frame " << frame << ": tile (" << layout::tile_x(cpu.codes[k])
                                                    << ", " << layout::tile_y(cpu.codes[k]) << ") dropped";
        cpu_traced += cpu.traced;
        gpu_traced += traced;
        frames += traced > 0 && traced < kTiles;
    }
    std::printf("tiles traced over 40 frames: CPU %zu, GPU %zu of %u each; %zu frames partly culled on the GPU\n",
                cpu_traced, gpu_traced, kTiles, frames);
    EXPECT_GT(frames, 5u) << "the random frames should exercise partial culling";

    vkDestroyFence(context.device(), fence, nullptr);
    vkDestroyCommandPool(context.device(), pool, nullptr);
    gpu->tracer->unbind(*binding);
    destroy_host_buffer(context, *readback);
    destroy_image(context, *image);
    test::expect_validation_clean(context);
}

// The BVH bounds every instance in a node on the path to its leaf, holds each in exactly one
// leaf, and stays within BVH_MAX_DEPTH levels (the walks' stacks).
void expect_valid_bvh(const std::vector<glm::dvec3>& lo, const std::vector<glm::dvec3>& hi, const std::string& what) {
    const std::size_t count = lo.size();
    const std::vector<glm::uvec4> nodes = build_bvh(lo, hi);
    ASSERT_EQ(nodes.size(), layout::BVH_NODE_TEXELS * (2 * count - 1)) << what;
    std::vector<int> found(count, 0);
    struct Item {
        std::uint32_t node, depth;
    };
    std::vector<Item> stack{{0, 1}};
    std::uint32_t deepest = 0;
    auto box = [&](std::uint32_t n, int k) { return glm::uintBitsToFloat(glm::uvec3(nodes[2 * n + k])); };
    while (!stack.empty()) {
        const Item item = stack.back();
        stack.pop_back();
        deepest = std::max(deepest, item.depth);
        const glm::uvec4 a = nodes[2 * item.node], b = nodes[2 * item.node + 1];
        if (b.w == layout::BVH_LEAF) {
            ASSERT_LT(a.w, count) << what;
            ++found[a.w];
            EXPECT_TRUE(glm::all(glm::lessThanEqual(box(item.node, 0), glm::vec3(lo[a.w])))) << what;
            EXPECT_TRUE(glm::all(glm::greaterThanEqual(box(item.node, 1), glm::vec3(hi[a.w])))) << what;
            continue;
        }
        ASSERT_EQ(b.w, 0u) << what;
        ASSERT_GT(a.w, item.node + 1) << what;
        ASSERT_LT(std::size_t(a.w), nodes.size() / layout::BVH_NODE_TEXELS) << what;
        for (std::uint32_t child : {item.node + 1, a.w}) {
            EXPECT_TRUE(glm::all(glm::lessThanEqual(box(item.node, 0), box(child, 0)))) << what;
            EXPECT_TRUE(glm::all(glm::greaterThanEqual(box(item.node, 1), box(child, 1)))) << what;
            stack.push_back({child, item.depth + 1});
        }
    }
    for (std::size_t i = 0; i < count; ++i) ASSERT_EQ(found[i], 1) << what << ": instance " << i;
    EXPECT_LE(deepest, layout::BVH_MAX_DEPTH) << what;
}

TEST(Scene, TheBvhHoldsEveryBoxOnceAndStaysWithinItsDepth) {
    std::mt19937 random(5);
    std::uniform_real_distribution<double> unit(-100.0, 100.0);
    for (std::size_t count : {1u, 2u, 3u, 7u, 1000u, 10000u}) {
        std::vector<glm::dvec3> lo, hi;
        for (std::size_t i = 0; i < count; ++i) {
            const glm::dvec3 c(unit(random), unit(random), unit(random));
            lo.push_back(c - 0.5);
            hi.push_back(c + 1.5);
        }
        expect_valid_bvh(lo, hi, "random " + std::to_string(count));
        // Degenerate: all boxes equal (no split separates them).
        expect_valid_bvh(std::vector<glm::dvec3>(count, lo[0]), std::vector<glm::dvec3>(count, hi[0]),
                         "equal " + std::to_string(count));
        // All on a line, some of them equal.
        std::vector<glm::dvec3> line_lo, line_hi;
        for (std::size_t i = 0; i < count; ++i) {
            const glm::dvec3 c(double(i % 97), 0.0, 0.0);
            line_lo.push_back(c - 0.25);
            line_hi.push_back(c + 0.25);
        }
        expect_valid_bvh(line_lo, line_hi, "line " + std::to_string(count));
    }
    // The surface area heuristic's worst case: boxes on a line whose sizes grow geometrically, so
    // that peeling the largest off one at a time is always the cheapest split; the depth bound
    // must still hold (the builder falls back to medians when it would not).
    for (std::size_t count : {std::size_t(64), std::size_t(1000), std::size_t(1) << 17}) {
        std::vector<glm::dvec3> lo, hi;
        for (std::size_t i = 0; i < count; ++i) {
            const double size = std::ldexp(1.0, int(i % 200) - 100);
            lo.push_back(glm::dvec3(size, 0.0, 0.0));
            hi.push_back(glm::dvec3(3.0 * size, size, size));
        }
        expect_valid_bvh(lo, hi, "geometric " + std::to_string(count));
    }
}

// Bad instances and mixed ADFs are refused, with a message, before anything is recorded.
TEST(Scene, BadInstancesAndMixedAdfsAreRefused) {
    auto gpu = make_gpu(32);
    ASSERT_TRUE(gpu);
    const Adf adf = bunny(5);
    GpuAdf& uploaded = upload(*gpu, std::span<const Adf>(&adf, 1));
    const TraceCamera camera = trace_camera(orbit_camera({}, adf.bbox_min, adf.bbox_max), 32, 32);
    glm::dmat4 not_a_number(1.0), projective(1.0);
    not_a_number[3][0] = std::nan("");
    projective[0][3] = 0.5;
    struct Case {
        TraceInstance instance;
        const char* expected;
    };
    for (const Case& c :
         {Case{{1, glm::dmat4(1.0), 0, glm::vec3(1.0f)}, "names ADF 1"},
          Case{{0, not_a_number, 0, glm::vec3(1.0f)}, "finite affine"},
          Case{{0, projective, 0, glm::vec3(1.0f)}, "finite affine"},
          Case{{0, glm::dmat4(0.0), 0, glm::vec3(1.0f)}, "finite affine"},
          Case{{0, glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 1e-10, 1.0)), 0, glm::vec3(1.0f)}, "singular"},
          Case{{0, glm::dmat4(1.0), layout::INSTANCE_MISS, glm::vec3(1.0f)}, "id"},
          Case{{0, glm::dmat4(1.0), 0, glm::vec3(NAN)}, "colour"}}) {
        auto frame =
            gpu->renderer->render(uploaded, camera, TraceOptions{}, std::span<const TraceInstance>(&c.instance, 1));
        ASSERT_FALSE(frame) << c.expected;
        EXPECT_NE(frame.message().find(c.expected), std::string::npos) << frame.message();
    }
    BuildParams params;
    params.max_level = 5;
    params.mode = Mode::trilinear;
    const std::vector<Adf> mixed = {adf, test::build_mesh_adf(test::sample_mesh(), params)};
    auto refused = upload_adfs(*gpu->context, mixed);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.message().find("share their reconstruction mode"), std::string::npos) << refused.message();
    // No instance at all: every pixel is a miss.
    auto empty = gpu->renderer->render(uploaded, camera, TraceOptions{}, std::span<const TraceInstance>());
    ASSERT_TRUE(empty) << empty.message();
    for (float t : empty->depth) EXPECT_TRUE(std::isinf(t));
    test::expect_validation_clean(*gpu->context);
}
