#include "bench_host_lighting.h"

#include <cmath>
#include <cstdio>

#include <glm/gtc/matrix_transform.hpp>

#include "gpu/context_internal.h"
#include "gpu/resources.h"
#include "util/statistics.h"
#include "vkadf/host_lighting.h"

namespace vkadf::cli {

namespace {

// The host's view of a ground plane at the scene's lowest y, 1.5 bbox diagonals each way from
// under its centre: the camera's matrices (Vulkan conventions) and the plane's depth per pixel.
struct Ground {
    glm::mat4 view{1.0f}, projection{1.0f};
    std::vector<float> depth;  // clip z / clip w; 1 where the pixel sees no plane
    std::size_t plane_pixels = 0;
};

Ground ground_under(const ReplayInput& input, const HostLightingBench& bench) {
    Ground g;
    const glm::vec3 lo = input.bbox_min, hi = input.bbox_max, centre = 0.5f * (lo + hi);
    const float diagonal = glm::length(hi - lo), extent = 1.5f * diagonal;
    const Camera camera = orbit_camera(bench.orbit, lo, hi, bench.fov_degrees);
    const std::uint32_t w = std::uint32_t(bench.size.x), h = std::uint32_t(bench.size.y);
    g.view = glm::lookAtRH(camera.eye, camera.target, camera.up);
    g.projection =
        glm::perspectiveRH_ZO(glm::radians(bench.fov_degrees), float(w) / float(h), 0.01f * diagonal, 10.0f * diagonal);
    g.projection[1][1] *= -1.0f;  // Vulkan's y points down
    const glm::mat4 vp = g.projection * g.view, inverse = glm::inverse(vp);
    g.depth.assign(std::size_t(w) * h, 1.0f);
    for (std::uint32_t j = 0; j < h; ++j)
        for (std::uint32_t i = 0; i < w; ++i) {
            const glm::vec2 ndc = 2.0f * (glm::vec2(i, j) + 0.5f) / glm::vec2(w, h) - 1.0f;
            const glm::vec4 a = inverse * glm::vec4(ndc, 0.0f, 1.0f), b = inverse * glm::vec4(ndc, 1.0f, 1.0f);
            const glm::vec3 near = glm::vec3(a) / a.w, far = glm::vec3(b) / b.w;
            const float above = near.y - lo.y, below = lo.y - far.y;
            if (!(above > 0.0f && below > 0.0f)) continue;
            const glm::vec3 p = near + (far - near) * (above / (above + below));
            if (std::abs(p.x - centre.x) > extent || std::abs(p.z - centre.z) > extent) continue;
            const glm::vec4 clip = vp * glm::vec4(p, 1.0f);
            g.depth[std::size_t(j) * w + i] = clip.z / clip.w;
            ++g.plane_pixels;
        }
    return g;
}

// The pass's Vulkan objects for one input, freed in the destructor.
struct Pass {
    Context& context;
    GpuAdf gpu;
    GpuImage depth, output;
    HostLighting* lighting = nullptr;
    HostLightingBinding binding;
    VkQueryPool queries = VK_NULL_HANDLE;
    explicit Pass(Context& c) : context(c) {}
    ~Pass() {
        if (queries) vkDestroyQueryPool(context.device(), queries, nullptr);
        if (lighting) lighting->unbind(binding);
        for (GpuImage* image : {&depth, &output}) destroy_image(context, *image);
        if (gpu.upload_id != 0) destroy_gpu_adf(context, gpu);
    }
};

// Sets up the pass and returns its GPU times in ms, warm-up frames first (not returned).
Result<std::vector<double>> time_pass(Context& context, HostLighting& lighting, const ReplayInput& input,
                                      const Ground& g, const HostLightingBench& bench) {
    const std::uint32_t w = std::uint32_t(bench.size.x), h = std::uint32_t(bench.size.y);
    Pass pass(context);
    auto gpu = upload_adfs(context, input.adfs, preferred_corner_path(context));
    if (!gpu) return gpu.error();
    pass.gpu = *gpu;
    auto depth = create_image(context, VK_IMAGE_TYPE_2D, VK_FORMAT_R32_SFLOAT, {w, h, 1},
                              VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, "bench host depth");
    if (!depth) return depth.error();
    pass.depth = *depth;
    if (Result<void> s = upload_image_3d(context, pass.depth, g.depth.data(), g.depth.size() * sizeof(float)); !s)
        return s.error();
    auto output = create_image(context, VK_IMAGE_TYPE_2D, VK_FORMAT_R8G8B8A8_UNORM, {w, h, 1},
                               VK_IMAGE_USAGE_STORAGE_BIT, "bench host lighting");
    if (!output) return output.error();
    pass.output = *output;
    HostLightingTargets targets;
    targets.width = w;
    targets.height = h;
    targets.depth = pass.depth.view;
    targets.depth_layout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;  // as upload_image_3d leaves it
    targets.output = {pass.output.view, VK_FORMAT_R8G8B8A8_UNORM};
    const std::uint32_t instances = std::uint32_t(std::max<std::size_t>(1, input.instances.size()));
    auto binding = lighting.bind(pass.gpu, targets, instances);
    if (!binding) return binding.error();
    pass.lighting = &lighting;
    pass.binding = *binding;
    VkQueryPoolCreateInfo query_info{};
    query_info.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
    query_info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    query_info.queryCount = 2;
    if (Result<void> s = vk_check(vkCreateQueryPool(context.device(), &query_info, nullptr, &pass.queries),
                                  "vkCreateQueryPool (host-lighting bench)");
        !s)
        return s.error();

    const HostLightingOptions options;  // shadows and occlusion on, the default light
    std::vector<double> ms;
    for (int frame = 0; frame < bench.warmup + bench.frames; ++frame) {
        Result<void> recorded = success();
        Result<void> ran = submit_and_wait(context, [&](VkCommandBuffer cmd) {
            vkCmdResetQueryPool(cmd, pass.queries, 0, 2);
            // The last frame's writes come before this one's (nothing reads the output).
            image_barrier(cmd, pass.output.image,
                          {VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT},
                          kImageComputeStorageWrite);
            vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, pass.queries, 0);
            recorded = lighting.record(cmd, pass.binding, pass.gpu, g.view, g.projection, options, input.instances);
            vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pass.queries, 1);
        });
        if (!recorded) return recorded.error();
        if (!ran) return ran.error();
        std::uint64_t stamps[2] = {};
        if (Result<void> s = vk_check(
                vkGetQueryPoolResults(context.device(), pass.queries, 0, 2, sizeof(stamps), stamps,
                                      sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
                "vkGetQueryPoolResults (host-lighting bench)");
            !s)
            return s.error();
        if (frame >= bench.warmup) ms.push_back(timestamp_ms(context, stamps[0], stamps[1]));
    }
    return ms;
}

}  // namespace

