// Offscreen images: what a render produces and how it is written and compared.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "vkadf/result.h"

namespace vkadf {

// Row 0 is the top row. Any of the planes may be empty when not rendered.
struct Frame {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> colour;     // RGBA8, straight alpha, sRGB-encoded
    std::vector<float> depth;             // t of the first hit; +inf on a miss
    std::vector<glm::vec3> normal;        // unit world normal; (0,0,0) on a miss
    std::vector<std::uint32_t> stats;     // per pixel: steps | cells << 16 (GPU tracer only)
    std::vector<float> hw_depth;          // clip z / clip w of the hit; 1 on a miss (GPU tracer only)
    std::vector<std::uint32_t> instance;  // the hit instance's id | instances entered << 24 (GPU tracer only)
};

// All writers write to a temporary file beside `path` and rename it into place only when
// complete, so a failure never leaves a partial file and never destroys an existing one.
Result<void> write_png(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgba);
Result<void> write_depth_exr(const std::string& path, const Frame& frame);   // 1 channel "Z"
Result<void> write_normal_exr(const std::string& path, const Frame& frame);  // "R","G","B"
Result<Frame> read_depth_exr(const std::string& path);
Result<Frame> read_normal_exr(const std::string& path);
// Factors 0..1 (occlusion, shadow) from the first channel of a PNG (8-bit, value / 255, no
// sRGB curve: `vkadf render --view ao|shadow`, the Embree peer's --ao) or of a one-channel EXR.
Result<std::vector<float>> read_factor_image(const std::string& path, int& width, int& height);

// The metrics of docs/conventions.md between a result and a reference.
struct FrameComparison {
    double hit_miss_disagreement = 0.0;  // fraction of all pixels
    std::size_t both_hit = 0;            // pixels where both hit
    double depth_error_median = 0.0;     // |t - t_ref| / diag over both-hit pixels
    double depth_error_p99 = 0.0;
    double normal_angle_mean = 0.0;  // degrees
    double normal_angle_p99 = 0.0;
};
// Needs depth planes in both; normals are compared where both frames have them.
Result<FrameComparison> compare_frames(const Frame& result, const Frame& reference, double diag);

// The occlusion goals of issue 18 (docs/conventions.md, "Occlusion"): how continuous an
// occlusion image is over smooth surface, and how far it is from a reference's.
struct OcclusionComparison {
    std::size_t hit = 0;           // pixels the result hits
    double mean_difference = 0.0;  // mean |occlusion - reference| over them; NaN without a reference
    std::size_t smooth_pairs = 0;  // neighbouring hit pixels whose depths differ by < 3 pixel footprints
    double jump_fraction = 0.0;    // of those, the fraction whose occlusion differs by more than 0.1
};
// `result` needs depth; `occlusion` holds its factors, `reference` (empty: none) another's of the
// same camera; `fov_degrees`: the vertical field of view, which sets a pixel's footprint.
Result<OcclusionComparison> compare_occlusion(const Frame& result, const std::vector<float>& occlusion,
                                              const std::vector<float>& reference, double fov_degrees);

// Shades a frame's normals for people to look at: a simple headlight-plus-key light on a
// neutral material, background grey. Used by the exact renderer and the heat maps.
std::vector<std::uint8_t> shade_normals(const Frame& frame, const glm::vec3& view_dir);
// A heat map (0 -> dark blue, 1 -> yellow) of a per-pixel value in [0, 1]; NaN -> background.
std::vector<std::uint8_t> heat_map(const std::vector<float>& values);
// The depth error of `result` against `reference` as a heat map: |t - t_ref| / diag, full scale
// at `scale`; white where one hits and the other misses. Frames of equal size with depth.
std::vector<std::uint8_t> depth_error_heat_map(const Frame& result, const Frame& reference, double diag,
                                               double scale = 2e-3);

}  // namespace vkadf
