// Analytic distance fields for tests: exact answers with no mesh in the way.
#pragma once

#include <algorithm>
#include <cmath>

#include "util/parallel.h"
#include "vkadf/distance.h"

namespace vkadf::test {

// A sphere, as a DistanceOracle. Its mesh is only a bounding box (two points) for the root cube.
class SphereOracle : public DistanceOracle {
public:
    SphereOracle(glm::dvec3 centre, double radius) : centre_(centre), radius_(radius) {
        mesh_.bbox_min = glm::vec3(centre - glm::dvec3(radius));
        mesh_.bbox_max = glm::vec3(centre + glm::dvec3(radius));
        mesh_.source = "analytic sphere";
    }
    DistanceSample query(const glm::dvec3& p) const override {
        const glm::dvec3 v = p - centre_;
        const double r = glm::length(v);
        DistanceSample s;
        s.distance = r - radius_;
        s.gradient = r > 0 ? v / r : glm::dvec3(1, 0, 0);
        s.closest = centre_ + s.gradient * radius_;
        return s;
    }
    void query_many(std::span<const glm::dvec3> points, std::span<DistanceSample> out) const override {
        for (std::size_t i = 0; i < points.size(); ++i) out[i] = query(points[i]);
    }
    SignMethod sign_method() const override { return SignMethod::pseudonormal; }
    const Mesh& mesh() const override { return mesh_; }

private:
    glm::dvec3 centre_;
    double radius_;
    Mesh mesh_;
};

}  // namespace vkadf::test
