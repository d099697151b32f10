// What Tracer::record works out on the CPU for a frame, before it records anything: each
// instance's record and world bounds, the BVH over them, and the list of image tiles worth
// tracing (shaders/layout.h, "Scenes" and "The tile list"). Plain data, tested on its own.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "vkadf/gpu.h"
#include "vkadf/tracer.h"

namespace vkadf {

// A camera as the tracer's rays are made from it: eye + s (forward + x right + y up).
struct RayCamera {
    glm::vec3 eye{0.0f}, forward{0.0f}, right{0.0f}, up{0.0f};
};

struct FrameInstances {
    std::vector<glm::uvec4> records;           // layout::INSTANCE_TEXELS per instance
    std::vector<glm::uvec4> bvh;               // layout::BVH_NODE_TEXELS per node
    std::vector<RayCamera> cameras;            // the camera in each instance's root units, as the shader reads it
    std::vector<glm::dvec3> box_min, box_max;  // each instance's world bounds (where its hits can be)
};

// Checks the instances (ADF indices, finite and invertible transforms, ids) and computes what
// the shader reads of them.
Result<FrameInstances> plan_instances(const GpuAdf& adf, const TraceCamera& camera,
                                      std::span<const TraceInstance> instances);

// The tracer's similarity (layout.h: INSTANCE_SIMILARITY): a rotation, translation and uniform
// scale, within 1e-4 of the scale, without a mirror.
bool is_similarity_without_mirror(const glm::dmat4& transform);

// Record texel 10.w of an instance (shaders/layout.h, "Scenes"): the least world units per root
// unit over all directions, so that a root-units distance times it bounds the world distance
// from below. A similarity (rotation, translation, uniform scale; no mirror): its scale times the
// root side, exactly the world distance per root unit; any other map: the smallest singular value
// of the root-to-world map, less 1e-6 of it (power iteration, so that rounding keeps it a bound).
float least_world_per_root(const glm::dmat4& transform, const glm::dvec3& root_min, double root_size);

// Where an instance's surface can be, in world space: the box of its ADF's occupied cells
// (GpuAdfInfo) mapped by root_to_world, with a margin for rounding; what the BVH is built over.
void occupied_world_box(const glm::dmat4& root_to_world, const glm::dvec3& occupied_min, const glm::dvec3& occupied_max,
                        glm::dvec3& lo, glm::dvec3& hi);
// A box as the BVH holds it, in floats rounded outwards (so that it never loses a point).
void float_box(const glm::dvec3& lo, const glm::dvec3& hi, glm::vec3& flo, glm::vec3& fhi);

// A BVH over boxes, in the layout of shaders/layout.h: binned surface area heuristic splits
// (median splits where no bin split exists or fits), at most BVH_MAX_DEPTH levels of nodes for
// any count up to MAX_INSTANCES; leaves hold one box each.
std::vector<glm::uvec4> build_bvh(const std::vector<glm::dvec3>& box_min, const std::vector<glm::dvec3>& box_max);

// The tile list of a frame (layout.h, "The tile list"): the tiles to trace, then the tiles of
// misses.
struct TileList {
    std::vector<std::uint32_t> codes;
    std::uint32_t traced = 0;  // codes[0, traced) are traced
};
TileList plan_tiles(std::uint32_t width, std::uint32_t height, const TraceCamera& camera, const GpuAdf& adf,
                    std::span<const TraceInstance> instances, const FrameInstances& frame, bool cull);

}  // namespace vkadf
