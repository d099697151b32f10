// Evaluates the GPU's reconstruction (the tracer's own descent and 7 steps) at world points,
// so the tests can hold it against the C++ reference.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "vkadf/gpu.h"

namespace vkadf {

struct ProbeResults {
    std::vector<glm::vec4> values;         // world distance, gradient
    std::vector<std::uint32_t> leaf_nodes; // node index of the leaf each point fell in
};

Result<ProbeResults> probe_field(Context& context, const GpuAdf& adf, const std::vector<glm::vec3>& points);

}  // namespace vkadf
