// A glTF scene as one ADF per mesh (vkadf/scene_build.h).
//
// Matching the merged build: a merged build's root cube has side R = root_cube(world bbox), its
// finest cell R / 2^L and its error bound e R (world units). Mesh k, built in its own space with
// root side r_k and placed with a stretch of at most s_k (world units per mesh unit, the largest
// over its instances), has a finest world cell s_k r_k / 2^L_k and an error bound e_k s_k r_k. So
//   L_k = L + ceil(log2(s_k r_k / R))   (the smallest level whose cell is no coarser than R / 2^L)
//   e_k = e R / (s_k r_k)               (the same world error bound)
// clamped to the builder's ranges. Then the cube grows about its centre to r_k = 2^L_k R / (2^L s_k),
// so the finest world cell is R / 2^L exactly, and e_k follows it. One mesh placed by the identity
// gets L, e and its own cube exactly.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "vkadf/scene_build.h"

namespace vkadf {

namespace {

// The largest singular value of the linear part: how far the map stretches any direction. Power
// iteration on M^T M, from a fixed start (deterministic: --mesh and --scene must agree bit for bit).
double largest_stretch(const glm::dmat4& transform) {
    const glm::dmat3 m(transform);
    const glm::dmat3 mtm = glm::transpose(m) * m;
    glm::dvec3 v(0.57735, 0.57735, 0.57735);
    double sigma2 = 0.0;
    for (int i = 0; i < 64; ++i) {
        glm::dvec3 w = mtm * v;
        const double length = glm::length(w);
        if (!(length > 0.0)) {  // v in the null space: try the axes
            v = glm::dvec3(1.0, 0.0, 0.0);
            w = mtm * v;
            if (!(glm::length(w) > 0.0)) break;
            continue;
        }
        sigma2 = length;
        v = w / length;
    }
    // Power iteration approaches from below; the column lengths bound it from below too.
    const double columns = std::max({glm::length(m[0]), glm::length(m[1]), glm::length(m[2])});
    return std::max(std::sqrt(sigma2), columns);
}

std::string short_number(double x) {
    char text[32];
    std::snprintf(text, sizeof(text), "%.4g", x);
    return text;
}

}  // namespace

Result<Mesh> scene_mesh(const MeshScene& scene, const SceneMeshPlan& entry) {
    if (entry.mesh >= scene.meshes.size())
        return Error{"the plan names mesh " + std::to_string(entry.mesh) + " of a scene of " +
                         std::to_string(scene.meshes.size()),
                     ErrorKind::invalid_argument};
    // flatten() of the mesh alone, placed by the identity: the checks a merged mesh gets.
    MeshScene alone;
    alone.meshes.push_back(scene.meshes[entry.mesh]);
    alone.instances.push_back(MeshInstance{});
    alone.source = scene.source + " mesh " + std::to_string(entry.gltf_mesh);
    return flatten(alone);
}

Result<SceneBuildPlan> plan_scene_build(const MeshScene& scene, const BuildParams& merged) {
    if (Result<void> valid = validate(merged); !valid) return valid.error();
    SceneBuildPlan plan;
    // The merged mesh's bbox, computed as flatten() computes its positions (double, then float),
    // without building it: every instance counts, the ones left out below too.
    glm::vec3 lo(std::numeric_limits<float>::infinity()), hi(-std::numeric_limits<float>::infinity());
    for (const MeshInstance& instance : scene.instances)
        for (const glm::vec3& q : scene.meshes[instance.mesh].positions) {
            const glm::vec3 p(instance.transform * glm::dvec4(q.x, q.y, q.z, 1.0));
            lo = glm::min(lo, p);
            hi = glm::max(hi, p);
        }
    if (!(lo.x <= hi.x))
        return Error{scene.source + ": the scene places no vertex: nothing to build", ErrorKind::invalid_data};
    plan.bbox_min = lo;
    plan.bbox_max = hi;
    glm::dvec3 merged_min;
    root_cube(lo, hi, merged_min, plan.merged_root_size);
    plan.finest_cell = plan.merged_root_size / double(1u << merged.max_level);

    // Meshes in first-use order; a mesh without triangles or without a traceable instance has no ADF.
    std::vector<std::int64_t> adf_of(scene.meshes.size(), -1);
    std::vector<double> stretch(scene.meshes.size(), 0.0);
    std::vector<std::size_t> uses(scene.meshes.size(), 0);
    std::vector<bool> placed(scene.instances.size(), false);
    for (std::size_t k = 0; k < scene.instances.size(); ++k) {
        const MeshInstance& instance = scene.instances[k];
        const SceneMesh& mesh = scene.meshes[instance.mesh];
        const std::string which = "instance " + std::to_string(k) + " (node " + std::to_string(instance.node) +
                                  (instance.node_name.empty() ? "" : " '" + instance.node_name + "'") + ")";
        if (mesh.triangles.empty()) continue;  // reported once per mesh below
        if (const std::string problem = transform_problem(instance.transform); !problem.empty()) {
            plan.warnings.push_back(which + " left out: " + problem);
            continue;
        }
        placed[k] = true;
        stretch[instance.mesh] = std::max(stretch[instance.mesh], largest_stretch(instance.transform));
        ++uses[instance.mesh];
    }
    for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
        const SceneMesh& mesh = scene.meshes[m];
        if (mesh.triangles.empty()) {
            plan.warnings.push_back("mesh " + std::to_string(mesh.gltf_mesh) + " has no triangles: no ADF");
            continue;
        }
        if (uses[m] == 0) continue;
        SceneMeshPlan entry;
        entry.mesh = std::uint32_t(m);
        entry.gltf_mesh = mesh.gltf_mesh;
        entry.name = mesh.name;
        entry.world_scale = stretch[m];
        entry.instances = uses[m];
        entry.triangles = mesh.triangles.size();
        root_cube(mesh.bbox_min, mesh.bbox_max, entry.root_min, entry.root_size);
        entry.params = merged;
        entry.params.progress = nullptr;
        const double ratio = plan.merged_root_size / (entry.world_scale * entry.root_size);  // R / (s r)
        // The tolerance keeps a ratio of exactly 1 (one mesh, the identity) from rounding up a level.
        const int extra = int(std::ceil(-std::log2(ratio) - 1e-9));
        entry.level_offset = extra;
        const int level = merged.max_level + extra;
        entry.params.max_level = std::clamp(level, kMinLevel, kMaxLevel);
        if (level > kMaxLevel)
            plan.warnings.push_back("mesh " + std::to_string(mesh.gltf_mesh) + " would need level " +
                                    std::to_string(level) + " to match the merged build's finest cell; built at " +
                                    std::to_string(kMaxLevel) + " (lower --max-level, or build it merged)");
        // The cube grown about its centre (by less than 2x) so that the finest cell, placed by the
        // largest stretch, is the merged build's exactly, not up to half of it: a finer cell
        // buys little accuracy and costs the test of nearly every cell a level above it.
        if (level == entry.params.max_level) {
            const double matched = plan.finest_cell * double(1u << level) / entry.world_scale;
            if (matched > entry.root_size) {
                entry.root_min += glm::dvec3(0.5 * (entry.root_size - matched));
                entry.root_size = matched;
            }
        }
        entry.params.root_min = entry.root_min;
        entry.params.root_size = entry.root_size;
        // Below 1 (the builder's range) however small the mesh is in the world.
        entry.params.max_error =
            std::min(merged.max_error * plan.merged_root_size / (entry.world_scale * entry.root_size), 0.5);
        adf_of[m] = std::int64_t(plan.meshes.size());
        plan.meshes.push_back(std::move(entry));
    }
    if (plan.meshes.empty())
        return Error{scene.source + ": no mesh with triangles has an instance that can be placed: nothing to build",
                     ErrorKind::invalid_data};
    for (std::size_t k = 0; k < scene.instances.size(); ++k) {
        if (!placed[k]) continue;
        const MeshInstance& instance = scene.instances[k];
        SceneInstance out;
        out.adf = std::uint32_t(adf_of[instance.mesh]);
        out.transform = instance.transform;
        out.id = std::uint32_t(plan.instances.size());
        out.name = instance.node_name.substr(0, kMaxSceneNameBytes);
        plan.instances.push_back(std::move(out));
    }
    if (plan.instances.size() > kMaxSceneInstancesInFile)
        return Error{scene.source + ": " + std::to_string(plan.instances.size()) + " instances, more than the " +
                         std::to_string(kMaxSceneInstancesInFile) + " a scene file holds",
                     ErrorKind::limit};
    return plan;
}

