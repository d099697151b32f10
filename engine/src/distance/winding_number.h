// Generalized winding number of a triangle soup (Jacobson et al. 2013), evaluated fast and
// hierarchically as in Barill et al. 2018, "Fast winding numbers for soups and clouds": a BVH
// over the triangles; a cluster far from the query point (distance > beta * its radius) is
// replaced by its dipole expansion up to second order, near clusters are summed exactly with the
// van Oosterom-Strackee solid angle. w is ~1 inside a closed outward-wound mesh, ~0 outside,
// and degrades gracefully on open, overlapping or inconsistent meshes.
// Triangles much longer than the typical one are first bisected (exact: solid angles add up),
// because a long sliver makes every cluster holding it large, so that it is opened from afar;
// on 2CylinderEngine this cuts the exactly summed triangles per query ~7x.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "vkadf/mesh.h"

namespace vkadf {

// Exact solid angle of triangle (a, b, c) seen from q, divided by 4 pi. Zero (never NaN) for
// degenerate triangles and for q in the triangle's plane.
double triangle_winding_number(const glm::dvec3& q, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c);

class WindingNumber {
public:
    // beta: far-field acceptance (cluster used as a whole when |q - centre| > beta * radius).
    explicit WindingNumber(const Mesh& mesh, double beta = 2.0);
    double operator()(const glm::dvec3& q) const;   // hierarchical
    // w(q) >= 1/2, the sign the oracle needs: a coarse pass (clusters accepted at 1 radius)
    // decides where it lies clearly away from 1/2; the accurate one runs only near it.
    bool inside(const glm::dvec3& q) const;
    double exact(const glm::dvec3& q) const;        // brute-force sum, for tests
    std::size_t triangle_count() const { return triangles_.size(); }  // after splitting

private:
    struct Triangle {
        glm::dvec3 a, b, c;
    };
    struct Node {
        glm::dvec3 center{0.0};  // area-weighted centroid: the expansion point
        double radius = 0.0;     // of the ball around center holding the cluster
        glm::dvec3 normal{0.0};  // order 1: sum of area * unit normal
        double m[3][3] = {};     // order 2: sum of integral of (x - center)_i * normal_j
        double c[3][3][3] = {};  // order 3: sum of integral of normal_i (x - center)_j (x - center)_k
        glm::dvec3 u{0.0};       // contraction of c: 2 c_iik + c_kjj (per k)
        std::uint32_t first = 0, count = 0;  // triangles of a leaf
        std::uint32_t left = 0, right = 0;   // children of an inner node (count == 0)
    };
    double evaluate(const glm::dvec3& q, double beta2) const;
    std::uint32_t build(std::vector<std::uint32_t>& order, std::uint32_t first, std::uint32_t count,
                        const std::vector<Triangle>& triangles, const std::vector<glm::dvec3>& centroids);

    std::vector<Triangle> triangles_;  // after splitting, in BVH leaf order
    std::vector<Node> nodes_;
    double beta2_;
};

}  // namespace vkadf
