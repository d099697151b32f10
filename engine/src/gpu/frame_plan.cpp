#include "gpu/frame_plan.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <string>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "format/gpu_layout.h"
#include "shaders/layout.h"

namespace vkadf {

namespace L = layout;

namespace {

std::uint32_t bits(float f) {
    std::uint32_t u;
    std::memcpy(&u, &f, sizeof u);
    return u;
}

glm::uvec4 texel(const glm::vec3& v, std::uint32_t w) { return {bits(v.x), bits(v.y), bits(v.z), w}; }
glm::uvec4 texel(const glm::vec4& v) { return {bits(v.x), bits(v.y), bits(v.z), bits(v.w)}; }

// Floats that contain [lo, hi]: rounded outwards, so a box in float never loses a point.
float round_down(double v) {
    float f = float(v);
    return double(f) > v ? std::nextafter(f, -HUGE_VALF) : f;
}
float round_up(double v) {
    float f = float(v);
    return double(f) < v ? std::nextafter(f, HUGE_VALF) : f;
}

bool finite(const glm::dmat4& m) {
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
            if (!std::isfinite(m[c][r])) return false;
    return true;
}

// A rotation, a translation and a uniform scale: equal column lengths, orthogonal, no mirror.
bool is_similarity(const glm::dmat4& m);

// The smallest singular value of a 3x3 map: 1 / the largest of its inverse's, by power
// iteration on A^-T A^-1 (symmetric, positive definite; 64 steps reach double precision for any
// transform the tracer accepts, and a smaller value is still a lower bound).
double smallest_singular_value(const glm::dmat3& a) {
    const glm::dmat3 inverse = glm::inverse(a);
    const glm::dmat3 m = glm::transpose(inverse) * inverse;
    glm::dvec3 v(0.5773502691896258, 0.5773502691896257, 0.5773502691896259);
    double largest = 0.0;
    for (int i = 0; i < 64; ++i) {
        const glm::dvec3 w = m * v;
        largest = glm::length(w);
        if (!(largest > 0.0)) break;
        v = w / largest;
    }
    return largest > 0.0 ? 1.0 / std::sqrt(largest) : 0.0;
}

bool is_similarity(const glm::dmat4& m) {
    const glm::dvec3 c0(m[0]), c1(m[1]), c2(m[2]);
    const double scale = glm::length(c0);
    const double tolerance = 1e-4 * scale;
    return std::isfinite(scale) && scale > 0.0 && std::fabs(glm::length(c1) - scale) <= tolerance &&
           std::fabs(glm::length(c2) - scale) <= tolerance && std::fabs(glm::dot(c0, c1)) <= tolerance * scale &&
           std::fabs(glm::dot(c0, c2)) <= tolerance * scale && std::fabs(glm::dot(c1, c2)) <= tolerance * scale &&
           glm::determinant(glm::dmat3(m)) > 0.0;
}

// Levels of nodes a subtree of `count` boxes split at medians takes: 1 + ceil(log2(count)).
std::uint32_t median_levels(std::size_t count) {
    std::uint32_t levels = 1;
    while ((std::size_t(1) << (levels - 1)) < count) ++levels;
    return levels;
}

// Half the surface area of a box: what the surface area heuristic weighs a child by (the chance
// that a ray through the parent enters it, up to the parent's constant).
float half_area(const glm::vec3& lo, const glm::vec3& hi) {
    const glm::vec3 e = glm::max(hi - lo, glm::vec3(0.0f));
    return e.x * e.y + e.y * e.z + e.z * e.x;
}

// The boxes a BVH is built over, and in floats, for the split costs, with their centres.
struct BvhInput {
    const std::vector<glm::dvec3>& box_min;
    const std::vector<glm::dvec3>& box_max;
    std::vector<glm::vec3> lo, hi, centre;
};

// A binned split of items [first, last) by the surface area heuristic: the centres binned in
// kSahBins along each axis (one pass for all three), the split between bins with the least sum
// of child area times child count. Only splits that keep the subtree within BVH_MAX_DEPTH
// (`depth`: this node's level, the root's 1) count: each child must still fit a median split
// below it. Returns the first item of the right child, or `first` where no bin split is allowed
// (all centres in one bin, none fits the depth, or the node is small).
constexpr int kSahBins = 12;
// Nodes of at most kSahLeast items split at the median: binning every node made build_bvh ~4x
// the median build's time at 1,000 boxes (the bins' fixed cost per node), this ~2x; the build
// runs on the CPU every frame.
constexpr std::size_t kSahLeast = 8;
std::size_t sah_split(std::vector<std::uint32_t>& items, std::size_t first, std::size_t last, std::uint32_t depth,
                      const glm::vec3& centre_lo, const glm::vec3& centre_hi, const BvhInput& in) {
    // (A spread that overflows, from hostile far-apart boxes, is left to the median.)
    const glm::vec3 spread = centre_hi - centre_lo;
    bool usable[3];
    glm::vec3 bins_per_unit(0.0f);
    for (int axis = 0; axis < 3; ++axis) {
        usable[axis] = spread[axis] > 0.0 && std::isfinite(spread[axis]);
        if (usable[axis]) bins_per_unit[axis] = float(kSahBins) / spread[axis];
    }
    if (!usable[0] && !usable[1] && !usable[2]) return first;
    if (last - first <= kSahLeast) return first;
    auto bin_of = [&](std::uint32_t item, int axis) {
        const float scaled = (in.centre[item][axis] - centre_lo[axis]) * bins_per_unit[axis];
        return int(std::clamp(scaled, 0.0f, float(kSahBins - 1)));
    };
    std::size_t count[3][kSahBins] = {};
    glm::vec3 lo[3][kSahBins], hi[3][kSahBins];
    for (int axis = 0; axis < 3; ++axis)
        for (int b = 0; b < kSahBins; ++b) {
            lo[axis][b] = glm::vec3(HUGE_VALF);
            hi[axis][b] = glm::vec3(-HUGE_VALF);
        }
    for (std::size_t k = first; k < last; ++k) {
        const std::uint32_t item = items[k];
        for (int axis = 0; axis < 3; ++axis) {
            if (!usable[axis]) continue;
            const int b = bin_of(item, axis);
            ++count[axis][b];
            lo[axis][b] = glm::min(lo[axis][b], in.lo[item]);
            hi[axis][b] = glm::max(hi[axis][b], in.hi[item]);
        }
    }
    float best_cost = HUGE_VALF;
    int best_axis = -1, best_bin = 0;
    for (int axis = 0; axis < 3; ++axis) {
        if (!usable[axis]) continue;
        // right_cost[b], right_count[b]: area times count, and count, of bins [b, kSahBins).
        float right_cost[kSahBins];
        std::size_t right_count[kSahBins];
        glm::vec3 r_lo(HUGE_VALF), r_hi(-HUGE_VALF);
        std::size_t r_count = 0;
        for (int b = kSahBins - 1; b > 0; --b) {
            r_lo = glm::min(r_lo, lo[axis][b]);
            r_hi = glm::max(r_hi, hi[axis][b]);
            r_count += count[axis][b];
            right_count[b] = r_count;
            right_cost[b] = r_count ? half_area(r_lo, r_hi) * float(r_count) : 0.0f;
        }
        glm::vec3 l_lo(HUGE_VALF), l_hi(-HUGE_VALF);
        std::size_t l_count = 0;
        for (int b = 0; b + 1 < kSahBins; ++b) {  // split between bin b and b + 1
            l_lo = glm::min(l_lo, lo[axis][b]);
            l_hi = glm::max(l_hi, hi[axis][b]);
            l_count += count[axis][b];
            const std::size_t r = right_count[b + 1];
            if (l_count == 0 || r == 0) continue;
            if (depth + median_levels(std::max(l_count, r)) > L::BVH_MAX_DEPTH) continue;
            const float cost = half_area(l_lo, l_hi) * float(l_count) + right_cost[b + 1];
            if (cost < best_cost) {
                best_cost = cost;
                best_axis = axis;
                best_bin = b;
            }
        }
    }
    if (best_axis < 0) return first;
    const auto middle = std::partition(items.begin() + std::ptrdiff_t(first), items.begin() + std::ptrdiff_t(last),
                                       [&](std::uint32_t item) { return bin_of(item, best_axis) <= best_bin; });
    return std::size_t(middle - items.begin());
}

void build_node(std::vector<glm::uvec4>& nodes, std::vector<std::uint32_t>& items, std::size_t first, std::size_t last,
                std::uint32_t depth, const BvhInput& in) {
    const std::vector<glm::dvec3>&box_min = in.box_min, &box_max = in.box_max;
    const std::size_t node = nodes.size() / L::BVH_NODE_TEXELS;
    glm::dvec3 lo(HUGE_VAL), hi(-HUGE_VAL);
    glm::vec3 centre_lo(HUGE_VALF), centre_hi(-HUGE_VALF);
    for (std::size_t k = first; k < last; ++k) {
        lo = glm::min(lo, box_min[items[k]]);
        hi = glm::max(hi, box_max[items[k]]);
        centre_lo = glm::min(centre_lo, in.centre[items[k]]);
        centre_hi = glm::max(centre_hi, in.centre[items[k]]);
    }
    glm::vec3 flo, fhi;
    float_box(lo, hi, flo, fhi);
    nodes.push_back(texel(flo, 0u));
    nodes.push_back(texel(fhi, 0u));
    if (last - first == 1) {
        nodes[L::BVH_NODE_TEXELS * node].w = items[first];
        nodes[L::BVH_NODE_TEXELS * node + 1].w = L::BVH_LEAF;
        return;
    }
    std::size_t middle = sah_split(items, first, last, depth, centre_lo, centre_hi, in);
    if (middle == first) {
        // No bin split (a small node, centres in one bin, or the depth bound): the median of the
        // centres along the widest axis, which always fits the bound (the children take one level
        // fewer).
        const glm::vec3 extent = centre_hi - centre_lo;
        const int axis = extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
        middle = first + (last - first) / 2;
        std::nth_element(items.begin() + std::ptrdiff_t(first), items.begin() + std::ptrdiff_t(middle),
                         items.begin() + std::ptrdiff_t(last), [&](std::uint32_t a, std::uint32_t b) {
                             const double ca = box_min[a][axis] + box_max[a][axis],
                                          cb = box_min[b][axis] + box_max[b][axis];
                             return ca < cb || (ca == cb && a < b);
                         });
    }
    build_node(nodes, items, first, middle, depth + 1, in);
    nodes[L::BVH_NODE_TEXELS * node].w = std::uint32_t(nodes.size() / L::BVH_NODE_TEXELS);
    build_node(nodes, items, middle, last, depth + 1, in);
}

}  // namespace

void occupied_world_box(const glm::dmat4& root_to_world, const glm::dvec3& occupied_min, const glm::dvec3& occupied_max,
                        glm::dvec3& lo, glm::dvec3& hi) {
    lo = glm::dvec3(HUGE_VAL);
    hi = glm::dvec3(-HUGE_VAL);
    for (int c = 0; c < 8; ++c) {
        const glm::dvec3 corner{c & 1 ? occupied_max.x : occupied_min.x, c & 2 ? occupied_max.y : occupied_min.y,
                                c & 4 ? occupied_max.z : occupied_min.z};
        const glm::dvec3 w(root_to_world * glm::dvec4(corner, 1.0));
        lo = glm::min(lo, w);
        hi = glm::max(hi, w);
    }
    const double margin = 1e-5 * std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1e-30});
    lo -= margin;
    hi += margin;
}