ScenePartsCheck check_scene_parts(const SceneBuildPlan& plan, const std::vector<Adf>& adfs) {
    ScenePartsCheck check;
    if (adfs.empty() || adfs.size() != plan.meshes.size()) return check;
    const auto part = [&](std::size_t a) {
        const SceneMeshPlan& entry = plan.meshes[a];
        return "part " + std::to_string(a) + " (glTF mesh " + std::to_string(entry.gltf_mesh) +
               (entry.name.empty() ? "" : " '" + entry.name + "'") + ")";
    };
    for (std::size_t a = 1; a < adfs.size(); ++a)
        if (adfs[a].mode != adfs[0].mode || adfs[a].gradients != adfs[0].gradients)
            check.kind_problems.push_back(part(a) + " is " + to_string(adfs[a].mode) + "/" +
                                          to_string(adfs[a].gradients) + " but part 0 is " + to_string(adfs[0].mode) +
                                          "/" + to_string(adfs[0].gradients) +
                                          ": a scene holds one kind of ADF; build every part with the same --mode "
                                          "and --gradients");

    // Each part's level admits a range of merged levels: one, or all beyond a clamp. The level
    // most parts admit is the build's; the parts that do not admit it are named.
    std::vector<std::pair<int, int>> implied(adfs.size());
    for (std::size_t a = 0; a < adfs.size(); ++a) {
        const int level = int(adfs[a].max_level), merged = level - plan.meshes[a].level_offset;
        implied[a] = {level <= kMinLevel ? kMinLevel : merged, level >= kMaxLevel ? kMaxLevel : merged};
    }
    const auto admits = [&](std::size_t a, int level) {
        return implied[a].first <= level && level <= implied[a].second;
    };
    std::size_t most = 0;
    for (int level = kMinLevel; level <= kMaxLevel; ++level) {
        std::size_t n = 0;
        for (std::size_t a = 0; a < adfs.size(); ++a) n += admits(a, level);
        if (n > most) {
            most = n;
            check.merged_level_min = check.merged_level_max = level;
        } else if (n == most && level == check.merged_level_max + 1) {
            check.merged_level_max = level;  // clamped parts: the levels they all admit
        }
    }
    const auto levels = [](int first, int last) {
        return std::to_string(first) + (first == last ? "" : ".." + std::to_string(last));
    };
    for (std::size_t a = 0; a < adfs.size(); ++a)
        if (!admits(a, check.merged_level_min))
            check.parameter_problems.push_back(part(a) + " was built at level " + std::to_string(adfs[a].max_level) +
                                               ", from --max-level " + levels(implied[a].first, implied[a].second) +
                                               " for the scene; the other parts from --max-level " +
                                               levels(check.merged_level_min, check.merged_level_max) +
                                               ": build every part with the same --max-level");

    // The same world error bound, up to rounding; a part at the builder's cap of 0.5 may have
    // less. The bound most uncapped parts share is the build's.
    const auto world_error = [&](std::size_t a) {
        return adfs[a].max_error * plan.meshes[a].world_scale * plan.meshes[a].root_size;
    };
    const auto same = [](double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(a, b); };
    double reference = 0.0;
    most = 0;
    for (std::size_t a = 0; a < adfs.size(); ++a) {
        std::size_t n = 0;
        for (std::size_t b = 0; b < adfs.size(); ++b) n += same(world_error(a), world_error(b));
        if (n > most || (n == most && adfs[a].max_error < 0.5 && world_error(a) > reference)) {
            most = n;
            reference = world_error(a);
        }
    }
    for (std::size_t a = 0; a < adfs.size(); ++a) {
        const double w = world_error(a);
        if (!same(w, reference) && !(adfs[a].max_error >= 0.5 && w <= reference))
            check.parameter_problems.push_back(part(a) + " has a world error bound of " + short_number(w) +
                                               " (--max-error " + short_number(w / plan.merged_root_size) +
                                               " for the scene), the other parts " + short_number(reference) +
                                               " (--max-error " + short_number(reference / plan.merged_root_size) +
                                               "): build every part with the same --max-error");
    }
    check.world_error = reference;
    return check;
}

