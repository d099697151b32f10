#include <cstdio>

#include "cli.h"
#include "scene.h"

namespace vkadf::cli {

namespace {

struct AssembleOptions {
    std::string gltf, out;
    std::vector<std::string> parts;
    bool json = false;
    bool allow_mixed = false;  // differing levels or error bounds: warn instead of refusing
};

// The instance table from the glTF file, the ADFs from `vkadf build SCENE.glb --mesh N`: the
// file `vkadf build SCENE.glb --scene` writes, byte for byte, when the parts were built with the
// same options. Only the instances and the meshes' root cubes come from the glTF file, so the
// build options are not needed here: the parts say which they were built with, and must agree
// (check_scene_parts). A level or error bound that differs is refused too, unless asked, since
// such a scene is no longer as fine everywhere as the merged build it stands for.
int run_assemble(const AssembleOptions& o) {
    if (!is_mesh_path(o.gltf)) return fail("assemble takes the scene's .glb or .gltf first, not '" + o.gltf + "'");
    auto planned = plan_gltf_scene(o.gltf, BuildParams{});
    if (!planned) return fail(planned.message());
    const SceneBuildPlan& plan = planned->plan;
    if (o.parts.size() != plan.meshes.size())
        return fail(o.gltf + " has " + std::to_string(plan.meshes.size()) + " meshes to build, but " +
                    std::to_string(o.parts.size()) + " parts were given: give the ADFs of `vkadf build " + o.gltf +
                    " --mesh N` for N = 0.." + std::to_string(plan.meshes.size() - 1) + ", in that order");
    std::vector<Adf> adfs;
    for (const std::string& part : o.parts) {
        auto adf = load_adf(part);
        if (!adf) return fail(adf.message());
        adfs.push_back(std::move(adf.value()));
    }
    // One kind of ADF first (nothing else matters if no scene can hold them), then the root
    // cubes (assemble_scene: the right mesh in the right place), then the build parameters.
    const ScenePartsCheck check = check_scene_parts(plan, adfs);
    const auto refuse = [&](const std::vector<std::string>& problems, const std::string& hint) {
        std::string text = "the parts of " + o.gltf + " were not built alike:";
        for (const std::string& p : problems) text += "\n  " + p;
        return fail(text + hint);
    };
    if (!check.kind_problems.empty()) return refuse(check.kind_problems, "");
    auto scene = assemble_scene(plan, std::move(adfs));
    if (!scene) return fail(scene.message());
    if (!check.parameter_problems.empty() && !o.allow_mixed)
        return refuse(check.parameter_problems, "\n(--allow-mixed joins parts of differing levels or error bounds)");
    for (const std::string& p : check.parameter_problems) std::fprintf(stderr, "warning: %s\n", p.c_str());
    if (Result<void> s = save_scene(scene.value(), o.out); !s) return fail(s.message());
    if (o.json) {
        Json j = scene_json(scene.value());
        j["warnings"] = plan.warnings;
        j["parameter_warnings"] = check.parameter_problems;
        j["max_level"] = {check.merged_level_min, check.merged_level_max};  // one level: both the same
        j["world_error"] = check.world_error;
        j["output"] = o.out;
        std::printf("%s\n", j.dump().c_str());
    } else {
        print_scene_summary(scene.value());
        std::printf("wrote %s\n", o.out.c_str());
    }
    return 0;
}

}  // namespace

Command assemble_command(CLI::App& vkadf) {
    auto o = std::make_shared<AssembleOptions>();
    CLI::App* app = add_command(vkadf, "assemble", "join ADFs built apart into a scene file",
                                "SCENE.glb PART0.adf [PART1.adf ...] -o OUT.adf [--json]",
                                "Joins the ADFs of `vkadf build SCENE.glb --mesh N` (one per mesh, N = 0, 1, ...)\n"
                                "with the instances of SCENE.glb's node hierarchy into a scene file: the same file\n"
                                "as `vkadf build SCENE.glb --scene` with the same build options (docs/scaling.md).");
    app->add_option("SCENE.glb", o->gltf, "the glTF scene the parts were built from")->required();
    app->add_option("parts", o->parts, "the meshes' ADFs, in mesh order")->required();
    app->add_option("-o", o->out, "the scene file to write")->type_name("OUT.adf")->required();
    app->add_flag("--json", o->json, "print what it holds as one JSON object");
    app->add_flag("--allow-mixed", o->allow_mixed,
                  "join parts built with differing --max-level or --max-error (a warning each); parts of "
                  "differing --mode or --gradients are refused always");
    return {app, "the scene (SCENE.glb) and its parts (PART.adf ...)", [o] { return run_assemble(*o); }};
}

}  // namespace vkadf::cli