void float_box(const glm::dvec3& lo, const glm::dvec3& hi, glm::vec3& flo, glm::vec3& fhi) {
    flo = glm::vec3(round_down(lo.x), round_down(lo.y), round_down(lo.z));
    fhi = glm::vec3(round_up(hi.x), round_up(hi.y), round_up(hi.z));
}

std::vector<glm::uvec4> build_bvh(const std::vector<glm::dvec3>& box_min, const std::vector<glm::dvec3>& box_max) {
    std::vector<glm::uvec4> nodes;
    std::vector<std::uint32_t> items(box_min.size());
    std::iota(items.begin(), items.end(), 0u);
    if (items.empty()) return nodes;
    nodes.reserve(L::BVH_NODE_TEXELS * (2 * items.size() - 1));
    BvhInput in{box_min, box_max, {}, {}, {}};
    for (std::size_t k = 0; k < box_min.size(); ++k) {
        in.lo.emplace_back(box_min[k]);
        in.hi.emplace_back(box_max[k]);
        in.centre.emplace_back(0.5 * (box_min[k] + box_max[k]));
    }
    build_node(nodes, items, 0, items.size(), 1, in);
    return nodes;
}

bool is_similarity_without_mirror(const glm::dmat4& transform) { return is_similarity(transform); }

