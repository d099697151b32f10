#include "vkadf/analytic.h"

#include <cmath>
#include <map>
#include <string>
#include <utility>

#include "util/parallel.h"

namespace vkadf {

namespace {

// An octahedron subdivided twice, pushed onto the sphere: its 6 tips lie on the axes, so the
// bbox of its vertices is exactly the sphere's.
Mesh octasphere(glm::dvec3 centre, double radius) {
    std::vector<glm::dvec3> dirs = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    std::vector<glm::uvec3> tris = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                    {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
    for (int pass = 0; pass < 2; ++pass) {
        std::map<std::pair<unsigned, unsigned>, unsigned> midpoints;  // shared edges, one vertex
        auto midpoint = [&](unsigned a, unsigned b) {
            const auto key = std::minmax(a, b);
            auto it = midpoints.find(key);
            if (it != midpoints.end()) return it->second;
            dirs.push_back(glm::normalize(dirs[a] + dirs[b]));
            const unsigned index = unsigned(dirs.size() - 1);
            midpoints.emplace(key, index);
            return index;
        };
        std::vector<glm::uvec3> finer;
        for (const glm::uvec3& t : tris) {
            const unsigned ab = midpoint(t.x, t.y), bc = midpoint(t.y, t.z), ca = midpoint(t.z, t.x);
            finer.insert(finer.end(), {{t.x, ab, ca}, {ab, t.y, bc}, {ca, bc, t.z}, {ab, bc, ca}});
        }
        tris = std::move(finer);
    }
    Mesh mesh;
    for (const glm::dvec3& d : dirs) mesh.positions.push_back(glm::vec3(centre + radius * d));
    mesh.triangles = std::move(tris);
    mesh.bbox_min = glm::vec3(centre - glm::dvec3(radius));
    mesh.bbox_max = glm::vec3(centre + glm::dvec3(radius));
    mesh.source = "analytic sphere";
    return mesh;
}

class SphereOracle final : public DistanceOracle {
public:
    SphereOracle(glm::dvec3 centre, double radius, Mesh mesh)
        : centre_(centre), radius_(radius), mesh_(std::move(mesh)) {}

    DistanceSample query(const glm::dvec3& p) const override {
        const glm::dvec3 v = p - centre_;
        const double r = glm::length(v);
        DistanceSample s;
        s.distance = r - radius_;
        s.gradient = r > 0.0 ? v / r : glm::dvec3(1.0, 0.0, 0.0);
        s.closest = centre_ + radius_ * s.gradient;
        return s;
    }
    void query_many(std::span<const glm::dvec3> points, std::span<DistanceSample> out) const override {
        parallel_for(points.size(), 4096, [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i) out[i] = query(points[i]);
        });
    }
    SignMethod sign_method() const override { return SignMethod::pseudonormal; }
    const Mesh& mesh() const override { return mesh_; }

private:
    glm::dvec3 centre_;
    double radius_;
    Mesh mesh_;
};

bool finite(glm::dvec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

}  // namespace

Result<std::unique_ptr<DistanceOracle>> make_sphere_oracle(glm::dvec3 centre, double radius) {
    if (!finite(centre)) return Error{"sphere oracle: the centre must be finite"};
    if (!(radius > 0.0) || !std::isfinite(radius))
        return Error{"sphere oracle: the radius must be a finite number > 0, got " + std::to_string(radius)};
    return std::unique_ptr<DistanceOracle>(new SphereOracle(centre, radius, octasphere(centre, radius)));
}

Result<std::unique_ptr<DistanceOracle>> make_sphere_oracle(glm::dvec3 centre, double radius, glm::vec3 bbox_min,
                                                           glm::vec3 bbox_max) {
    auto sphere = make_sphere_oracle(centre, radius);
    if (!sphere) return sphere.error();
    if (!finite(glm::dvec3(bbox_min)) || !finite(glm::dvec3(bbox_max)) || !(bbox_min.x < bbox_max.x) ||
        !(bbox_min.y < bbox_max.y) || !(bbox_min.z < bbox_max.z))
        return Error{"sphere oracle: the bbox must be finite with min < max on every axis"};
    Mesh mesh = octasphere(centre, radius);
    mesh.bbox_min = bbox_min;
    mesh.bbox_max = bbox_max;
    return std::unique_ptr<DistanceOracle>(new SphereOracle(centre, radius, std::move(mesh)));
}

}  // namespace vkadf
