// Internal helpers of topology.cpp shared with the distance oracle (pseudonormals need the
// same position merge that decides whether a mesh is closed).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "vkadf/mesh.h"

namespace vkadf {

// For every vertex, the id of its position class: vertices with exactly identical positions
// get the same id, ids are 0..unique_count-1.
std::vector<std::uint32_t> merge_identical_positions(const Mesh& mesh, std::size_t* unique_count);

// Zero area (exactly, in double from the stored floats), which includes repeated vertices.
bool is_degenerate(const Mesh& mesh, const glm::uvec3& triangle);

}  // namespace vkadf
