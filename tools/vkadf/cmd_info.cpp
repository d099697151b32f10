#include <cstdio>
#include <optional>

#include "cli.h"
#include "scene.h"

namespace vkadf::cli {

namespace {

// A glTF file: the meshes `build --scene` makes ADFs of, numbered as --mesh takes them.
int gltf_info(const std::string& path, bool json) {
    auto planned = plan_gltf_scene(path, BuildParams{});
    if (!planned) return fail(planned.message());
    const SceneBuildPlan& plan = planned->plan;
    Json meshes = Json::array();
    for (std::size_t m = 0; m < plan.meshes.size(); ++m) {
        const SceneMeshPlan& e = plan.meshes[m];
        meshes.push_back({{"mesh", m},
                          {"gltf_mesh", e.gltf_mesh},
                          {"name", e.name},
                          {"triangles", e.triangles},
                          {"instances", e.instances},
                          {"world_scale", e.world_scale}});
    }
    if (json) {
        const Json j{
            {"format", "gltf"}, {"adfs", plan.meshes.size()}, {"instances", plan.instances.size()},
            {"meshes", meshes}, {"warnings", plan.warnings},  {"gltf", gltf_report_json(planned->gltf.report)}};
        std::printf("%s\n", j.dump().c_str());
        return 0;
    }
    std::printf("%s: %s\n", path.c_str(), describe(planned->gltf.report).c_str());
    std::printf("as a scene: %zu meshes to build (--mesh 0..%zu), %zu instances\n", plan.meshes.size(),
                plan.meshes.size() - 1, plan.instances.size());
    for (const Json& m : meshes)
        std::printf("  mesh %zu: glTF mesh %d '%s', %zu triangles, %zu instances\n", std::size_t(m["mesh"]),
                    int(m["gltf_mesh"]), std::string(m["name"]).c_str(), std::size_t(m["triangles"]),
                    std::size_t(m["instances"]));
    for (const std::string& w : plan.warnings) std::printf("warning: %s\n", w.c_str());
    return 0;
}

}  // namespace

Command info_command(CLI::App& vkadf) {
    struct InfoOptions {
        std::string input;
        bool json = false;
        std::optional<CornerPath> corners;
    };
    auto o = std::make_shared<InfoOptions>();
    CLI::App* app = add_command(vkadf, "info", "what an .adf or scene file holds", "IN.adf|SCENE.glb [--json]",
                                "Prints what an .adf or scene file holds (validated on load), or the meshes of a\n"
                                "glTF file as `build --scene` numbers them.");
    app->add_option("IN.adf", o->input, "the ADF, scene file or glTF file")->required();
    app->add_flag("--json", o->json, "print it as one JSON object");
    options::add_corners_option(*app, o->corners)
        ->description(
            "also say what the corner samples take on this path (hash, image) and which path this\n"
            "machine's Vulkan device picks by itself (image on GPUs, hash on CPU devices)");
    return {app, "one .adf file", [o] {
                if (is_mesh_path(o->input)) return gltf_info(o->input, o->json);
                if (is_scene_file(o->input)) {
                    auto scene = load_scene(o->input);
                    if (!scene) return fail(scene.message());
                    if (o->json)
                        std::printf("%s\n", scene_json(scene.value()).dump().c_str());
                    else
                        print_scene_summary(scene.value());
                    return 0;
                }
                auto adf = load_adf(o->input);
                if (!adf) return fail(adf.message());
                Json corners;
                if (o->corners) {
                    // The device's choice needs the device: only asked for with --corners.
                    auto context = make_context(false);
                    if (!context) return fail(context.message());
                    const GpuFootprint hash = gpu_footprint(adf.value());
                    const std::size_t bytes = *o->corners == CornerPath::image ? corner_image_bytes(adf.value())
                                                                               : hash.hash_bytes + hash.corner_bytes;
                    corners = {{"corners", to_string(*o->corners)},
                               {"corner_bytes", bytes},
                               {"device", context.value()->device_name()},
                               {"device_corners", to_string(preferred_corner_path(*context.value()))}};
                }
                if (o->json) {
                    Json j = adf_json(adf.value());
                    if (o->corners) j.update(corners);
                    std::printf("%s\n", j.dump().c_str());
                } else {
                    print_adf_summary(adf.value());
                    if (o->corners)
                        std::printf("corners on the %s path: %.3f MiB; %s picks the %s path\n",
                                    std::string(corners["corners"]).c_str(),
                                    double(std::size_t(corners["corner_bytes"])) / (1 << 20),
                                    std::string(corners["device"]).c_str(),
                                    std::string(corners["device_corners"]).c_str());
                }
                return 0;
            }};
}

}  // namespace vkadf::cli
