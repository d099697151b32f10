// Offscreen rendering: the tracer into images owned here, timed with GPU timestamps, read back
// into a Frame for files, comparisons and benchmarks.
#include <algorithm>
#include <chrono>
#include <cstring>

#include "gpu/context_internal.h"
#include "gpu/resources.h"
#include "vkadf/offscreen.h"

namespace vkadf {

// The query pool: per frame of a batch, the frame's two timestamps (0, 1), then record()'s
// stage timestamps.
constexpr std::uint32_t kFirstStageTimestamp = 2;
constexpr std::uint32_t kFrameTimestamps = kFirstStageTimestamp + kTraceTimestamps;

struct OffscreenRenderer::Impl {
    Context* context = nullptr;
    Tracer* tracer = nullptr;
    std::uint32_t width = 0, height = 0;
    GpuImage colour, depth, normal, stats, hw_depth, instance;
    VkQueryPool queries = VK_NULL_HANDLE;
    TraceBinding binding;
    std::uint64_t bound_upload = 0;  // the upload `binding` was made for
    // The read-back buffer, kept from frame to frame: made on the first read-back, grown when a
    // frame reads back more outputs than before.
    HostBuffer read_back;

    ~Impl() {
        if (!context) return;
        if (binding.set) tracer->unbind(binding);
        for (GpuImage* image : {&colour, &depth, &normal, &stats, &hw_depth, &instance})
            destroy_image(*context, *image);
        if (queries) vkDestroyQueryPool(context->device(), queries, context->allocator());
        destroy_host_buffer(*context, read_back);
    }

    Result<void> bind(const GpuAdf& adf, std::size_t instances);
    // Records one frame: the images made writable, the trace between timestamps at frame
    // `slot` of the query pool.
    Result<void> record_frame(VkCommandBuffer cmd, const GpuAdf& adf, const TraceCamera& camera,
                              const TraceOptions& options, std::span<const TraceInstance> instances, std::uint32_t slot,
                              double& record_ms);
    // The GPU times of frame `slot` of the last submit, where the queue has timestamps.
    void read_timing(std::uint32_t slot, FrameTiming& timing) const;
};

OffscreenRenderer::OffscreenRenderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
OffscreenRenderer::~OffscreenRenderer() = default;

Result<std::unique_ptr<OffscreenRenderer>> OffscreenRenderer::create(Context& context, Tracer& tracer,
                                                                     std::uint32_t width, std::uint32_t height) {
    if (width == 0 || height == 0 || width > kMaxImageSide || height > kMaxImageSide)
        return Error{"image size " + std::to_string(width) + "x" + std::to_string(height) +
                     " is out of range: each side must be 1.." + std::to_string(kMaxImageSide)};
    auto impl = std::make_unique<Impl>();
    impl->context = &context;
    impl->tracer = &tracer;
    impl->width = width;
    impl->height = height;
    const VkExtent3D extent{width, height, 1};
    const VkImageUsageFlags usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
    struct Target {
        GpuImage* image;
        VkFormat format;
        const char* what;
    };
    for (const Target& t : {Target{&impl->colour, VK_FORMAT_R8G8B8A8_UNORM, "colour image"},
                            Target{&impl->depth, VK_FORMAT_R32_SFLOAT, "depth image"},
                            Target{&impl->normal, VK_FORMAT_R32G32B32A32_SFLOAT, "normal image"},
                            Target{&impl->stats, VK_FORMAT_R32_UINT, "statistics image"},
                            Target{&impl->hw_depth, VK_FORMAT_R32_SFLOAT, "hardware depth image"},
                            Target{&impl->instance, VK_FORMAT_R32_UINT, "instance image"}}) {
        auto image = create_image(context, VK_IMAGE_TYPE_2D, t.format, extent, usage, t.what);
        if (!image) return image.error();
        *t.image = image.value();
    }
    if (context.timestamp_valid_bits() > 0) {
        VkQueryPoolCreateInfo info{};
        info.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
        info.queryType = VK_QUERY_TYPE_TIMESTAMP;
        info.queryCount = kFrameTimestamps * kMaxTimedFrames;  // around record(), and its stages
        if (Result<void> s = vk_check(vkCreateQueryPool(context.device(), &info, context.allocator(), &impl->queries),
                                      "vkCreateQueryPool");
            !s)
            return s.error();
    }
    return std::unique_ptr<OffscreenRenderer>(new OffscreenRenderer(std::move(impl)));
}

Result<Frame> OffscreenRenderer::render(const GpuAdf& adf, const Camera& camera, const TraceOptions& options,
                                        FrameTiming* timing, bool read_back) {
    if (Result<void> s = validate(camera); !s) return s.error();
    return render(adf, trace_camera(camera, impl_->width, impl_->height), options, timing, read_back);
}

Result<Frame> OffscreenRenderer::render(const GpuAdf& adf, const TraceCamera& camera, const TraceOptions& options,
                                        FrameTiming* timing, bool read_back, const glm::mat4& model) {
    const TraceInstance instance{0, glm::dmat4(model), 0, glm::vec3(1.0f)};
    return render(adf, camera, options, std::span<const TraceInstance>(&instance, 1), timing, read_back);
}

Result<void> OffscreenRenderer::Impl::bind(const GpuAdf& adf, std::size_t instances) {
    if (bound_upload == adf.upload_id && binding.set && binding.max_instances >= instances) return success();
    if (binding.set) tracer->unbind(binding);
    TraceTargets targets;
    targets.width = width;
    targets.height = height;
    targets.colour = {colour.view, colour.format};
    targets.depth = {depth.view, depth.format};
    targets.normal = {normal.view, normal.format};
    targets.stats = {stats.view, stats.format};
    targets.hw_depth = {hw_depth.view, hw_depth.format};
    targets.instance = {instance.view, instance.format};
    auto made = tracer->bind(adf, targets, std::max<std::uint32_t>(1, std::uint32_t(instances)));
    if (!made) return made.error();
    binding = made.value();
    bound_upload = adf.upload_id;
    return success();
}

Result<void> OffscreenRenderer::Impl::record_frame(VkCommandBuffer cmd, const GpuAdf& adf, const TraceCamera& camera,
                                                   const TraceOptions& options,
                                                   std::span<const TraceInstance> instances, std::uint32_t slot,
                                                   double& record_ms) {
    // Every pixel is rewritten, so earlier contents are discarded; the source stages order this
    // frame after the previous frame's dispatch and read-back, and its writes (the previous frame
    // may be in the same command buffer: time_frames) are made available before the transition.
    const ImageUse before{VK_IMAGE_LAYOUT_UNDEFINED,
                          VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                          VK_ACCESS_SHADER_WRITE_BIT};
    for (GpuImage* image : {&colour, &depth, &normal, &stats, &hw_depth, &instance})
        image_barrier(cmd, image->image, before, kImageComputeStorageWrite);
    const std::uint32_t first = slot * kFrameTimestamps;
    if (queries) vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries, first);
    const auto record_start = std::chrono::steady_clock::now();
    TraceOptions staged = options;
    staged.timestamp_pool = queries;
    staged.first_timestamp = first + kFirstStageTimestamp;
    Result<void> recorded = tracer->record(cmd, binding, adf, camera, staged, instances);
    record_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - record_start).count();
    if (queries) vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries, first + 1);
    return recorded;
}

