// The ADF as the GPU holds it (shaders/layout.h: "The octree on the GPU", "Corner samples"):
// internal nodes with their children's kinds (surface leaves whose reconstruction provably stays
// above the max error marked clear), and the corner samples of surface leaves in a
// perfect hash of their positions, quantized as the GPU stores them. upload_adf sends exactly
// these arrays; the C++ descent and lookup here are what the tests hold against the octree.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "shaders/layout.h"
#include "vkadf/adf.h"
#include "vkadf/gpu.h"

namespace vkadf {

struct GpuLayout {
    layout::AdfHeader header{};
    std::vector<std::uint32_t> entries;  // the entry grid, layout::ENTRY_CELLS words
    std::vector<glm::uvec2> nodes;       // internal nodes, breadth-first
    std::vector<std::uint32_t> buckets;  // two 16-bit seeds per word
    std::vector<std::uint32_t> corners;  // the slots (hash path; empty on the image path)
    // Image path (layout.h: "bricks in a 3D image"): brick n holds internal node n's corners,
    // BRICK_SIDE^3 corners x then y then z, brick_corner_halves(mode, gradients) halves each
    // (the slot's words, low half first).
    std::vector<std::uint16_t> bricks;
    std::uint32_t brick_count = 0;
    CornerPath corner_path = CornerPath::hash;
    std::size_t stored_corners = 0;  // distinct corner positions of all leaves
    std::size_t clear_leaves = 0;    // surface leaves marked KIND_CLEAR

    std::size_t node_bytes() const { return sizeof(header) + entries.size() * 4 + nodes.size() * sizeof(glm::uvec2); }
    // The node buffer as uploaded: header, entry grid, internal nodes.
    std::vector<std::uint8_t> node_buffer() const;
    std::size_t bucket_bytes() const { return buckets.size() * 4; }
    std::size_t corner_bytes() const { return corners.size() * 4; }
    std::size_t brick_bytes() const { return bricks.size() * 2; }
    std::size_t bytes() const { return node_bytes() + bucket_bytes() + corner_bytes(); }
};

// Fails (with a message) only if two corners at one position hold different values, which no
// builder output does, or if no perfect hash is found. The image path builds bricks instead of
// the hash (its bucket and slot counts are 0).
Result<GpuLayout> encode_gpu_layout(const Adf& adf, CornerPath corner_path = CornerPath::hash);

// The cells of level OCCUPANCY_LEVEL that can hold the surface (covered by a surface leaf, or
// holding one), as x | y << 8 | z << 16, in x-fastest order: what the tracer projects to find
// the image tiles worth tracing (TraceOptions::cull_tiles). From the entry grid and the nodes
// just below it; validate(gpu) first.
inline constexpr std::uint32_t OCCUPANCY_LEVEL = layout::ENTRY_LEVEL + 1;
std::vector<std::uint32_t> occupied_cells(const GpuLayout& gpu);
// The box of occupied cells in root units (0 to 0 for none): every surface leaf lies inside it.
void occupied_box(const std::vector<std::uint32_t>& cells, glm::dvec3& lo, glm::dvec3& hi);
// An occupied cell's code and its integer position at OCCUPANCY_LEVEL.
inline std::uint32_t occupied_cell_code(const glm::uvec3& cell) { return cell.x | cell.y << 8 | cell.z << 16; }
inline glm::uvec3 occupied_cell_position(std::uint32_t code) { return {code & 0xFFu, (code >> 8) & 0xFFu, code >> 16}; }

// Checks every index the shaders follow: node children after their parent and in range,
// kinds known, the hash sizes non-zero and the buffers as long as they say. upload_adf runs it.
Result<void> validate(const GpuLayout& gpu);

// The C++ mirror of shaders/adf.glsl. `local` in root units.
struct GpuLeaf {
    std::uint32_t kind = layout::KIND_EMPTY;
    std::uint32_t level = 0;
    glm::uvec3 cell{0};       // integer position at its level
    std::uint32_t brick = 0;  // its parent's node index: its corners' brick (image path)
};
GpuLeaf gpu_find_leaf(const GpuLayout& gpu, glm::vec3 local);
std::uint32_t gpu_corner_slot(const GpuLayout& gpu, glm::uvec3 position);
// The values of a slot as the shader decodes them (values_per_corner(mode) floats).
void gpu_corner_values(const GpuLayout& gpu, std::uint32_t slot, float* values);
// The values of a slot's words (a trilinear half in the low bits of words[0]).
void decode_slot(Mode mode, Gradients gradients, const std::uint32_t* words, float* values);

// The values of a brick corner (values_per_corner(mode) floats) as the shader reads them;
// `at` in 0..2 on each axis.
void gpu_brick_values(const GpuLayout& gpu, std::uint32_t brick, glm::uvec3 at, float* values);

// How `bricks` bricks lie in the image path's 3D image (layout.h): 2^row_shift_x x 2^row_shift_y
// bricks across, as many deep as they need; extent in texels. Fails, saying what the bricks need,
// where a side would exceed max_side texels (the device's maxImageDimension3D).
struct BrickImageShape {
    std::uint32_t row_shift_x = 0, row_shift_y = 0;
    glm::uvec3 extent{0};
};
Result<BrickImageShape> brick_image_shape(std::uint64_t bricks, std::uint32_t max_side);
// The texel format of the image's corners (layout.h): the hash slot's words, unsigned.
VkFormat brick_format(Mode mode, Gradients gradients);

// Quantization as the GPU stores corners.
float round_to_fp16(float value);
// Two signed bytes (u, v), -127..127 each: the nearest of the 4 codes around the direction.
std::uint16_t encode_octahedral(glm::vec3 direction);
glm::vec3 decode_octahedral(std::uint32_t code);  // as the shader decodes it
// Rounds the values of one corner (values_per_corner(mode) floats) to what the GPU decodes.
void quantize_corner(Mode mode, Gradients gradients, float* values);

}  // namespace vkadf
