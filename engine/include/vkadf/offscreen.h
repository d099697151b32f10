// Offscreen frames for tools, tests and benchmarks: the tracer (vkadf/tracer.h) into images this
// renderer owns, timed with GPU timestamps and read back into a Frame (vkadf/image.h).
#pragma once

#include <cstdint>
#include <memory>
#include <span>

#include <glm/glm.hpp>

#include "vkadf/camera.h"
#include "vkadf/gpu.h"
#include "vkadf/image.h"
#include "vkadf/tracer.h"

namespace vkadf {

struct FrameTiming {
    double gpu_ms = 0.0;     // between timestamps around the dispatch
    double wall_ms = 0.0;    // submit to fence, on the host
    double record_ms = 0.0;  // CPU time of Tracer::record (tile culling, commands), before the submit
    // The GPU time of record()'s stages (TraceOptions::timestamp_pool), where the queue has
    // timestamps: the tile-list update, the traced tiles, the tiles of misses.
    double update_ms = 0.0, traced_ms = 0.0, misses_ms = 0.0;
};

// Renders offscreen into images it owns and reads them back into a Frame.
class OffscreenRenderer {
public:
    static Result<std::unique_ptr<OffscreenRenderer>> create(Context& context, Tracer& tracer, std::uint32_t width,
                                                             std::uint32_t height);
    ~OffscreenRenderer();
    OffscreenRenderer(const OffscreenRenderer&) = delete;
    OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

    // read_back = false renders and times only (benchmarks).
    Result<Frame> render(const GpuAdf& adf, const Camera& camera, const TraceOptions& options,
                         FrameTiming* timing = nullptr, bool read_back = true);
    Result<Frame> render(const GpuAdf& adf, const TraceCamera& camera, const TraceOptions& options,
                         FrameTiming* timing = nullptr, bool read_back = true,
                         const glm::mat4& model = glm::mat4(1.0f));
    // Instances of the GpuAdf's ADFs (the nearest hit of all of them in each pixel).
    Result<Frame> render(const GpuAdf& adf, const TraceCamera& camera, const TraceOptions& options,
                         std::span<const TraceInstance> instances, FrameTiming* timing = nullptr,
                         bool read_back = true);

    // Benchmarks: `timings.size()` frames (1..kMaxTimedFrames) of one camera recorded into one
    // command buffer and submitted once, so that no frame pays a submit and a wait of its own;
    // nothing is read back. Each frame's GPU times come from its own timestamps; wall_ms is the
    // batch's wall time divided among its frames.
    static constexpr std::uint32_t kMaxTimedFrames = 16;
    Result<void> time_frames(const GpuAdf& adf, const Camera& camera, const TraceOptions& options,
                             std::span<FrameTiming> timings);
    // The same for instances of the GpuAdf's ADFs (a scene), seen by `camera`.
    Result<void> time_frames(const GpuAdf& adf, const TraceCamera& camera, const TraceOptions& options,
                             std::span<const TraceInstance> instances, std::span<FrameTiming> timings);

    struct Impl;

private:
    explicit OffscreenRenderer(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace vkadf