float least_world_per_root(const glm::dmat4& transform, const glm::dvec3& root_min, double root_size) {
    if (is_similarity(transform)) return float(root_size * glm::length(glm::dvec3(transform[0])));
    glm::dmat4 root_to_model = glm::translate(glm::dmat4(1.0), root_min);
    root_to_model = glm::scale(root_to_model, glm::dvec3(root_size));
    const glm::dmat4 root_to_world = transform * root_to_model;
    return float(smallest_singular_value(glm::dmat3(root_to_world)) * (1.0 - 1e-6));
}

Result<FrameInstances> plan_instances(const GpuAdf& adf, const TraceCamera& camera,
                                      std::span<const TraceInstance> instances) {
    FrameInstances frame;
    frame.records.reserve(instances.size() * L::INSTANCE_TEXELS);
    std::vector<glm::dvec3> box_min, box_max;
    std::vector<std::uint32_t> traced;  // the instances that can be hit: their ADF holds surface
    for (std::size_t k = 0; k < instances.size(); ++k) {
        const TraceInstance& instance = instances[k];
        const std::string which = "instance " + std::to_string(k);
        if (instance.adf >= adf.adfs.size())
            return Error{which + " names ADF " + std::to_string(instance.adf) + ", but the GpuAdf holds " +
                             std::to_string(adf.adfs.size()),
                         ErrorKind::invalid_argument};
        if (instance.id >= L::INSTANCE_MISS)
            return Error{which + ": its id must be below " + std::to_string(L::INSTANCE_MISS),
                         ErrorKind::invalid_argument};
        const glm::dmat4& m = instance.transform;
        const double size =
            std::max({glm::length(glm::dvec3(m[0])), glm::length(glm::dvec3(m[1])), glm::length(glm::dvec3(m[2]))});
        if (!finite(m) || m[0][3] != 0.0 || m[1][3] != 0.0 || m[2][3] != 0.0 || m[3][3] != 1.0)
            return Error{which + ": the transform must be a finite affine map (last row 0 0 0 1)",
                         ErrorKind::invalid_argument};
        // Float rays in root units lose what a near-flattening map squeezes out of them.
        if (!(size > 0.0) || !(std::fabs(glm::determinant(glm::dmat3(m))) > 1e-9 * size * size * size))
            return Error{which + ": the transform is singular or nearly so (it flattens the ADF)",
                         ErrorKind::invalid_argument};
        for (float c : {instance.colour.x, instance.colour.y, instance.colour.z})
            if (!std::isfinite(c)) return Error{which + ": the colour is not finite", ErrorKind::invalid_argument};

        const GpuAdfInfo& info = adf.adfs[instance.adf];
        const double root = info.root_size;
        glm::dmat4 root_to_model = glm::translate(glm::dmat4(1.0), info.root_min);
        root_to_model = glm::scale(root_to_model, glm::dvec3(root));
        const glm::dmat4 root_to_world = m * root_to_model;
        const bool similar = is_similarity(m);
        RayCamera local;
        glm::vec4 rotation(0.0f, 0.0f, 0.0f, 1.0f);
        glm::dmat3 normal_matrix(1.0);
        float world_per_root = 0.0f;
        if (similar) {
            // In the ADF's root units through the rotation, its scale and the root cube, in this
            // order, as the single-ADF tracer always did (the same floats, bit for bit).
            const double scale = glm::length(glm::dvec3(m[0]));
            const glm::dmat3 turn = glm::dmat3(m) / scale;
            const glm::dvec3 translation(m[3]);
            auto to_local_point = [&](const glm::dvec3& p) {
                return (glm::transpose(turn) * (p - translation) / scale - info.root_min) / root;
            };
            auto to_local_vector = [&](const glm::dvec3& v) { return glm::transpose(turn) * v / (scale * root); };
            local.eye = glm::vec3(to_local_point(glm::dvec3(camera.eye)));
            local.forward = glm::vec3(to_local_vector(glm::dvec3(camera.forward)));
            local.right = glm::vec3(to_local_vector(glm::dvec3(camera.right)));
            local.up = glm::vec3(to_local_vector(glm::dvec3(camera.up)));
            const glm::quat q = glm::quat_cast(glm::mat3(turn));
            rotation = glm::vec4(q.x, q.y, q.z, q.w);
            world_per_root = float(root * scale);
        } else {
            const glm::dmat4 world_to_root = glm::inverse(root_to_world);
            const glm::dmat3 linear(world_to_root);
            local.eye = glm::vec3(glm::dvec3(world_to_root * glm::dvec4(glm::dvec3(camera.eye), 1.0)));
            local.forward = glm::vec3(linear * glm::dvec3(camera.forward));
            local.right = glm::vec3(linear * glm::dvec3(camera.right));
            local.up = glm::vec3(linear * glm::dvec3(camera.up));
            normal_matrix = glm::transpose(linear);
        }
        const glm::dmat4 to_clip = glm::dmat4(camera.view_projection) * root_to_world;
        const glm::vec4 depth_z(to_clip[0][2], to_clip[1][2], to_clip[2][2], to_clip[3][2]);
        const glm::vec4 depth_w(to_clip[0][3], to_clip[1][3], to_clip[2][3], to_clip[3][3]);
        auto row = [&](int r) { return glm::vec3(normal_matrix[0][r], normal_matrix[1][r], normal_matrix[2][r]); };
        const glm::dmat4 world_to_root = glm::inverse(root_to_world);
        auto world_row = [&](int r) {
            return glm::vec4(world_to_root[0][r], world_to_root[1][r], world_to_root[2][r], world_to_root[3][r]);
        };
        const float least_scale = least_world_per_root(m, info.root_min, root);
        const glm::uvec4 record[L::INSTANCE_TEXELS] = {texel(local.eye, similar ? L::INSTANCE_SIMILARITY : 0u),
                                                       texel(local.forward, bits(world_per_root)),
                                                       texel(local.right, info.node_base),
                                                       texel(local.up, info.bucket_base),
                                                       texel(rotation),
                                                       texel(row(0), info.corner_base),
                                                       texel(row(1), info.max_level),
                                                       texel(row(2), instance.id),
                                                       texel(depth_z),
                                                       texel(depth_w),
                                                       texel(glm::vec4(instance.colour, least_scale)),
                                                       texel(world_row(0)),
                                                       texel(world_row(1)),
                                                       texel(world_row(2)),
                                                       texel(glm::vec3(info.occupied_min), 0u),
                                                       texel(glm::vec3(info.occupied_max), 0u)};
        frame.records.insert(frame.records.end(), std::begin(record), std::end(record));
        frame.cameras.push_back(local);

        glm::dvec3 lo, hi;
        occupied_world_box(root_to_world, info.occupied_min, info.occupied_max, lo, hi);
        frame.box_min.push_back(lo);
        frame.box_max.push_back(hi);
        if (!info.occupied_cells.empty()) {
            traced.push_back(std::uint32_t(k));
            box_min.push_back(frame.box_min.back());
            box_max.push_back(frame.box_max.back());
        }
    }
    // The BVH's leaves name the instances it was built over; make them instance indices.
    frame.bvh = build_bvh(box_min, box_max);
    for (std::size_t n = 0; n < frame.bvh.size(); n += L::BVH_NODE_TEXELS)
        if (frame.bvh[n + 1].w == L::BVH_LEAF) frame.bvh[n].w = traced[frame.bvh[n].w];
    return frame;
}

