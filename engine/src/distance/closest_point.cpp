// Closest point on a triangle (Ericson, Real-Time Collision Detection, 5.1.5) in double, with
// the Voronoi region it falls in, and the pseudonormals that turn it into a signed distance.
#include "distance/closest_point.h"

#include <algorithm>
#include <cmath>

#include "mesh/topology_internal.h"

namespace vkadf {
namespace {

TrianglePoint on_segment(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, std::uint8_t edge) {
    const glm::dvec3 ab = b - a;
    const double length2 = glm::dot(ab, ab);
    double s = length2 > 0.0 ? glm::dot(p - a, ab) / length2 : 0.0;
    TrianglePoint r;
    if (s <= 0.0) {
        r.point = a;
        r.feature = Feature::vertex;
        r.index = edge;  // edge e starts at vertex e
    } else if (s >= 1.0) {
        r.point = b;
        r.feature = Feature::vertex;
        r.index = static_cast<std::uint8_t>((edge + 1) % 3);
    } else {
        r.point = a + s * ab;
        r.feature = Feature::edge;
        r.index = edge;
    }
    const glm::dvec3 d = p - r.point;
    r.distance2 = glm::dot(d, d);
    return r;
}

// A zero-area triangle is its three edges.
TrianglePoint on_edges(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
    TrianglePoint best = on_segment(p, a, b, 0);
    TrianglePoint t = on_segment(p, b, c, 1);
    if (t.distance2 < best.distance2) best = t;
    t = on_segment(p, c, a, 2);
    if (t.distance2 < best.distance2) best = t;
    return best;
}

TrianglePoint make(const glm::dvec3& p, const glm::dvec3& point, Feature feature, std::uint8_t index) {
    const glm::dvec3 d = p - point;
    return TrianglePoint{point, glm::dot(d, d), feature, index};
}

}  // namespace

TrianglePoint closest_point_on_triangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                                        const glm::dvec3& c) {
    const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
    if (d1 <= 0.0 && d2 <= 0.0) return make(p, a, Feature::vertex, 0);
    const glm::dvec3 bp = p - b;
    const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
    if (d3 >= 0.0 && d4 <= d3) return make(p, b, Feature::vertex, 1);
    const double vc = d1 * d4 - d3 * d2;
    // The edge tests divide by the squared edge length: zero only for a repeated vertex,
    // which the degenerate path below handles, so those branches require a positive length.
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 && d1 - d3 > 0.0)
        return make(p, a + (d1 / (d1 - d3)) * ab, Feature::edge, 0);
    const glm::dvec3 cp = p - c;
    const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
    if (d6 >= 0.0 && d5 <= d6) return make(p, c, Feature::vertex, 2);
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 && d2 - d6 > 0.0)
        return make(p, a + (d2 / (d2 - d6)) * ac, Feature::edge, 2);
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 && (d4 - d3) + (d5 - d6) > 0.0)
        return make(p, b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b), Feature::edge, 1);
    const double sum = va + vb + vc;  // = |ab x ac|^2 in exact arithmetic
    if (!(sum > 0.0) || !std::isfinite(sum)) return on_edges(p, a, b, c);
    const double v = vb / sum, w = vc / sum;
    return make(p, a + ab * v + ac * w, Feature::face, 0);
}

Pseudonormals::Pseudonormals(const Mesh& mesh) {
    std::size_t unique = 0;
    const std::vector<std::uint32_t> merged = merge_identical_positions(mesh, &unique);
    const std::size_t n = mesh.triangles.size();
    face_.resize(n);
    edge_.assign(3 * n, glm::dvec3(0.0));
    vertex_.assign(unique, glm::dvec3(0.0));
    corners_.resize(n);

    // Edges keyed by merged endpoints, so the two triangles of an edge find each other.
    struct EdgeUse {
        std::uint64_t key;
        std::uint32_t slot;  // 3 * triangle + local edge
    };
    std::vector<EdgeUse> uses;
    uses.reserve(3 * n);
    for (std::size_t t = 0; t < n; ++t) {
        const glm::uvec3 tri = mesh.triangles[t];
        const glm::uvec3 m(merged[tri.x], merged[tri.y], merged[tri.z]);
        corners_[t] = m;
        const glm::dvec3 v[3] = {glm::dvec3(mesh.positions[tri.x]), glm::dvec3(mesh.positions[tri.y]),
                                 glm::dvec3(mesh.positions[tri.z])};
        const glm::dvec3 cross = glm::cross(v[1] - v[0], v[2] - v[0]);
        const double length = glm::length(cross);
        const glm::dvec3 normal = length > 0.0 ? cross / length : glm::dvec3(0.0);
        face_[t] = normal;
        for (int k = 0; k < 3; ++k) {
            // Angle at corner k, robustly from atan2(|e1 x e2|, e1 . e2).
            const glm::dvec3 e1 = v[(k + 1) % 3] - v[k], e2 = v[(k + 2) % 3] - v[k];
            const double angle = std::atan2(glm::length(glm::cross(e1, e2)), glm::dot(e1, e2));
            vertex_[m[k]] += angle * normal;
            std::uint32_t a = m[k], b = m[(k + 1) % 3];
            if (a > b) std::swap(a, b);
            uses.push_back({(std::uint64_t(a) << 32) | b, static_cast<std::uint32_t>(3 * t + k)});
        }
    }
    std::sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) { return x.key < y.key; });
    for (std::size_t i = 0; i < uses.size();) {
        std::size_t j = i;
        glm::dvec3 sum(0.0);
        while (j < uses.size() && uses[j].key == uses[i].key) sum += face_[uses[j++].slot / 3];
        for (std::size_t k = i; k < j; ++k) edge_[uses[k].slot] = sum;
        i = j;
    }
}

glm::dvec3 Pseudonormals::normal(std::uint32_t triangle, Feature feature, std::uint8_t index) const {
    glm::dvec3 n = face_[triangle];
    if (feature == Feature::edge) n = edge_[3 * triangle + index];
    if (feature == Feature::vertex) n = vertex_[corners_[triangle][index]];
    const double length = glm::length(n);
    return length > 0.0 ? n / length : glm::dvec3(0.0);
}

}  // namespace vkadf
