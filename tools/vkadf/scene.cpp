#include "scene.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <numeric>

#include "util/parallel.h"

namespace vkadf::cli {

Result<PlannedScene> plan_gltf_scene(const std::string& path, const BuildParams& params) {
    if (Result<void> s = validate(params); !s) return s.error();
    auto gltf = load_gltf_scene(path);
    if (!gltf) return gltf.error();
    auto plan = plan_scene_build(gltf.value(), params);
    if (!plan) return plan.error();
    return PlannedScene{std::move(gltf.value()), std::move(plan.value())};
}

Result<BuiltMesh> build_plan_mesh(const PlannedScene& scene, std::size_t index, SignMethod sign, bool progress) {
    const SceneMeshPlan& entry = scene.plan.meshes.at(index);
    auto mesh = scene_mesh(scene.gltf, entry);
    if (!mesh) return mesh.error();
    BuiltMesh out;
    const auto start = std::chrono::steady_clock::now();
    auto oracle = DistanceOracle::create(mesh.value(), sign);
    if (!oracle) return Error{"mesh " + std::to_string(index) + ": " + oracle.message(), oracle.error().kind};
    out.oracle_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    BuildParams params = entry.params;
    if (progress) {
        std::fprintf(stderr,
                     "mesh %zu of %zu (glTF mesh %d%s%s): %zu triangles, %zu instances, level %d, max error %.3g; "
                     "sign by %s\n",
                     index, scene.plan.meshes.size(), entry.gltf_mesh, entry.name.empty() ? "" : " ",
                     entry.name.c_str(), entry.triangles, entry.instances, params.max_level, params.max_error,
                     to_string(oracle.value()->sign_method()));
        params.progress = [](const BuildProgress& pr) {
            std::fprintf(stderr, "  level %2d: %9zu cells  (%zu so far, %.2f s)\n", pr.level, pr.cells_at_level,
                         pr.cells_so_far, pr.seconds);
        };
    }
    auto adf = build_adf(*oracle.value(), params, &out.stats);
    if (!adf) return Error{"mesh " + std::to_string(index) + ": " + adf.message(), adf.error().kind};
    out.adf = std::move(adf.value());
    return out;
}

namespace {

// What a mesh's build costs, roughly, before it is built: its triangles. Measured on
// 2CylinderEngine's 29 meshes (docs/performance-log.md), the build time follows the triangle
// count far more closely than the level does (a level-7 mesh of 191 triangles took 0.06 s, one
// of 11,140 took 7.6 s). Only the order and the split between alone and together depend on it,
// never the output.
double estimated_cost(const SceneMeshPlan& entry) { return double(entry.triangles); }

}  // namespace

Result<std::vector<BuiltMesh>> build_plan_meshes(const PlannedScene& scene, SignMethod sign, bool progress) {
    const std::vector<SceneMeshPlan>& meshes = scene.plan.meshes;
    std::vector<std::size_t> order(meshes.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return estimated_cost(meshes[a]) > estimated_cost(meshes[b]);
    });
    double total = 0.0;
    for (const SceneMeshPlan& entry : meshes) total += estimated_cost(entry);
    // Only small meshes go one a core: a large one built on one core decides when the group
    // ends while the other cores idle (with a whole core's share as the limit, 2CylinderEngine
    // at --max-level 6 built about 7% slower than one mesh after another, on a busy 2-core
    // machine). An eighth of a core's share keeps the group's last mesh short.
    const unsigned threads = hardware_threads();
    const double share = total / double(8 * threads);
    std::vector<std::size_t> alone, together;
    for (std::size_t m : order) (threads > 1 && estimated_cost(meshes[m]) <= share ? together : alone).push_back(m);

    std::vector<Result<BuiltMesh>> built(meshes.size(), Error{"not built"});
    for (std::size_t m : alone) {
        built[m] = build_plan_mesh(scene, m, sign, progress);
        if (!built[m]) return built[m].error();
    }
    std::mutex report;
    std::size_t finished = alone.size();
    // One mesh a chunk: the builder's own loops then run on the thread that took the mesh.
    parallel_for(together.size(), 1, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
            const std::size_t m = together[i];
            built[m] = build_plan_mesh(scene, m, sign, false);
            if (!progress) continue;
            std::lock_guard<std::mutex> lock(report);
            const SceneMeshPlan& entry = meshes[m];
            ++finished;
            if (built[m])
                std::fprintf(stderr,
                             "mesh %zu of %zu (glTF mesh %d%s%s): %zu triangles, level %d: %zu cells in %.2f s "
                             "(%zu of %zu done)\n",
                             m, meshes.size(), entry.gltf_mesh, entry.name.empty() ? "" : " ", entry.name.c_str(),
                             entry.triangles, entry.params.max_level, built[m]->stats.cells,
                             built[m]->stats.seconds + built[m]->oracle_seconds, finished, meshes.size());
        }
    });
    std::vector<BuiltMesh> out;
    out.reserve(meshes.size());
    for (Result<BuiltMesh>& b : built) {  // the first failure in plan order, whichever ran first
        if (!b) return b.error();
        out.push_back(std::move(b.value()));
    }
    return out;
}

Json scene_json(const AdfScene& scene) {
    std::vector<std::size_t> uses(scene.adfs.size(), 0);
    for (const SceneInstance& instance : scene.instances) ++uses[instance.adf];
    Json per_adf = Json::array();
    std::size_t bytes = 0, cells = 0;
    for (std::size_t a = 0; a < scene.adfs.size(); ++a) {
        Json j = adf_json(scene.adfs[a]);
        j["instances"] = uses[a];
        bytes += std::size_t(j["bytes"]);
        cells += std::size_t(j["cells"]);
        per_adf.push_back(std::move(j));
    }
    return {{"format", "scene"},
            {"instances", scene.instances.size()},
            {"adfs", scene.adfs.size()},
            {"mode", to_string(scene.adfs.front().mode)},
            {"cells", cells},
            {"bytes", bytes},
            {"bbox_min", {scene.bbox_min.x, scene.bbox_min.y, scene.bbox_min.z}},
            {"bbox_max", {scene.bbox_max.x, scene.bbox_max.y, scene.bbox_max.z}},
            {"per_adf", per_adf}};
}

void print_scene_summary(const AdfScene& scene) {
    const Json j = scene_json(scene);
    std::printf(
        "scene: %zu instances of %zu %s ADFs, %zu cells, GPU memory %.3f MiB; bounds (%.4g, %.4g, %.4g) .. "
        "(%.4g, %.4g, %.4g)\n",
        scene.instances.size(), scene.adfs.size(), to_string(scene.adfs.front().mode), std::size_t(j["cells"]),
        double(j["bytes"]) / (1024.0 * 1024.0), scene.bbox_min.x, scene.bbox_min.y, scene.bbox_min.z, scene.bbox_max.x,
        scene.bbox_max.y, scene.bbox_max.z);
    for (std::size_t a = 0; a < scene.adfs.size(); ++a) {
        std::printf("ADF %zu (%zu instances): ", a, std::size_t(j["per_adf"][a]["instances"]));
        std::fflush(stdout);
        print_adf_summary(scene.adfs[a]);
    }
}

std::vector<TraceInstance> trace_instances(const AdfScene& scene) {
    std::vector<TraceInstance> out;
    out.reserve(scene.instances.size());
    for (const SceneInstance& s : scene.instances) out.push_back({s.adf, s.transform, s.id, s.colour});
    return out;
}

}  // namespace vkadf::cli
