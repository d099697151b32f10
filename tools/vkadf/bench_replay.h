// `vkadf bench --replayable`: frames recorded once and replayed (Tracer::record_replayable), with
// the tiles culled by write_frame() on the CPU and by the recorded culling pass on the GPU. It
// times write_frame() on the CPU clock and each stage of the replayed frame by GPU timestamps.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "cli.h"
#include "vkadf/tracer.h"

namespace vkadf::cli {

struct ReplayInput {
    std::string label;
    std::span<const Adf> adfs;
    std::vector<TraceInstance> instances;
    glm::vec3 bbox_min{0.0f}, bbox_max{0.0f};  // of the whole scene, for the orbit camera
};
struct ReplayBench {
    glm::ivec2 size{512, 512};
    int frames = 20, warmup = 3;
    Orbit orbit;
    float fov_degrees = 40.0f;
    TraceOptions trace;  // max steps and hit epsilon; the rest is the bench's
};

// Prints one table and returns one JSON entry per input and culling side. Each frame turns the
// orbit by one degree, so that every write_frame() has a new camera.
Result<Json> bench_replayable(Context& context, Tracer& tracer, std::span<const ReplayInput> inputs,
                              const ReplayBench& bench);

}  // namespace vkadf::cli
