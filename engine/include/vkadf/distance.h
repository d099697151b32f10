// Stage 2 of the pipeline: the exact signed distance to a mesh, and its exact gradient.
#pragma once

#include <cstddef>
#include <memory>
#include <span>

#include <glm/glm.hpp>

#include "vkadf/mesh.h"
#include "vkadf/result.h"

namespace vkadf {

enum class SignMethod {
    automatic,       // pseudonormals on closed meshes, winding number otherwise
    pseudonormal,    // angle-weighted pseudonormals (Baerentzen & Aanaes): closed meshes
    winding_number,  // generalized winding number >= 0.5 is inside: open or messy meshes
};
const char* to_string(SignMethod method);

struct DistanceSample {
    double distance = 0.0;     // signed: negative inside
    glm::dvec3 gradient{0.0};  // unit; sign(d) * (p - closest) / |p - closest|
    glm::dvec3 closest{0.0};   // closest point on the mesh
};

// Closest-point queries through a BVH (Embree), sign by the chosen method. Immutable after
// creation; query() may be called from any number of threads at once.
class DistanceOracle {
public:
    static Result<std::unique_ptr<DistanceOracle>> create(const Mesh& mesh,
                                                          SignMethod sign = SignMethod::automatic);
    virtual ~DistanceOracle() = default;

    virtual DistanceSample query(const glm::dvec3& point) const = 0;
    // Evaluates all points on all hardware threads.
    virtual void query_many(std::span<const glm::dvec3> points,
                            std::span<DistanceSample> out) const = 0;
    virtual SignMethod sign_method() const = 0;  // the method in use (never automatic)
    virtual const Mesh& mesh() const = 0;
};

// Exact ray casting of the mesh (the reference every ADF image is judged against).
struct ExactHit {
    float t = 0.0f;               // distance along the unit direction; +inf on a miss
    glm::vec3 normal{0.0f};       // unit geometric normal of the hit triangle, from its
                                  // winding ((v1-v0) x (v2-v0)); (0,0,0) on a miss
    std::uint32_t triangle = ~0u;
};

class ExactRayCaster {
public:
    static Result<std::unique_ptr<ExactRayCaster>> create(const Mesh& mesh);
    virtual ~ExactRayCaster() = default;
    virtual ExactHit intersect(const glm::vec3& origin, const glm::vec3& direction) const = 0;
};

}  // namespace vkadf
