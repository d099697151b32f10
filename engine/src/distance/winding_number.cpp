#include "distance/winding_number.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace vkadf {
namespace {

constexpr std::uint32_t leaf_size = 8;
constexpr double inv_4pi = 1.0 / (4.0 * std::numbers::pi);

double longest_edge(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
    return std::max({glm::length(b - a), glm::length(c - b), glm::length(a - c)});
}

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
    std::vector<Triangle> input;
    std::vector<double> longest;
    input.reserve(mesh.triangles.size());
    for (const glm::uvec3& i : mesh.triangles) {
        const Triangle t{glm::dvec3(mesh.positions[i.x]), glm::dvec3(mesh.positions[i.y]),
                         glm::dvec3(mesh.positions[i.z])};
        const glm::dvec3 n = glm::cross(t.b - t.a, t.c - t.a);
        if (glm::dot(n, n) == 0.0) continue;  // zero area: contributes nothing
        input.push_back(t);
        longest.push_back(longest_edge(t.a, t.b, t.c));
    }
    if (input.empty()) return;

    // Bisect the longest edge of triangles longer than a few typical ones, raising the limit
    // if that would more than triple the count (a mesh of a few huge and many tiny triangles).
    std::vector<double> sorted = longest;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    double limit = 4.0 * sorted[sorted.size() / 2];
    std::vector<Triangle> split;
    for (;;) {
        split.clear();
        std::vector<Triangle> work(input.rbegin(), input.rend());
        // Bounded by the pieces made so far (split and still to do), so a triangle too thin to
        // bisect in floating point (the midpoint equals an end) cannot grow the stack forever.
        while (!work.empty() && split.size() + work.size() <= 3 * input.size() + 64) {
            const Triangle t = work.back();
            work.pop_back();
            const double ab = glm::length(t.b - t.a), bc = glm::length(t.c - t.b), ca = glm::length(t.a - t.c);
            if (std::max({ab, bc, ca}) <= limit) {
                split.push_back(t);
            } else if (ab >= bc && ab >= ca) {
                const glm::dvec3 m = 0.5 * (t.a + t.b);
                work.push_back({t.a, m, t.c});
                work.push_back({m, t.b, t.c});
            } else if (bc >= ca) {
                const glm::dvec3 m = 0.5 * (t.b + t.c);
                work.push_back({t.a, t.b, m});
                work.push_back({t.a, m, t.c});
            } else {
                const glm::dvec3 m = 0.5 * (t.c + t.a);
                work.push_back({t.a, t.b, m});
                work.push_back({m, t.b, t.c});
            }
        }
        if (work.empty()) break;
        limit *= 2.0;
    }

    const std::size_t n = split.size();
    std::vector<glm::dvec3> centroids(n);
    std::vector<std::uint32_t> order(n);
    for (std::size_t t = 0; t < n; ++t) {
        centroids[t] = (split[t].a + split[t].b + split[t].c) / 3.0;
        order[t] = static_cast<std::uint32_t>(t);
    }
    nodes_.reserve(2 * n / leaf_size + 2);
    build(order, 0, static_cast<std::uint32_t>(n), split, centroids);
    triangles_.resize(n);
    for (std::size_t k = 0; k < n; ++k) triangles_[k] = split[order[k]];
}

