#include "bench_replay.h"

#include <chrono>
#include <cstdio>
#include <memory>

#include "gpu/context_internal.h"
#include "gpu/resources.h"
#include "util/statistics.h"

namespace vkadf::cli {

namespace {

// The Vulkan objects of one replayable frame: a binding, its command buffer recorded once with
// timestamps, and a fence; freed in the destructor.
struct Replay {
    Context& context;
    Tracer& tracer;
    TraceBinding binding;
    VkQueryPool queries = VK_NULL_HANDLE;
    VkCommandPool pool = VK_NULL_HANDLE;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;
    HostBuffer counts;  // the frame's two indirect commands, copied out: the traced tiles and the misses
    Replay(Context& c, Tracer& t, const TraceBinding& b) : context(c), tracer(t), binding(b) {}
    ~Replay() {
        VkDevice device = context.device();
        if (counts.mapped) destroy_host_buffer(context, counts);
        if (fence) vkDestroyFence(device, fence, nullptr);
        if (pool) vkDestroyCommandPool(device, pool, nullptr);
        if (queries) vkDestroyQueryPool(device, queries, nullptr);
        tracer.unbind(binding);
    }
};

Result<void> record(Replay& r, const GpuAdf& gpu, const GpuImage& target, TraceOptions options) {
    VkDevice device = r.context.device();
    VkQueryPoolCreateInfo query_info{};
    query_info.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
    query_info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    query_info.queryCount = kTraceTimestamps;
    VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO, nullptr, 0, r.context.queue_family()};
    VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO, nullptr, 0};
    if (vkCreateQueryPool(device, &query_info, nullptr, &r.queries) != VK_SUCCESS ||
        vkCreateCommandPool(device, &pool_info, nullptr, &r.pool) != VK_SUCCESS ||
        vkCreateFence(device, &fence_info, nullptr, &r.fence) != VK_SUCCESS)
        return Error{"cannot create the replay's query pool, command pool or fence"};
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO, nullptr, r.pool,
                                      VK_COMMAND_BUFFER_LEVEL_PRIMARY, 1};
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO, nullptr, 0, nullptr};
    if (vkAllocateCommandBuffers(device, &alloc, &r.cmd) != VK_SUCCESS ||
        vkBeginCommandBuffer(r.cmd, &begin) != VK_SUCCESS)
        return Error{"cannot record the replay's command buffer"};
    auto counts = create_host_buffer(r.context, 2 * 4 * sizeof(std::uint32_t), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                     "replay bench counts");
    if (!counts) return counts.error();
    r.counts = *counts;
    vkCmdResetQueryPool(r.cmd, r.queries, 0, kTraceTimestamps);
    // The last replay's copy of the counts comes before this one's culling pass.
    vkCmdPipelineBarrier(r.cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 0, nullptr, 0,
                         nullptr, 0, nullptr);
    // The last replay's image writes come before this one's (nothing reads the image).
    image_barrier(r.cmd, target.image, {VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0},
                  kImageComputeStorageWrite);
    options.timestamp_pool = r.queries;
    options.first_timestamp = 0;
    Result<void> recorded = r.tracer.record_replayable(r.cmd, r.binding, gpu, options);
    buffer_barrier(r.cmd, r.binding.indirect.buffer, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                   VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
    const VkBufferCopy copy{0, 0, r.counts.buffer.size};
    vkCmdCopyBuffer(r.cmd, r.binding.indirect.buffer, r.counts.buffer.buffer, 1, &copy);
    buffer_barrier(r.cmd, r.counts.buffer.buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                   VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    if (vkEndCommandBuffer(r.cmd) != VK_SUCCESS) return Error{"cannot end the replay's command buffer"};
    return recorded;
}

struct Timings {
    std::vector<double> write_ms, culling_ms, traced_ms, misses_ms, frame_ms, traced_tiles;
};

}  // namespace