Result<AdfScene> assemble_scene(const SceneBuildPlan& plan, std::vector<Adf> adfs) {
    if (adfs.size() != plan.meshes.size())
        return Error{"the scene has " + std::to_string(plan.meshes.size()) + " meshes to build (--mesh 0.." +
                         std::to_string(plan.meshes.size() - 1) + "), but " + std::to_string(adfs.size()) +
                         " ADFs were given: give one per mesh, in order",
                     ErrorKind::invalid_argument};
    for (std::size_t a = 0; a < adfs.size(); ++a) {
        const SceneMeshPlan& entry = plan.meshes[a];
        if (adfs[a].root_min != entry.root_min || adfs[a].root_size != entry.root_size)
            return Error{"ADF " + std::to_string(a) + " is not the scene's mesh " + std::to_string(a) + " (glTF mesh " +
                             std::to_string(entry.gltf_mesh) + (entry.name.empty() ? "" : " '" + entry.name + "'") +
                             "): its root cube differs; build it with `vkadf build SCENE.glb --mesh " +
                             std::to_string(a) + "` from the same file",
                         ErrorKind::invalid_argument};
    }
    AdfScene scene;
    scene.adfs = std::move(adfs);
    scene.instances = plan.instances;
    scene.bbox_min = plan.bbox_min;
    scene.bbox_max = plan.bbox_max;
    if (Result<void> valid = validate_scene(scene); !valid) return valid.error();
    return scene;
}

}  // namespace vkadf
