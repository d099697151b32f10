// `vkadf bench --host-lighting`: the GPU time of the host-geometry pass (HostLighting::record,
// soft shadows and occlusion both on) at the bench size. The host's geometry is a ground plane
// under each input, seen by the bench's camera; its depth buffer is made on the CPU as a raster
// would write it (clip z / clip w, R32_SFLOAT), normals derived from it.
#pragma once

#include <span>

#include "bench_replay.h"
#include "cli.h"

namespace vkadf::cli {

struct HostLightingBench {
    glm::ivec2 size{512, 512};
    int frames = 20, warmup = 3;
    Orbit orbit;
    float fov_degrees = 40.0f;
};

// Prints one table and returns one JSON entry per input (ReplayInput: its ADFs, instances and
// the scene's bounds), each frame one submit with timestamps around record().
Result<Json> bench_host_lighting(Context& context, std::span<const ReplayInput> inputs, const HostLightingBench& bench);

}  // namespace vkadf::cli