Result<Json> bench_replayable(Context& context, Tracer& tracer, std::span<const ReplayInput> inputs,
                              const ReplayBench& bench) {
    const std::uint32_t width = std::uint32_t(bench.size.x), height = std::uint32_t(bench.size.y);
    Json results = Json::array();
    std::printf("%-30s %9s %6s %12s %12s %12s %12s %12s %12s\n", "replayable", "instances", "cull", "write_frame",
                "culling", "traced", "misses", "frame", "tiles traced");
    for (const ReplayInput& input : inputs) {
        auto gpu = upload_adfs(context, input.adfs, preferred_corner_path(context));
        if (!gpu) return gpu.error();
        std::vector<GpuImage> targets_made;
        for (int side = 0; side < 2; ++side) {
            auto target = create_image(context, VK_IMAGE_TYPE_2D, VK_FORMAT_R8G8B8A8_UNORM, {width, height, 1},
                                       VK_IMAGE_USAGE_STORAGE_BIT, "replay bench target");
            if (!target) {
                for (GpuImage& image : targets_made) destroy_image(context, image);
                destroy_gpu_adf(context, *gpu);
                return target.error();
            }
            targets_made.push_back(*target);
        }
        Result<void> status = success();
        // Both sides bound and recorded first, then their frames in turn, so that a slow spell
        // of a shared machine falls on both alike. Each has its own target.
        std::vector<std::unique_ptr<Replay>> replays;
        std::vector<TraceOptions> options(2);
        for (bool on_gpu : {false, true}) {
            TraceOptions& option = options[on_gpu ? 1 : 0];
            option.max_steps = bench.trace.max_steps;
            option.hit_epsilon = bench.trace.hit_epsilon;
            option.depth = option.normal = false;
            option.cull_tiles_on_gpu = on_gpu;
            TraceTargets targets;
            targets.width = width;
            targets.height = height;
            targets.colour = {targets_made[on_gpu ? 1 : 0].view, VK_FORMAT_R8G8B8A8_UNORM};
            const std::uint32_t count = std::uint32_t(std::max<std::size_t>(1, input.instances.size()));
            auto binding = tracer.bind(*gpu, targets, count, Recording::replayable);
            if (!binding) {
                status = binding.error();
                break;
            }
            replays.push_back(std::make_unique<Replay>(context, tracer, *binding));
            if (status = record(*replays.back(), *gpu, targets_made[on_gpu ? 1 : 0], option); !status) break;
        }
        Timings timings[2];
        for (int frame = 0; frame < bench.warmup + bench.frames && status; ++frame) {
            Orbit orbit = bench.orbit;
            orbit.azimuth_degrees += float(frame);
            const Camera camera = orbit_camera(orbit, input.bbox_min, input.bbox_max, bench.fov_degrees);
            const TraceCamera trace = trace_camera(camera, width, height);
            for (std::size_t side = 0; side < 2 && status; ++side) {
                Replay& replay = *replays[side];
                Timings& t = timings[side];
                const auto start = std::chrono::steady_clock::now();
                status = tracer.write_frame(replay.binding, *gpu, trace, options[side], input.instances);
                const double write_ms =
                    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
                if (!status) break;
                VkSubmitInfo submit{};
                submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
                submit.commandBufferCount = 1;
                submit.pCommandBuffers = &replay.cmd;
                std::uint64_t stamps[kTraceTimestamps] = {};
                if (vkQueueSubmit(context.queue(), 1, &submit, replay.fence) != VK_SUCCESS ||
                    vkWaitForFences(context.device(), 1, &replay.fence, VK_TRUE, UINT64_MAX) != VK_SUCCESS ||
                    vkResetFences(context.device(), 1, &replay.fence) != VK_SUCCESS ||
                    vkGetQueryPoolResults(context.device(), replay.queries, 0, kTraceTimestamps, sizeof stamps, stamps,
                                          sizeof stamps[0],
                                          VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT) != VK_SUCCESS) {
                    status = Error{"a replayed frame failed to run"};
                    break;
                }
                if (frame < bench.warmup) continue;
                t.write_ms.push_back(write_ms);
                t.traced_tiles.push_back(double(static_cast<const std::uint32_t*>(replay.counts.mapped)[0]));
                t.culling_ms.push_back(timestamp_ms(context, stamps[0], stamps[1]));
                t.traced_ms.push_back(timestamp_ms(context, stamps[1], stamps[2]));
                t.misses_ms.push_back(timestamp_ms(context, stamps[2], stamps[3]));
                t.frame_ms.push_back(timestamp_ms(context, stamps[0], stamps[3]));
            }
        }
        for (std::size_t side = 0; side < 2 && status; ++side) {
            const Timings& t = timings[side];
            const bool on_gpu = side == 1;
            const double median[5] = {percentile(t.write_ms, 0.5), percentile(t.culling_ms, 0.5),
                                      percentile(t.traced_ms, 0.5), percentile(t.misses_ms, 0.5),
                                      percentile(t.frame_ms, 0.5)};
            const double tiles = percentile(t.traced_tiles, 0.5);
            std::printf("%-30s %9zu %6s %12.3f %12.3f %12.2f %12.2f %12.2f %12.0f\n", input.label.c_str(),
                        input.instances.size(), on_gpu ? "GPU" : "CPU", median[0], median[1], median[2], median[3],
                        median[4], tiles);
            results.push_back({{"mode", input.label},
                               {"instances", input.instances.size()},
                               {"cull_tiles_on_gpu", on_gpu},
                               {"width", width},
                               {"height", height},
                               {"frames", t.frame_ms.size()},
                               {"write_frame_median_ms", median[0]},
                               {"write_frame_p95_ms", percentile(t.write_ms, 0.95)},
                               {"culling_median_ms", median[1]},
                               {"traced_median_ms", median[2]},
                               {"misses_median_ms", median[3]},
                               {"frame_median_ms", median[4]},
                               {"traced_tiles_median", tiles}});
        }
        replays.clear();
        for (GpuImage& image : targets_made) destroy_image(context, image);
        destroy_gpu_adf(context, *gpu);
        if (!status) return status.error();
    }
    std::printf(
        "(%ux%u on %s; write_frame: CPU wall clock; the rest GPU timestamps; culling: the GPU culling pass, "
        "0 when write_frame culls on the CPU; tiles traced: of the frame's first indirect command; %d frames after %d "
        "warm-up, one submit and wait each)\n",
        width, height, context.device_name().c_str(), bench.frames, bench.warmup);
    return results;
}

}  // namespace vkadf::cli
