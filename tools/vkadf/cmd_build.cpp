#include <chrono>
#include <cstdio>

#include "cli.h"
#include "scene.h"

namespace vkadf::cli {

namespace {

struct BuildOptions {
    std::string mesh, out;
    options::MeshBuild build;
    bool json = false, quiet = false, scene = false;
    int mesh_index = -1;  // --mesh N
};

int run_build(const BuildOptions& o) {
    if (!is_mesh_path(o.mesh)) return fail("build takes a .glb or .gltf mesh, not '" + o.mesh + "'");
    auto loaded = load_or_build(o.mesh, o.build, !o.quiet && !o.json);
    if (!loaded) return fail(loaded.message());
    if (Result<void> s = save_adf(loaded->adf, o.out); !s) return fail(s.message());
    if (o.json) {
        Json j = adf_json(loaded->adf);
        j.update(build_stats_json(loaded->stats));
        j["load_seconds"] = loaded->load_seconds;
        j["oracle_seconds"] = loaded->oracle_seconds;
        j["gltf"] = gltf_report_json(loaded->gltf);
        j["output"] = o.out;
        std::printf("%s\n", j.dump().c_str());
    } else {
        print_build_stats(loaded->stats, loaded->adf);
        std::printf("wrote %s\n", o.out.c_str());
    }
    return 0;
}

// What one mesh's build adds to its entry of "per_adf".
Json mesh_json(const SceneMeshPlan& entry, const BuiltMesh& built) {
    Json j = build_stats_json(built.stats);
    j["oracle_seconds"] = built.oracle_seconds;
    j["gltf_mesh"] = entry.gltf_mesh;
    j["name"] = entry.name;
    j["triangles"] = entry.triangles;
    j["world_scale"] = entry.world_scale;
    j["finest_cell_world"] = entry.world_scale * entry.root_size / double(1u << entry.params.max_level);
    return j;
}

// --scene: one ADF per mesh, scheduled over the cores by build_plan_meshes (scene.h), and
// the instance table; --mesh N: the plan's mesh N alone, as a plain .adf for `vkadf assemble`.
int run_scene_build(const BuildOptions& o) {
    if (!is_mesh_path(o.mesh)) return fail("build takes a .glb or .gltf mesh, not '" + o.mesh + "'");
    const bool progress = !o.quiet && !o.json;
    const auto start = std::chrono::steady_clock::now();
    auto planned = plan_gltf_scene(o.mesh, o.build.params);
    if (!planned) return fail(planned.message());
    const SceneBuildPlan& plan = planned->plan;
    if (progress) {
        std::fprintf(stderr, "read %s: %s\n", o.mesh.c_str(), describe(planned->gltf.report).c_str());
        for (const std::string& w : planned->gltf.report.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
        std::fprintf(stderr, "scene: %zu ADFs, %zu instances; the merged build's finest cell is %.4g world units\n",
                     plan.meshes.size(), plan.instances.size(), plan.finest_cell);
    }
    if (!o.quiet)
        for (const std::string& w : plan.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());

    if (o.mesh_index >= 0) {
        if (std::size_t(o.mesh_index) >= plan.meshes.size())
            return fail(o.mesh + " has " + std::to_string(plan.meshes.size()) + " meshes to build: use --mesh 0.." +
                        std::to_string(plan.meshes.size() - 1) + " (`vkadf info " + o.mesh + "` lists them)");
        auto built = build_plan_mesh(planned.value(), std::size_t(o.mesh_index), o.build.sign, progress);
        if (!built) return fail(built.message());
        if (Result<void> s = save_adf(built->adf, o.out); !s) return fail(s.message());
        if (o.json) {
            Json j = adf_json(built->adf);
            j.update(mesh_json(plan.meshes[std::size_t(o.mesh_index)], built.value()));
            j["mesh"] = o.mesh_index;
            j["output"] = o.out;
            std::printf("%s\n", j.dump().c_str());
        } else {
            print_build_stats(built->stats, built->adf);
            std::printf("wrote %s (mesh %d of %zu)\n", o.out.c_str(), o.mesh_index, plan.meshes.size());
        }
        return 0;
    }

    auto built = build_plan_meshes(planned.value(), o.build.sign, progress);
    if (!built) return fail(built.message());
    std::vector<Adf> adfs;
    Json per_mesh = Json::array();
    double build_seconds = 0.0;  // summed over meshes: more than the wall time when they overlap
    for (std::size_t m = 0; m < plan.meshes.size(); ++m) {
        BuiltMesh& mesh = built.value()[m];
        build_seconds += mesh.stats.seconds + mesh.oracle_seconds;
        per_mesh.push_back(mesh_json(plan.meshes[m], mesh));
        adfs.push_back(std::move(mesh.adf));
    }
    auto scene = assemble_scene(plan, std::move(adfs));
    if (!scene) return fail(scene.message());
    if (Result<void> s = save_scene(scene.value(), o.out); !s) return fail(s.message());
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (o.json) {
        Json j = scene_json(scene.value());
        for (std::size_t m = 0; m < per_mesh.size(); ++m) j["per_adf"][m].update(per_mesh[m]);
        j["build_seconds"] = build_seconds;
        j["wall_seconds"] = wall;
        j["load_seconds"] = planned->gltf.report.seconds;
        j["finest_cell"] = plan.finest_cell;
        j["merged_root_size"] = plan.merged_root_size;
        j["peak_memory_mib"] = peak_memory_mib();
        j["warnings"] = plan.warnings;
        j["gltf"] = gltf_report_json(planned->gltf.report);
        j["output"] = o.out;
        std::printf("%s\n", j.dump().c_str());
    } else {
        print_scene_summary(scene.value());
        std::printf("built %zu ADFs in %.2f s (%.2f s in all), peak memory %.0f MiB\nwrote %s\n", plan.meshes.size(),
                    build_seconds, wall, peak_memory_mib(), o.out.c_str());
    }
    return 0;
}

}  // namespace

Command build_command(CLI::App& vkadf) {
    auto o = std::make_shared<BuildOptions>();
    CLI::App* app = add_command(vkadf, "build", "build an ADF from a glTF mesh", "MESH.glb -o OUT.adf [options]",
                                "Builds an adaptively sampled distance field of a glTF 2.0 mesh (.glb or .gltf).\n"
                                "Progress goes to stderr; statistics to stdout (one JSON object with --json).\n"
                                "With --scene, one ADF per glTF mesh, placed by the node hierarchy, each as fine\n"
                                "in world units as the merged build (docs/scaling.md); --mesh N builds one of them\n"
                                "alone, for `vkadf assemble`.");
    app->add_option("MESH.glb", o->mesh, "the mesh")->required();
    app->add_option("-o", o->out, "the ADF to write")->type_name("OUT.adf")->required();
    options::add_build_options(*app, o->build, "Options");
    app->add_flag("--json", o->json, "print the statistics as one JSON object");
    app->add_flag("--quiet", o->quiet, "no progress");
    CLI::Option* scene = app->add_flag("--scene", o->scene, "a scene file: one ADF per glTF mesh and the instances");
    CLI::Option* mesh = options::add_integer(*app, "--mesh", o->mesh_index, 0, int(kMaxSceneAdfs) - 1,
                                             "build only the scene's mesh N (0-based, as --scene numbers them)");
    scene->excludes(mesh);
    return {app, "one mesh (MESH.glb)",
            [o] { return o->scene || o->mesh_index >= 0 ? run_scene_build(*o) : run_build(*o); }};
}

}  // namespace vkadf::cli
