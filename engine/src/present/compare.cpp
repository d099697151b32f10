// The frame metrics of docs/conventions.md: hit/miss disagreement over all pixels, and over
// pixels where both frames hit, the depth error relative to the bbox diagonal and the angle
// between normals.
#include <algorithm>
#include <cmath>
#include <limits>

#include "vkadf/image.h"

#include "util/statistics.h"

namespace vkadf {

namespace {

// +inf marks a miss; NaN (a broken renderer) is counted as a miss too, so that it shows up
// as disagreement instead of poisoning the depth statistics.
bool is_hit(float t) { return t < std::numeric_limits<float>::infinity(); }

// Angle in degrees; atan2 of |cross| and dot stays accurate for tiny angles, where acos of a
// dot product rounds to zero below ~0.03 degrees in float.
double angle_degrees(const glm::vec3& a, const glm::vec3& b) {
    const glm::dvec3 u(a), v(b);
    const double la = glm::length(u), lb = glm::length(v);
    // A hit without a usable normal is a renderer bug: count it as the worst case.
    if (!(la > 0.0) || !(lb > 0.0) || !std::isfinite(la) || !std::isfinite(lb)) return 180.0;
    return glm::degrees(std::atan2(glm::length(glm::cross(u, v)), glm::dot(u, v)));
}

}  // namespace

Result<FrameComparison> compare_frames(const Frame& result, const Frame& reference, double diag) {
    if (result.width != reference.width || result.height != reference.height)
        return Error{"cannot compare frames of different sizes: " + std::to_string(result.width) + "x" +
                     std::to_string(result.height) + " against a reference of " + std::to_string(reference.width) +
                     "x" + std::to_string(reference.height)};
    if (result.width <= 0 || result.height <= 0)
        return Error{"cannot compare empty frames (" + std::to_string(result.width) + "x" +
                     std::to_string(result.height) + ")"};
    if (!(diag > 0.0) || !std::isfinite(diag))
        return Error{"cannot compare frames: the bbox diagonal " + std::to_string(diag) + " must be a positive number"};
    const std::size_t pixels = std::size_t(result.width) * std::size_t(result.height);
    if (result.depth.size() != pixels)
        return Error{"cannot compare frames: the result has " + std::to_string(result.depth.size()) +
                     " depth values for " + std::to_string(pixels) + " pixels (render it with depth output)"};
    if (reference.depth.size() != pixels)
        return Error{"cannot compare frames: the reference has " + std::to_string(reference.depth.size()) +
                     " depth values for " + std::to_string(pixels) + " pixels"};
    const bool normals = result.normal.size() == pixels && reference.normal.size() == pixels;

    std::size_t disagree = 0;
    std::vector<double> depth_error, angle;
    for (std::size_t p = 0; p < pixels; ++p) {
        const bool a = is_hit(result.depth[p]), b = is_hit(reference.depth[p]);
        if (a != b) ++disagree;
        if (!a || !b) continue;
        depth_error.push_back(std::abs(double(result.depth[p]) - double(reference.depth[p])) / diag);
        if (normals) angle.push_back(angle_degrees(result.normal[p], reference.normal[p]));
    }

    FrameComparison c;
    c.hit_miss_disagreement = double(disagree) / double(pixels);
    c.both_hit = depth_error.size();
    // With nothing to measure, say so with NaN rather than a perfect-looking 0.
    const double none = std::numeric_limits<double>::quiet_NaN();
    c.depth_error_median = c.depth_error_p99 = none;
    c.normal_angle_mean = c.normal_angle_p99 = none;
    if (!depth_error.empty()) {
        c.depth_error_median = percentile(depth_error, 0.5);
        c.depth_error_p99 = percentile(depth_error, 0.99);
    }
    if (!angle.empty()) {
        double sum = 0.0;
        for (double x : angle) sum += x;
        c.normal_angle_mean = sum / double(angle.size());
        c.normal_angle_p99 = percentile(angle, 0.99);
    }
    return c;
}

Result<OcclusionComparison> compare_occlusion(const Frame& result, const std::vector<float>& occlusion,
                                              const std::vector<float>& reference, double fov_degrees) {
    const std::size_t pixels = std::size_t(std::max(result.width, 0)) * std::size_t(std::max(result.height, 0));
    if (pixels == 0 || result.depth.size() != pixels)
        return Error{"cannot compare occlusion: the frame needs a depth value for each of its pixels"};
    if (occlusion.size() != pixels || (!reference.empty() && reference.size() != pixels))
        return Error{"cannot compare occlusion: the images differ in size from the depth (" +
                     std::to_string(result.width) + "x" + std::to_string(result.height) + ")"};
    if (!(fov_degrees > 0.0 && fov_degrees < 180.0))
        return Error{"cannot compare occlusion: the field of view must be between 0 and 180 degrees"};
    // A pixel's side at depth t, along the view direction's normal plane.
    const double footprint_per_depth = 2.0 * std::tan(glm::radians(fov_degrees) / 2.0) / double(result.height);
    OcclusionComparison c;
    double difference = 0.0;
    std::size_t jumps = 0;
    const auto at = [&](int i, int j) { return std::size_t(j) * std::size_t(result.width) + std::size_t(i); };
    for (int j = 0; j < result.height; ++j)
        for (int i = 0; i < result.width; ++i) {
            const std::size_t p = at(i, j);
            const double t = result.depth[p];
            if (!is_hit(result.depth[p])) continue;
            ++c.hit;
            if (!reference.empty()) difference += std::abs(double(occlusion[p]) - double(reference[p]));
            // The right and the lower neighbour: every pair of 4-neighbours once.
            for (const std::size_t q :
                 {i + 1 < result.width ? at(i + 1, j) : p, j + 1 < result.height ? at(i, j + 1) : p}) {
                if (q == p || !is_hit(result.depth[q])) continue;
                const double u = result.depth[q];
                if (std::abs(t - u) >= 3.0 * footprint_per_depth * std::min(t, u)) continue;  // an edge
                ++c.smooth_pairs;
                jumps += std::abs(double(occlusion[p]) - double(occlusion[q])) > 0.1;
            }
        }
    const double none = std::numeric_limits<double>::quiet_NaN();
    c.mean_difference = reference.empty() || c.hit == 0 ? none : difference / double(c.hit);
    c.jump_fraction = c.smooth_pairs == 0 ? none : double(jumps) / double(c.smooth_pairs);
    return c;
}

}  // namespace vkadf
