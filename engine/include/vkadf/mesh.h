// Stage 1 of the pipeline: a triangle mesh in glTF world coordinates.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "vkadf/result.h"

namespace vkadf {

struct Mesh {
    std::vector<glm::vec3> positions;   // world space (node transforms applied)
    std::vector<glm::uvec3> triangles;  // indices into positions, all in range
    glm::vec3 bbox_min{0.0f};           // of all positions
    glm::vec3 bbox_max{0.0f};
    std::string source;                 // file name, for messages
};

// Loads all TRIANGLES primitives of all nodes of the default scene (scene 0 when none is
// marked) of a .glb or .gltf file, with node transforms (matrix or TRS) applied, as
// bench/CONVENTIONS.md says. Indexed or not; 8/16/32-bit indices; sparse accessors are
// refused. Fails with a message naming the file and the reason on anything malformed:
// missing or short buffers, accessors out of bounds, non-finite positions, zero triangles.
Result<Mesh> load_gltf(const std::string& path);
// The same from bytes already in memory (a .glb or JSON .gltf without external buffers).
Result<Mesh> load_gltf_from_memory(const std::uint8_t* data, std::size_t size,
                                   const std::string& name);

struct MeshTopology {
    std::size_t unique_positions = 0;      // after merging identical positions
    std::size_t boundary_edges = 0;        // edges used by one triangle
    std::size_t nonmanifold_edges = 0;     // edges used by more than two triangles
    std::size_t degenerate_triangles = 0;  // zero area (or repeated vertex)
    std::size_t components = 0;            // connected pieces (through shared positions)
    bool closed() const { return boundary_edges == 0 && nonmanifold_edges == 0; }
};
MeshTopology analyze_topology(const Mesh& mesh);

}  // namespace vkadf