Result<Json> bench_host_lighting(Context& context, std::span<const ReplayInput> inputs,
                                 const HostLightingBench& bench) {
    auto lighting = HostLighting::create(context, 1);
    if (!lighting) return lighting.error();
    Json results = Json::array();
    std::printf("%-30s %9s %12s %9s %9s %9s %10s\n", "host lighting", "instances", "plane px", "median", "p95", "min",
                "Mpixels/s");
    for (const ReplayInput& input : inputs) {
        const Ground g = ground_under(input, bench);
        auto ms = time_pass(context, *lighting.value(), input, g, bench);
        if (!ms) return Error{input.label + ": " + ms.message(), ms.error().kind};
        const double median = percentile(*ms, 0.5), p95 = percentile(*ms, 0.95), least = percentile(*ms, 0.0);
        const double pixels = double(bench.size.x) * bench.size.y;
        std::printf("%-30s %9zu %12zu %9.2f %9.2f %9.2f %10.2f\n", input.label.c_str(), input.instances.size(),
                    g.plane_pixels, median, p95, least, pixels / (median * 1e3));
        results.push_back({{"mode", input.label},
                           {"instances", input.instances.size()},
                           {"width", bench.size.x},
                           {"height", bench.size.y},
                           {"plane_pixels", g.plane_pixels},
                           {"frames", ms->size()},
                           {"median_ms", median},
                           {"p95_ms", p95},
                           {"min_ms", least},
                           {"mpixels_per_s", pixels / (median * 1e3)}});
    }
    std::printf(
        "(host lighting: soft shadows and occlusion of a ground plane under each input, %dx%d, GPU timestamps "
        "around HostLighting::record, %d frames after %d warm-up, one submit each)\n",
        bench.size.x, bench.size.y, bench.frames, bench.warmup);
    return results;
}

}  // namespace vkadf::cli