std::uint32_t WindingNumber::build(std::vector<std::uint32_t>& order, std::uint32_t first, std::uint32_t count,
                                   const std::vector<Triangle>& triangles, const std::vector<glm::dvec3>& centroids) {
    const std::uint32_t index = static_cast<std::uint32_t>(nodes_.size());
    nodes_.emplace_back();
    Node node;
    node.first = first;
    node.count = count;

    // Expansion point: the area-weighted centroid of the cluster.
    double area = 0.0;
    glm::dvec3 weighted(0.0), lo(INFINITY), hi(-INFINITY);
    for (std::uint32_t k = first; k < first + count; ++k) {
        const Triangle& t = triangles[order[k]];
        const glm::dvec3 an = 0.5 * glm::cross(t.b - t.a, t.c - t.a);  // area * unit normal
        const double a = glm::length(an);
        area += a;
        weighted += a * centroids[order[k]];
        node.normal += an;
        lo = glm::min(lo, centroids[order[k]]);
        hi = glm::max(hi, centroids[order[k]]);
    }
    node.center = area > 0.0 ? weighted / area : 0.5 * (lo + hi);
    // Moments, exact for a triangle (x linear over it): integral of d = A * (centroid - center),
    // integral of d d^T = A/12 * (sum_v d_v d_v^T + s s^T) with d_v = v - center, s = sum_v d_v.
    for (std::uint32_t k = first; k < first + count; ++k) {
        const Triangle& t = triangles[order[k]];
        const glm::dvec3 an = 0.5 * glm::cross(t.b - t.a, t.c - t.a);
        const glm::dvec3 d = centroids[order[k]] - node.center;
        const glm::dvec3 dv[3] = {t.a - node.center, t.b - node.center, t.c - node.center};
        const glm::dvec3 s = dv[0] + dv[1] + dv[2];
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                node.m[i][j] += d[i] * an[j];
                const double second = (dv[0][i] * dv[0][j] + dv[1][i] * dv[1][j] + dv[2][i] * dv[2][j] + s[i] * s[j]) / 12.0;
                for (int l = 0; l < 3; ++l) node.c[l][i][j] += an[l] * second;
            }
        for (const glm::dvec3& v : dv) node.radius = std::max(node.radius, glm::length(v));
    }
    for (int k = 0; k < 3; ++k)
        for (int i = 0; i < 3; ++i) node.u[k] += 2.0 * node.c[i][i][k] + node.c[k][i][i];

    if (count > leaf_size) {
        // Median split along the longest axis of the centroids' box.
        const glm::dvec3 extent = hi - lo;
        const int axis = extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
        const std::uint32_t half = count / 2;
        std::nth_element(order.begin() + first, order.begin() + first + half, order.begin() + first + count,
                         [&](std::uint32_t x, std::uint32_t y) { return centroids[x][axis] < centroids[y][axis]; });
        node.count = 0;
        node.left = build(order, first, half, triangles, centroids);
        node.right = build(order, first + half, count - half, triangles, centroids);
    }
    nodes_[index] = node;
    return index;
}

double WindingNumber::operator()(const glm::dvec3& q) const { return evaluate(q, beta2_); }

bool WindingNumber::inside(const glm::dvec3& q) const {
    // How far from 1/2 the coarse value must be to be trusted. Its error against the exact sum
    // is largest just off the surface, 0.28 at worst on the shared meshes
    // (Distance.CoarseWindingNumberStaysWithinTheSignMargin holds it under 0.3), so only
    // values below 0.1 or above 0.9 decide alone: most points, since w is near 0 or 1 away
    // from the surface.
    constexpr double kCoarseMargin = 0.4;
    const double coarse = evaluate(q, 1.0);
    if (std::abs(coarse - 0.5) > kCoarseMargin) return coarse > 0.5;
    return evaluate(q, beta2_) >= 0.5;
}

double WindingNumber::evaluate(const glm::dvec3& q, double beta2) const {
    if (nodes_.empty()) return 0.0;
    double w = 0.0;
    std::uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& node = nodes_[stack[--top]];
        const glm::dvec3 r = node.center - q;
        const double r2 = glm::dot(r, r);
        if (r2 > beta2 * node.radius * node.radius) {
            // Far field: Taylor expansion of (x - q)/|x - q|^3 about the centre, r = centre - q,
            // integrated against the normals (Barill et al. 2018, eq. 18, to their order 2):
            //   r.N/|r|^3 + (tr M - 3 r.M.r/|r|^2)/|r|^3 + (15 c:rrr/|r|^4 - 3 u.r/|r|^2)/(2|r|^3).
            const double inv_r2 = 1.0 / r2;
            const double inv_r3 = inv_r2 / std::sqrt(r2);
            double rmr = 0.0, crrr = 0.0;
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) {
                    rmr += r[i] * node.m[i][j] * r[j];
                    const double rr = r[i] * r[j];
                    crrr += rr * (node.c[0][i][j] * r[0] + node.c[1][i][j] * r[1] + node.c[2][i][j] * r[2]);
                }
            const double trace = node.m[0][0] + node.m[1][1] + node.m[2][2];
            const double order1 = glm::dot(r, node.normal);
            const double order2 = trace - 3.0 * rmr * inv_r2;
            const double order3 = 0.5 * (15.0 * crrr * inv_r2 - 3.0 * glm::dot(node.u, r)) * inv_r2;
            w += (order1 + order2 + order3) * inv_r3 * inv_4pi;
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
