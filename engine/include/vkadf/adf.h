// Stage 4 of the pipeline: the adaptively sampled distance field as it is stored, validated,
// sampled and saved (the builder that makes one is vkadf/build.h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "vkadf/result.h"

namespace vkadf {

// trilinear_normals is the chapter's "trilinear ADF with smooth normals": trilinear distance,
// shading normals interpolated (trilinearly) from gradients stored at the corners.
enum class Mode : std::uint32_t { trilinear = 0, pseudo_tricubic = 1, tricubic = 2, trilinear_normals = 3 };
inline constexpr std::uint32_t kModeCount = 4;
inline bool is_known_mode(std::uint32_t mode) { return mode < kModeCount; }
const char* to_string(Mode mode);
Result<Mode> parse_mode(const std::string& text);
// How corner gradients are stored on the GPU (shaders/layout.h, "Corner samples"): oct16 is a
// unit vector in 16 bits (mean error 0.32 deg, max 0.63 deg: test_gpu_layout), half the
// memory of fp16, which keeps three fp16 components (the chapter's precision). Trilinear stores no
// gradients and ignores it.
enum class Gradients : std::uint32_t { oct16 = 0, fp16 = 1 };
const char* to_string(Gradients gradients);
Result<Gradients> parse_gradients(const std::string& text);

// Stored values per corner: 1 (f), 4 (f, fx, fy, fz: pseudo-tricubic, trilinear-normals) or
// 8 (+ fxy, fxz, fyz, fxyz: tricubic).
std::uint32_t values_per_corner(Mode mode);
// Bytes per corner slot on the GPU (shaders/layout.h, "Corner samples"): trilinear 2 (fp16 f);
// pseudo-tricubic and trilinear-normals 4 (oct16) or 8 (fp16); tricubic 4 more words' worth of
// fp16 mixed partials: 12 or 16.
std::uint32_t bytes_per_corner(Mode mode, Gradients gradients);

inline constexpr int kMinLevel = 1;
inline constexpr int kMaxLevel = 12;

// The octree as it is stored, uploaded and traced. Node words and corner layout are defined
// in shaders/layout.h. Corner values are in root units: distances divided by root_size,
// derivatives taken with respect to root-normalized coordinates (so fx, fy, fz are unchanged
// and the mixed partials are multiplied by root_size). That keeps fp16 precision independent
// of the model's scale. They are kept exactly as the GPU sees them (quantize_corners), so the
// C++ reconstruction and the GPU's agree to rounding of the arithmetic alone.
struct Adf {
    Mode mode = Mode::pseudo_tricubic;
    Gradients gradients = Gradients::oct16;
    std::uint32_t max_level = 0;  // deepest level allowed when it was built
    double max_error = 0.0;       // relative to root_size
    bool surface = true;          // surface ADF (only cells near the surface refined)
    glm::dvec3 root_min{0.0};     // the root cube, world space
    double root_size = 1.0;
    glm::vec3 bbox_min{0.0f};  // the mesh's bbox (cameras frame it)
    glm::vec3 bbox_max{0.0f};

    std::vector<std::uint32_t> nodes;         // breadth-first node words
    std::vector<std::uint32_t> leaf_corners;  // 8 corner-sample indices per leaf
    std::vector<float> corner_values;         // values_per_corner(mode) floats per corner

    std::size_t leaf_count() const { return leaf_corners.size() / 8; }
    std::size_t corner_count() const;
};

// Bytes the ADF takes on the GPU: the internal nodes, and the corners of the leaves in a perfect
// hash of their positions (shaders/layout.h). Primary rays cross empty leaves whole; their
// corners are there for what reads distances everywhere (occlusion, shadows, queries).
std::size_t gpu_bytes(const Adf& adf);
// The same, by buffer.
struct GpuFootprint {
    std::size_t node_bytes = 0;    // header and internal nodes
    std::size_t hash_bytes = 0;    // seeds of the corner hash
    std::size_t corner_bytes = 0;  // the slots
    std::size_t corners = 0;       // corners of all leaves (distinct positions)
    std::size_t slots = 0;
    std::size_t clear_leaves = 0;  // surface leaves the tracer crosses whole (shaders/layout.h: KIND_CLEAR)
    std::size_t bytes() const { return node_bytes + hash_bytes + corner_bytes; }
};
GpuFootprint gpu_footprint(const Adf& adf);
// The corner bytes of the other corner path (vkadf/gpu.h, CornerPath::image): the texels of one
// brick of 3x3x3 corners per internal node, before the image's rounding up to whole rows.
std::size_t corner_image_bytes(const Adf& adf);
// Rounds every corner value to what the GPU stores: fp16 values, gradients as adf.gradients
// says (oct16: unit vectors). build_adf's output already is; apply it to an ADF made by hand
// before holding GPU results against the C++ reconstruction.
void quantize_corners(Adf& adf);

// Checks every invariant the tracer relies on: node order (children after parents, so no
// cycles), indices in range, depth <= max_level, finite values, sizes that add up. Run by
// load_adf and before every upload.
Result<void> validate(const Adf& adf);

// Reconstruction at a world point: descends the octree to the leaf holding it (points outside
// the root are clamped to it) and evaluates the leaf's scheme. gradient, if given, receives
// the analytic gradient of the reconstruction (world space). level, if given, the leaf's level.
float sample(const Adf& adf, const glm::vec3& point, glm::vec3* gradient = nullptr, int* level = nullptr);

// .adf files: versioned, checksummed, validated on load (see engine/src/format/adf_file.cpp).
Result<void> save_adf(const Adf& adf, const std::string& path);
Result<Adf> load_adf(const std::string& path);
Result<Adf> parse_adf(const std::uint8_t* data, std::size_t size);
std::vector<std::uint8_t> serialize_adf(const Adf& adf);

}  // namespace vkadf