void OffscreenRenderer::Impl::read_timing(std::uint32_t slot, FrameTiming& timing) const {
    timing.gpu_ms = timing.wall_ms;
    if (!queries) return;
    std::uint64_t stamps[kFrameTimestamps] = {};
    if (vkGetQueryPoolResults(context->device(), queries, slot * kFrameTimestamps, kFrameTimestamps, sizeof(stamps),
                              stamps, sizeof(std::uint64_t),
                              VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT) != VK_SUCCESS)
        return;
    auto ms = [&](int from, int to) { return timestamp_ms(*context, stamps[from], stamps[to]); };
    // The order of record()'s stage timestamps is documented at TraceOptions.
    const int stage = int(kFirstStageTimestamp);
    timing.gpu_ms = ms(0, 1);
    timing.update_ms = ms(stage, stage + 1);
    timing.traced_ms = ms(stage + 1, stage + 2);
    timing.misses_ms = ms(stage + 2, stage + 3);
}

Result<Frame> OffscreenRenderer::render(const GpuAdf& adf, const TraceCamera& camera, const TraceOptions& options,
                                        std::span<const TraceInstance> instances, FrameTiming* timing, bool read_back) {
    Impl& r = *impl_;
    if (Result<void> s = r.bind(adf, instances.size()); !s) return s.error();

    // A tool, not a frame loop: the effects' pipelines are made the first time they are asked for.
    if (needs_effects(options))
        if (Result<void> s = r.tracer->prepare(trace_kind(adf, r.colour.format, true)); !s) return s.error();

    // The images read back, packed one after the other into the read-back buffer.
    struct Read {
        const GpuImage* image;
        VkDeviceSize offset;
    };
    std::vector<Read> reads;
    VkDeviceSize read_bytes = 0;
    if (read_back) {
        for (auto [image, wanted] :
             {std::pair{&r.colour, true}, std::pair{&r.depth, options.depth}, std::pair{&r.normal, options.normal},
              std::pair{&r.stats, options.stats}, std::pair{&r.hw_depth, options.hw_depth},
              std::pair{&r.instance, options.instance}}) {
            if (!wanted) continue;
            reads.push_back({image, read_bytes});
            read_bytes += (packed_size(*image) + 15) / 16 * 16;  // offsets a multiple of every texel size
        }
        if (r.read_back.buffer.size < read_bytes) {
            destroy_host_buffer(*r.context, r.read_back);
            auto buffer = create_host_buffer(*r.context, read_bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                             "offscreen read-back buffer");
            if (!buffer) return buffer.error();
            r.read_back = buffer.value();
        }
    }

    Result<void> recorded = success();
    double record_ms = 0.0;
    const auto start = std::chrono::steady_clock::now();
    // One submit for the frame: the trace, then the copies of its images into the read-back buffer.
    Result<void> submitted = submit_and_wait(*r.context, [&](VkCommandBuffer cmd) {
        if (r.queries) vkCmdResetQueryPool(cmd, r.queries, 0, kFrameTimestamps);
        recorded = r.record_frame(cmd, adf, camera, options, instances, 0, record_ms);
        if (!recorded || reads.empty()) return;
        // The images stay in TRANSFER_SRC_OPTIMAL: the next frame discards their contents anyway.
        for (const Read& read : reads) {
            image_barrier(cmd, read.image->image, kImageComputeStorageWrite, kImageTransferSrc);
            record_image_copy(cmd, *read.image, r.read_back.buffer.buffer, read.offset);
        }
        buffer_barrier(cmd, r.read_back.buffer.buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
    });
    const auto end = std::chrono::steady_clock::now();
    if (!recorded) return recorded.error();
    if (!submitted) return submitted.error();

    if (timing) {
        timing->wall_ms = std::chrono::duration<double, std::milli>(end - start).count();
        timing->record_ms = record_ms;
        r.read_timing(0, *timing);
    }

    Frame frame;
    frame.width = int(r.width);
    frame.height = int(r.height);
    if (!read_back) return frame;
    const std::size_t pixels = std::size_t(r.width) * r.height;
    const auto* bytes = static_cast<const std::uint8_t*>(r.read_back.mapped);
    auto at = [&](const GpuImage& image) {
        for (const Read& read : reads)
            if (read.image == &image) return bytes + read.offset;
        return bytes;
    };
    frame.colour.assign(at(r.colour), at(r.colour) + pixels * 4);
    if (options.depth) {
        frame.depth.resize(pixels);
        std::memcpy(frame.depth.data(), at(r.depth), pixels * sizeof(float));
    }
    if (options.normal) {
        frame.normal.resize(pixels);
        const float* n = reinterpret_cast<const float*>(at(r.normal));
        for (std::size_t i = 0; i < pixels; ++i) frame.normal[i] = glm::vec3(n[4 * i], n[4 * i + 1], n[4 * i + 2]);
    }
    if (options.stats) {
        frame.stats.resize(pixels);
        std::memcpy(frame.stats.data(), at(r.stats), pixels * sizeof(std::uint32_t));
    }
    if (options.hw_depth) {
        frame.hw_depth.resize(pixels);
        std::memcpy(frame.hw_depth.data(), at(r.hw_depth), pixels * sizeof(float));
    }
    if (options.instance) {
        frame.instance.resize(pixels);
        std::memcpy(frame.instance.data(), at(r.instance), pixels * sizeof(std::uint32_t));
    }
    return frame;
}

Result<void> OffscreenRenderer::time_frames(const GpuAdf& adf, const Camera& camera, const TraceOptions& options,
                                            std::span<FrameTiming> timings) {
    if (Result<void> s = validate(camera); !s) return s;
    const TraceInstance instance{0, glm::dmat4(1.0), 0, glm::vec3(1.0f)};
    return time_frames(adf, trace_camera(camera, impl_->width, impl_->height), options,
                       std::span<const TraceInstance>(&instance, 1), timings);
}

Result<void> OffscreenRenderer::time_frames(const GpuAdf& adf, const TraceCamera& trace, const TraceOptions& options,
                                            std::span<const TraceInstance> instances, std::span<FrameTiming> timings) {
    if (timings.empty() || timings.size() > kMaxTimedFrames)
        return Error{"time_frames: 1.." + std::to_string(kMaxTimedFrames) + " frames per batch, not " +
                         std::to_string(timings.size()),
                     ErrorKind::invalid_argument};
    Impl& r = *impl_;
    if (Result<void> s = r.bind(adf, instances.size()); !s) return s;
    if (needs_effects(options))
        if (Result<void> s = r.tracer->prepare(trace_kind(adf, r.colour.format, true)); !s) return s;
    const std::uint32_t count = std::uint32_t(timings.size());
    Result<void> recorded = success();
    std::vector<double> record_ms(count, 0.0);
    const auto start = std::chrono::steady_clock::now();
    Result<void> submitted = submit_and_wait(*r.context, [&](VkCommandBuffer cmd) {
        if (r.queries) vkCmdResetQueryPool(cmd, r.queries, 0, kFrameTimestamps * count);
        for (std::uint32_t i = 0; i < count && recorded; ++i)
            recorded = r.record_frame(cmd, adf, trace, options, instances, i, record_ms[i]);
    });
    const auto end = std::chrono::steady_clock::now();
    if (!recorded) return recorded;
    if (!submitted) return submitted;
    const double wall_ms = std::chrono::duration<double, std::milli>(end - start).count() / count;
    for (std::uint32_t i = 0; i < count; ++i) {
        timings[i].wall_ms = wall_ms;
        timings[i].record_ms = record_ms[i];
        r.read_timing(i, timings[i]);
    }
    return success();
}

}  // namespace vkadf
