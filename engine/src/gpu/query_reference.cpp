// The C++ reference of the GPU query (vkadf/query.h): the same quantity from the C++
// reconstruction (vkadf::sample's), with the transforms in double.
#include <cmath>
#include <limits>
#include <string>

#include <glm/gtc/matrix_transform.hpp>

#include "format/gpu_layout.h"
#include "format/octree.h"
#include "gpu/frame_plan.h"
#include "shaders/layout.h"
#include "util/parallel.h"
#include "vkadf/query.h"
#include "vkadf/reconstruct.h"
#include "vkadf/scene.h"

namespace vkadf {

namespace {

struct Placed {
    std::uint32_t instance;
    const Adf* adf;
    glm::dmat4 world_to_root;
    glm::dmat4 float_world_to_root;  // its coefficients rounded to float, as the instance record holds them
    double world_per_root;           // the GPU's float factor (frame_plan.h), so both scale alike
    bool similar;                    // whether that is exact (else a lower bound)
    glm::dvec3 lo, hi;               // the box of its occupied cells, as the GPU's BVH holds it
};

}  // namespace

Result<std::vector<glm::vec4>> query_reference(std::span<const Adf> adfs, std::span<const TraceInstance> instances,
                                               std::span<const glm::vec3> points, std::vector<std::uint32_t>* nearest) {
    // The occupied cells of each ADF, as upload_adfs finds them (from its GPU layout).
    std::vector<std::vector<std::uint32_t>> occupied(adfs.size());
    for (std::size_t a = 0; a < adfs.size(); ++a) {
        auto layout = encode_gpu_layout(adfs[a]);
        if (!layout) return Error{"ADF " + std::to_string(a) + ": " + layout.message(), layout.error().kind};
        occupied[a] = occupied_cells(layout.value());
    }
    std::vector<Placed> placed;
    for (std::size_t k = 0; k < instances.size(); ++k) {
        const TraceInstance& instance = instances[k];
        if (instance.adf >= adfs.size())
            return Error{"instance " + std::to_string(k) + " names ADF " + std::to_string(instance.adf) + ", but " +
                             std::to_string(adfs.size()) + " are given",
                         ErrorKind::invalid_argument};
        if (const std::string problem = transform_problem(instance.transform); !problem.empty())
            return Error{"instance " + std::to_string(k) + ": " + problem, ErrorKind::invalid_argument};
        const Adf& adf = adfs[instance.adf];
        if (occupied[instance.adf].empty()) continue;  // no surface: nothing to be near
        glm::dmat4 root_to_model = glm::translate(glm::dmat4(1.0), adf.root_min);
        root_to_model = glm::scale(root_to_model, glm::dvec3(adf.root_size));
        const glm::dmat4 root_to_world = instance.transform * root_to_model;
        const glm::dmat4 world_to_root = glm::inverse(root_to_world);
        Placed p{std::uint32_t(k),
                 &adf,
                 world_to_root,
                 glm::dmat4(glm::mat4(world_to_root)),
                 double(least_world_per_root(instance.transform, adf.root_min, adf.root_size)),
                 is_similarity_without_mirror(instance.transform),
                 glm::dvec3(0.0),
                 glm::dvec3(0.0)};
        glm::dvec3 occupied_min, occupied_max, lo, hi;
        occupied_box(occupied[instance.adf], occupied_min, occupied_max);
        occupied_world_box(root_to_world, occupied_min, occupied_max, lo, hi);
        glm::vec3 flo, fhi;
        float_box(lo, hi, flo, fhi);
        p.lo = glm::dvec3(flo);
        p.hi = glm::dvec3(fhi);
        placed.push_back(p);
    }
    std::vector<glm::vec4> results(points.size());
    if (nearest) nearest->assign(points.size(), kNoInstance);
    parallel_for(points.size(), 1024, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
            const glm::dvec3 p(points[i]);
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
                results[i] = glm::vec4(std::numeric_limits<float>::quiet_NaN());
                continue;
            }
            double best = std::numeric_limits<double>::infinity();
            glm::dvec3 best_gradient(0.0);
            std::uint32_t best_instance = kNoInstance;
            for (const Placed& instance : placed) {
                // An instance whose surface is farther than the best so far cannot be nearer.
                const double to_box =
                    glm::length(glm::max(glm::dvec3(0.0), glm::max(instance.lo - p, p - instance.hi)));
                if (to_box > 0.0 && to_box >= best) continue;
                const Adf& adf = *instance.adf;
                // The map's float coefficients, as the GPU holds them, applied exactly (products of
                // floats are exact in double).
                const glm::dvec3 q(instance.float_world_to_root * glm::dvec4(p, 1.0));
                const glm::dvec3 inside = glm::clamp(q, glm::dvec3(0.0), glm::dvec3(1.0));
                // sample()'s reconstruction, at the root-units point rounded once.
                const LeafLookup cell = find_leaf(adf, glm::vec3(inside));
                const Reconstruction r = reconstruct(adf.mode, cell_samples(adf, cell.leaf), cell.uvw, cell.size);
                const glm::dvec3 g(r.gradient);
                const glm::dvec3 out = q - inside;
                const double beyond = glm::length(out);
                double d = (double(r.value) + beyond) * instance.world_per_root;
                // A lower bound, and so is the way to the box: the larger (vkadf/query.h).
                if (!instance.similar && to_box > 0.0 && to_box > d) {
                    if (!(to_box < best)) continue;
                    best = to_box;
                    best_instance = instance.instance;
                    const glm::dvec3 way = p - glm::clamp(p, instance.lo, instance.hi);
                    best_gradient = way / glm::length(way);
                    continue;
                }
                if (!(d < best)) continue;
                best = d;
                best_instance = instance.instance;
                // The field's gradient in root units (along the axes past the cube, the way out's),
                // then through the transpose of the world-to-root map's linear part.
                glm::dvec3 root_gradient(g);
                for (int axis = 0; axis < 3; ++axis)
                    if (out[axis] != 0.0) root_gradient[axis] = out[axis] / beyond;
                best_gradient =
                    glm::transpose(glm::dmat3(instance.world_to_root)) * root_gradient * instance.world_per_root;
            }
            results[i] = glm::vec4(float(best), glm::vec3(best_gradient));
            if (nearest) (*nearest)[i] = best_instance;
        }
    });
    return results;
}

}  // namespace vkadf