namespace {

// Tiles [x0, x1) x [y0, y1) of the image, in TRACE_WORKGROUP_X x TRACE_WORKGROUP_Y pixels.
struct TileRect {
    std::uint32_t x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    bool operator==(const TileRect&) const = default;
};

// Which tiles the rays of a camera can reach a box from.
class TileProjection {
public:
    TileProjection(std::uint32_t width, std::uint32_t height, const RayCamera& camera)
        : width_(width),
          height_(height),
          all_{0, 0, (width_ + L::TRACE_WORKGROUP_X - 1) / L::TRACE_WORKGROUP_X,
               (height_ + L::TRACE_WORKGROUP_Y - 1) / L::TRACE_WORKGROUP_Y},
          eye_(camera.eye) {
        // A point eye + s (forward + x right + y up) has (s, s x, s y) = M^-1 (point - eye).
        const glm::dmat3 m{glm::dvec3(camera.forward), glm::dvec3(camera.right), glm::dvec3(camera.up)};
        const double det = glm::determinant(m);
        invertible_ = std::isfinite(det) && std::fabs(det) >= 1e-12;
        if (invertible_) inverse_ = glm::inverse(m);
    }
    const TileRect& all() const { return all_; }

    // The tiles whose rays can reach the box [lo, hi]: the box's corners projected through the
    // pinhole, a pixel of margin, rounded out to whole tiles. None when the whole box is behind
    // the eye (rays only go forward); all when only part of it is (the projection of the box is
    // then not the hull of its corners' projections).
    TileRect reaching(const glm::dvec3& lo, const glm::dvec3& hi) const {
        if (!invertible_) return all_;
        double x_min = HUGE_VAL, x_max = -HUGE_VAL, y_min = HUGE_VAL, y_max = -HUGE_VAL;
        int behind = 0;
        for (int c = 0; c < 8; ++c) {
            const glm::dvec3 corner{c & 1 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 4 ? hi.z : lo.z};
            const glm::dvec3 v = inverse_ * (corner - eye_);
            if (!(v.x > double(L::TILE_IN_FRONT))) {
                ++behind;
                continue;
            }
            x_min = std::min(x_min, v.y / v.x), x_max = std::max(x_max, v.y / v.x);
            y_min = std::min(y_min, v.z / v.x), y_max = std::max(y_max, v.z / v.x);
        }
        if (behind == 8) return TileRect{};
        if (behind > 0) return all_;
        // Pixel i has x = 2 (i + 0.5) / W - 1, pixel j has y = 1 - 2 (j + 0.5) / H.
        const double before = L::TILE_MARGIN_BEFORE, after = L::TILE_MARGIN_AFTER;
        const double i0 = (x_min + 1.0) * 0.5 * width_ - before, i1 = (x_max + 1.0) * 0.5 * width_ + after;
        const double j0 = (1.0 - y_max) * 0.5 * height_ - before, j1 = (1.0 - y_min) * 0.5 * height_ + after;
        if (!(i1 >= 0.0 && j1 >= 0.0 && i0 <= double(width_) && j0 <= double(height_))) return TileRect{};
        auto tile = [](double pixel, std::uint32_t side, std::uint32_t tiles, bool end) {
            const double t = std::clamp(std::floor(std::max(pixel, 0.0) / side), 0.0, double(tiles - 1));
            return std::uint32_t(t) + (end ? 1u : 0u);
        };
        return TileRect{tile(i0, L::TRACE_WORKGROUP_X, all_.x1, false), tile(j0, L::TRACE_WORKGROUP_Y, all_.y1, false),
                        tile(i1, L::TRACE_WORKGROUP_X, all_.x1, true), tile(j1, L::TRACE_WORKGROUP_Y, all_.y1, true)};
    }

private:
    std::uint32_t width_, height_;
    TileRect all_;
    glm::dvec3 eye_;
    bool invertible_ = false;
    glm::dmat3 inverse_{1.0};
};

// Occupied cells projected one by one, per instance, while their count stays below this; beyond
// it each instance's world box is projected instead (coarser, never wrong).
constexpr std::size_t kCellProjections = 4096;

}  // namespace

