#include "format/octree.h"

#include "format/gpu_layout.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "shaders/layout.h"
#include "vkadf/reconstruct.h"

namespace vkadf {

namespace L = layout;

std::size_t Adf::corner_count() const {
    const std::uint32_t n = values_per_corner(mode);
    return n ? corner_values.size() / n : 0;
}

GpuFootprint gpu_footprint(const Adf& adf) {
    auto gpu = encode_gpu_layout(adf);
    if (!gpu) return {};
    return {gpu->node_bytes(),   gpu->bucket_bytes(), gpu->corner_bytes(),
            gpu->stored_corners, gpu->header.hash.y,  gpu->clear_leaves};
}

std::size_t gpu_bytes(const Adf& adf) { return gpu_footprint(adf).bytes(); }

std::size_t corner_image_bytes(const Adf& adf) {
    std::size_t internal = 0;
    for (std::uint32_t word : adf.nodes) internal += L::file_node_type(word) == L::FILE_NODE_INTERNAL;
    return std::max<std::size_t>(internal, 1) * L::BRICK_SIDE * L::BRICK_SIDE * L::BRICK_SIDE *
           L::brick_corner_halves(std::uint32_t(adf.mode), std::uint32_t(adf.gradients)) * 2;
}

void root_cube(glm::vec3 bbox_min, glm::vec3 bbox_max, glm::dvec3& root_min, double& root_size) {
    const glm::dvec3 lo(bbox_min), hi(bbox_max);
    const glm::dvec3 extent = hi - lo;
    root_size = 1.02 * std::max({extent.x, extent.y, extent.z});
    if (!(root_size > 0.0)) root_size = 1.0;  // a degenerate mesh still gets a finite cube
    root_min = 0.5 * (lo + hi) - glm::dvec3(0.5 * root_size);
}

Result<void> validate(const Adf& adf) {
    auto fail = [](const std::string& what) { return Result<void>(Error{"invalid ADF: " + what}); };
    if (!is_known_mode(std::uint32_t(adf.mode))) return fail("unknown reconstruction mode");
    if (adf.gradients != Gradients::oct16 && adf.gradients != Gradients::fp16) return fail("unknown gradient format");
    if (adf.max_level < std::uint32_t(kMinLevel) || adf.max_level > std::uint32_t(kMaxLevel))
        return fail("max level " + std::to_string(adf.max_level) + " is outside 1.." + std::to_string(kMaxLevel));
    if (!std::isfinite(adf.root_size) || !(adf.root_size > 0.0) || !std::isfinite(adf.root_min.x) ||
        !std::isfinite(adf.root_min.y) || !std::isfinite(adf.root_min.z))
        return fail("root cube is not finite");
    // The tracer and the reference reconstruction work in float: the root cube must be a normal
    // float, far from overflow, or descents divide by zero or convert NaN to integers.
    const float root_f = float(adf.root_size);
    if (!std::isnormal(root_f) || root_f < 1e-20f || root_f > 1e20f)
        return fail("root cube side " + std::to_string(adf.root_size) + " is outside 1e-20..1e20");
    for (int a = 0; a < 3; ++a)
        if (std::fabs(adf.root_min[a]) > 1e20 || std::fabs(adf.root_min[a] + adf.root_size) > 1e20)
            return fail("root cube lies beyond 1e20 from the origin");
    if (!std::isfinite(adf.max_error) || !(adf.max_error > 0.0)) return fail("max error is not positive");
    for (int a = 0; a < 3; ++a)
        if (!std::isfinite(adf.bbox_min[a]) || !std::isfinite(adf.bbox_max[a]))
            return fail("bounding box is not finite");

    const std::uint32_t per_corner = values_per_corner(adf.mode);
    if (adf.corner_values.size() % per_corner != 0) return fail("corner values do not add up to whole corners");
    const std::size_t corners = adf.corner_count();
    if (corners == 0) return fail("no corner samples");
    if (corners > L::MAX_CORNERS) return fail("more than " + std::to_string(L::MAX_CORNERS) + " corner samples");
    for (float v : adf.corner_values)
        if (!std::isfinite(v) || std::fabs(v) > 65504.0f) return fail("a corner value is not finite");

    if (adf.leaf_corners.size() % L::CORNERS_PER_LEAF != 0) return fail("leaf table is not 8 corners per leaf");
    const std::size_t leaves = adf.leaf_count();
    if (leaves > L::FILE_NODE_PAYLOAD_MASK) return fail("too many leaves");
    for (std::uint32_t c : adf.leaf_corners)
        if (c >= corners)
            return fail("a leaf refers to corner " + std::to_string(c) + " of " + std::to_string(corners));

    const std::size_t count = adf.nodes.size();
    if (count == 0) return fail("no nodes");
    if (count > L::FILE_NODE_PAYLOAD_MASK) return fail("too many nodes");
    // Children strictly after their parent and every node but the root claimed by exactly one
    // parent: the nodes form a tree, so no descent can loop. Depth is checked on the way.
    std::vector<std::uint8_t> depth(count, 0xFF);
    depth[0] = 0;
    for (std::size_t i = 0; i < count; ++i) {
        if (depth[i] == 0xFF) return fail("node " + std::to_string(i) + " has no parent");
        const std::uint32_t word = adf.nodes[i];
        const std::uint32_t type = L::file_node_type(word), payload = L::file_node_payload(word);
        if (type == L::FILE_NODE_INTERNAL) {
            if (payload <= i || std::size_t(payload) + 8 > count)
                return fail("node " + std::to_string(i) + " has children out of order or out of range");
            if (depth[i] + 1u > adf.max_level)
                return fail("the octree is deeper than its max level " + std::to_string(adf.max_level));
            for (std::uint32_t c = 0; c < 8; ++c) {
                if (depth[payload + c] != 0xFF) return fail("node " + std::to_string(payload + c) + " has two parents");
                depth[payload + c] = std::uint8_t(depth[i] + 1);
            }
        } else if (type == L::FILE_NODE_SURFACE || type == L::FILE_NODE_EMPTY) {
            if (payload >= leaves) return fail("node " + std::to_string(i) + " refers to a missing leaf");
        } else {
            return fail("node " + std::to_string(i) + " has an unknown type");
        }
    }
    return success();
}

LeafLookup find_leaf(const Adf& adf, glm::vec3 local) {
    constexpr std::uint32_t kBits = L::MAX_LEVEL;
    local = glm::clamp(local, glm::vec3(0.0f), glm::vec3(1.0f));
    const glm::uvec3 q = glm::min(glm::uvec3(local * float(1u << kBits)), glm::uvec3((1u << kBits) - 1));
    LeafLookup r;
    std::uint32_t index = 0;
    for (std::uint32_t level = 0; level <= L::MAX_LEVEL; ++level) {
        const std::uint32_t word = adf.nodes[index];
        const std::uint32_t type = L::file_node_type(word);
        if (type != L::FILE_NODE_INTERNAL || level == L::MAX_LEVEL) {
            const float scale = float(1u << level);
            const glm::uvec3 origin = q >> (kBits - level);
            r.node = index;
            r.type = type;
            r.cell = origin;
            r.leaf = L::file_node_payload(word);
            r.level = int(level);
            r.size = 1.0f / scale;
            r.cell_min = glm::vec3(origin) / scale;
            r.uvw = glm::clamp(local * scale - glm::vec3(origin), glm::vec3(0.0f), glm::vec3(1.0f));
            return r;
        }
        const std::uint32_t shift = kBits - 1 - level;
        const std::uint32_t child = ((q.x >> shift) & 1u) | (((q.y >> shift) & 1u) << 1) | (((q.z >> shift) & 1u) << 2);
        index = L::file_node_payload(word) + child;
    }
    return r;  // not reached: validate() bounds the depth
}

float sample(const Adf& adf, const glm::vec3& point, glm::vec3* gradient, int* level) {
    const glm::vec3 local = (point - glm::vec3(adf.root_min)) / float(adf.root_size);
    const LeafLookup cell = find_leaf(adf, local);
    const Reconstruction r = reconstruct(adf.mode, cell_samples(adf, cell.leaf), cell.uvw, cell.size);
    if (gradient) *gradient = r.gradient;
    if (level) *level = cell.level;
    return r.value * float(adf.root_size);
}

}  // namespace vkadf
