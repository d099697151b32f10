#include "distance/winding_number.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace vkadf {
namespace {

constexpr std::uint32_t leaf_size = 8;
constexpr double inv_4pi = 1.0 / (4.0 * std::numbers::pi);

}  // namespace

double triangle_winding_number(const glm::dvec3& q, const glm::dvec3& a, const glm::dvec3& b,
                               const glm::dvec3& c) {
    // van Oosterom & Strackee 1983: tan(omega/2) = det[a b c] / (|a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|)
    const glm::dvec3 x = a - q, y = b - q, z = c - q;
    const double det = glm::dot(x, glm::cross(y, z));
    // det == 0: q in the plane (or a degenerate triangle), where the solid angle is 0 off the
    // triangle and undefined on it; atan2(0, negative) would say +-2 pi.
    if (det == 0.0) return 0.0;
    const double lx = glm::length(x), ly = glm::length(y), lz = glm::length(z);
    const double denominator = lx * ly * lz + glm::dot(x, y) * lz + glm::dot(y, z) * lx + glm::dot(z, x) * ly;
    return 2.0 * std::atan2(det, denominator) * inv_4pi;
}

WindingNumber::WindingNumber(const Mesh& mesh, double beta) : beta2_(beta * beta) {
    const std::size_t n = mesh.triangles.size();
    std::vector<glm::dvec3> centroids(n);
    std::vector<std::uint32_t> order(n);
    for (std::size_t t = 0; t < n; ++t) {
        const glm::uvec3 i = mesh.triangles[t];
        centroids[t] = (glm::dvec3(mesh.positions[i.x]) + glm::dvec3(mesh.positions[i.y]) +
                        glm::dvec3(mesh.positions[i.z])) / 3.0;
        order[t] = static_cast<std::uint32_t>(t);
    }
    // The order is permuted in place while building; triangles are then stored in leaf order.
    triangles_.resize(n);
    nodes_.reserve(2 * n / leaf_size + 2);
    std::vector<Triangle> source(n);
    for (std::size_t t = 0; t < n; ++t) {
        const glm::uvec3 i = mesh.triangles[t];
        source[t] = {glm::dvec3(mesh.positions[i.x]), glm::dvec3(mesh.positions[i.y]), glm::dvec3(mesh.positions[i.z])};
    }
    triangles_ = source;  // build() reads triangles_ through `order`
    if (n > 0) build(order, 0, static_cast<std::uint32_t>(n), centroids);
    for (std::size_t k = 0; k < n; ++k) triangles_[k] = source[order[k]];
}

std::uint32_t WindingNumber::build(std::vector<std::uint32_t>& order, std::uint32_t first, std::uint32_t count,
                                   const std::vector<glm::dvec3>& centroids) {
    const std::uint32_t index = static_cast<std::uint32_t>(nodes_.size());
    nodes_.emplace_back();
    Node node;
    node.first = first;
    node.count = count;

    // Expansion terms of the cluster.
    double area = 0.0;
    glm::dvec3 weighted(0.0), lo(INFINITY), hi(-INFINITY);
    for (std::uint32_t k = first; k < first + count; ++k) {
        const Triangle& t = triangles_[order[k]];
        const glm::dvec3 an = 0.5 * glm::cross(t.b - t.a, t.c - t.a);  // area * unit normal
        const double a = glm::length(an);
        area += a;
        weighted += a * centroids[order[k]];
        node.normal += an;
        lo = glm::min(lo, centroids[order[k]]);
        hi = glm::max(hi, centroids[order[k]]);
    }
    node.center = area > 0.0 ? weighted / area : 0.5 * (lo + hi);
    for (std::uint32_t k = first; k < first + count; ++k) {
        const Triangle& t = triangles_[order[k]];
        const glm::dvec3 an = 0.5 * glm::cross(t.b - t.a, t.c - t.a);
        const glm::dvec3 d = centroids[order[k]] - node.center;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) node.m[i][j] += d[i] * an[j];
        for (const glm::dvec3& v : {t.a, t.b, t.c}) node.radius = std::max(node.radius, glm::length(v - node.center));
    }

    if (count > leaf_size) {
        // Median split along the longest axis of the centroids' box.
        const glm::dvec3 extent = hi - lo;
        const int axis = extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
        const std::uint32_t half = count / 2;
        std::nth_element(order.begin() + first, order.begin() + first + half, order.begin() + first + count,
                         [&](std::uint32_t x, std::uint32_t y) { return centroids[x][axis] < centroids[y][axis]; });
        node.count = 0;
        node.left = build(order, first, half, centroids);
        node.right = build(order, first + half, count - half, centroids);
    }
    nodes_[index] = node;
    return index;
}

double WindingNumber::operator()(const glm::dvec3& q) const {
    if (nodes_.empty()) return 0.0;
    double w = 0.0;
    std::uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& node = nodes_[stack[--top]];
        const glm::dvec3 r = node.center - q;
        const double r2 = glm::dot(r, r);
        if (r2 > beta2_ * node.radius * node.radius) {
            // Far field: (1/4pi) * [ r.N / |r|^3 + (tr M - 3 r^T M r / |r|^2) / |r|^3 ].
            const double inv_r = 1.0 / std::sqrt(r2);
            const double inv_r3 = inv_r * inv_r * inv_r;
            double rmr = 0.0;
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) rmr += r[i] * node.m[i][j] * r[j];
            const double trace = node.m[0][0] + node.m[1][1] + node.m[2][2];
            w += (glm::dot(r, node.normal) + trace - 3.0 * rmr / r2) * inv_r3 * inv_4pi;
        } else if (node.count > 0) {
            for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
                const Triangle& t = triangles_[k];
                w += triangle_winding_number(q, t.a, t.b, t.c);
            }
        } else {
            stack[top++] = node.left;
            stack[top++] = node.right;
        }
    }
    return w;
}

double WindingNumber::exact(const glm::dvec3& q) const {
    double w = 0.0;
    for (const Triangle& t : triangles_) w += triangle_winding_number(q, t.a, t.b, t.c);
    return w;
}

}  // namespace vkadf