// Without culling every tile is traced. With it, what can hold the surface is projected, and only
// the tiles whose rays can reach it are traced; the others get misses. That changes no pixel:
// the tracer evaluates the reconstruction only inside surface leaves, at points of the ray, so
// a ray that hits (or takes a step) passes through a surface leaf, every surface leaf lies in an
// occupied cell (tested), and the cells inside the instance's box. With nothing occupied, nothing
// can be hit and every tile is a miss. The projections are summed row by row as +1 at a
// rectangle's first tile and -1 past its last, so the cost is one step per row of each rectangle.
TileList plan_tiles(std::uint32_t width, std::uint32_t height, const TraceCamera& camera, const GpuAdf& adf,
                    std::span<const TraceInstance> instances, const FrameInstances& frame, bool cull) {
    const RayCamera world{camera.eye, camera.forward, camera.right, camera.up};
    const TileProjection in_world(width, height, world);
    const TileRect all = in_world.all();
    TileList list;
    list.codes.reserve(std::size_t(all.x1) * all.y1);
    auto trace_all = [&] {
        list.codes.clear();
        for (std::uint32_t y = 0; y < all.y1; ++y)
            for (std::uint32_t x = 0; x < all.x1; ++x) list.codes.push_back(L::tile_code(x, y));
        list.traced = std::uint32_t(list.codes.size());
        return list;
    };
    if (!cull) return trace_all();
    std::size_t cells = 0;
    for (const TraceInstance& instance : instances) cells += adf.adfs[instance.adf].occupied_cells.size();
    const bool by_cells = instances.size() == 1 || cells <= kCellProjections;
    const std::uint32_t stride = all.x1 + 1;
    std::vector<std::int32_t> edges(std::size_t(stride) * all.y1, 0);
    auto add = [&](const TileRect& r) {
        for (std::uint32_t y = r.y0; y < r.y1; ++y) {
            ++edges[std::size_t(y) * stride + r.x0];
            --edges[std::size_t(y) * stride + r.x1];
        }
    };
    const double side = 1.0 / double(1u << OCCUPANCY_LEVEL);
    for (std::size_t k = 0; k < instances.size(); ++k) {
        const GpuAdfInfo& info = adf.adfs[instances[k].adf];
        if (info.occupied_cells.empty()) continue;
        if (!by_cells) {
            const TileRect r = in_world.reaching(frame.box_min[k], frame.box_max[k]);
            if (r == all) return trace_all();
            add(r);
            continue;
        }
        const TileProjection in_root_units(width, height, frame.cameras[k]);
        for (std::uint32_t code : info.occupied_cells) {
            const glm::dvec3 cell(occupied_cell_position(code));
            const TileRect r = in_root_units.reaching(cell * side, (cell + 1.0) * side);
            if (r == all) return trace_all();
            add(r);
        }
    }
    std::vector<std::uint32_t> misses;
    for (std::uint32_t y = 0; y < all.y1; ++y) {
        std::int32_t covering = 0;
        for (std::uint32_t x = 0; x < all.x1; ++x) {
            covering += edges[std::size_t(y) * stride + x];
            (covering > 0 ? list.codes : misses).push_back(L::tile_code(x, y));
        }
    }
    list.traced = std::uint32_t(list.codes.size());
    list.codes.insert(list.codes.end(), misses.begin(), misses.end());
    return list;
}

}  // namespace vkadf
