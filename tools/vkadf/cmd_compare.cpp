#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "cli.h"
#include "vkadf/image.h"
#include "vkadf/scene.h"

namespace vkadf::cli {

namespace {

// A render is named by its depth EXR, or by a prefix P with P.depth.exr / P.normal.exr.
Result<Frame> load_render(const std::string& depth_path, const std::string& normal_path) {
    auto depth = read_depth_exr(depth_path);
    if (!depth) return depth.error();
    Frame frame = std::move(depth.value());
    if (!normal_path.empty()) {
        auto normal = read_normal_exr(normal_path);
        if (!normal) return normal.error();
        if (normal->width != frame.width || normal->height != frame.height)
            return Error{"'" + normal_path + "' and '" + depth_path + "' differ in size"};
        frame.normal = std::move(normal->normal);
    }
    return frame;
}

struct CompareOptions {
    std::string a, b, normal_a, normal_b, diag_of, heatmap, occlusion, occlusion_ref;
    double diag = 0.0, heatmap_scale = 2e-3, fov = 40.0;
    bool json = false;
};

int run_compare(const CompareOptions& o) {
    double diag = o.diag;
    if (!o.diag_of.empty()) {
        glm::vec3 lo, hi;
        if (is_mesh_path(o.diag_of)) {
            auto mesh = load_gltf(o.diag_of);
            if (!mesh) return fail(mesh.message());
            lo = mesh->bbox_min;
            hi = mesh->bbox_max;
        } else if (is_scene_file(o.diag_of)) {
            auto scene = load_scene(o.diag_of);
            if (!scene) return fail(scene.message());
            lo = scene->bbox_min;
            hi = scene->bbox_max;
        } else {
            auto adf = load_adf(o.diag_of);
            if (!adf) return fail(adf.message());
            lo = adf->bbox_min;
            hi = adf->bbox_max;
        }
        diag = double(glm::length(hi - lo));
    }
    if (!(diag > 0.0)) return fail("--diag must be positive");
    auto a = load_render(o.a, o.normal_a);
    if (!a) return fail(a.message());
    auto b = load_render(o.b, o.normal_b);
    if (!b) return fail(b.message());
    auto c = compare_frames(a.value(), b.value(), diag);
    if (!c) return fail(c.message());
    if (!o.heatmap.empty()) {
        const std::vector<std::uint8_t> rgba = depth_error_heat_map(a.value(), b.value(), diag, o.heatmap_scale);
        if (Result<void> s = write_png(o.heatmap, a->width, a->height, rgba); !s) return fail(s.message());
    }
    // A's occlusion, over A's hits: its continuity and its distance from the reference's.
    std::optional<OcclusionComparison> occlusion;
    if (!o.occlusion.empty()) {
        int width = 0, height = 0;
        auto mine = read_factor_image(o.occlusion, width, height);
        if (!mine) return fail(mine.message());
        std::vector<float> reference;
        if (!o.occlusion_ref.empty()) {
            auto theirs = read_factor_image(o.occlusion_ref, width, height);
            if (!theirs) return fail(theirs.message());
            reference = std::move(theirs.value());
        }
        auto compared = compare_occlusion(a.value(), mine.value(), reference, o.fov);
        if (!compared) return fail(compared.message());
        occlusion = compared.value();
    }
    const FrameComparison& r = c.value();
    if (o.json) {
        Json json{{"hit_miss", r.hit_miss_disagreement},    {"both_hit", r.both_hit},
                  {"depth_median", r.depth_error_median},   {"depth_p99", r.depth_error_p99},
                  {"normal_mean_deg", r.normal_angle_mean}, {"normal_p99_deg", r.normal_angle_p99}};
        if (occlusion) {
            json["occlusion_hit"] = occlusion->hit;
            json["occlusion_mean_difference"] = occlusion->mean_difference;
            json["occlusion_smooth_pairs"] = occlusion->smooth_pairs;
            json["occlusion_jump_fraction"] = occlusion->jump_fraction;
        }
        std::printf("%s\n", json.dump().c_str());
    } else {
        std::printf(
            "hit/miss disagreement %.3g of pixels; |t - t_ref|/diag median %.3g, p99 %.3g; "
            "normal angle mean %.3g deg, p99 %.3g deg (%zu pixels hit in both)\n",
            r.hit_miss_disagreement, r.depth_error_median, r.depth_error_p99, r.normal_angle_mean, r.normal_angle_p99,
            r.both_hit);
        if (occlusion)
            std::printf(
                "occlusion: %.3g%% of %zu depth-continuous neighbour pairs differ by more than 0.1; "
                "mean |occlusion - reference| %.4f over %zu hit pixels\n",
                100.0 * occlusion->jump_fraction, occlusion->smooth_pairs, occlusion->mean_difference, occlusion->hit);
    }
    return 0;
}

}  // namespace

Command compare_command(CLI::App& vkadf) {
    auto o = std::make_shared<CompareOptions>();
    CLI::App* app =
        add_command(vkadf, "compare", "compare two renders (depth/normal EXR) with the metrics of docs/conventions.md",
                    "A.depth.exr B.depth.exr --diag D|--diag-of IN.adf|SCENE.adf|MESH.glb\n"
                    "                     [--normal-a A.exr --normal-b B.exr]\n"
                    "                     [--json] [--heatmap ERR.png [--heatmap-scale S]]\n"
                    "                     [--occlusion A-AO.png [--occlusion-ref B-AO.png] [--fov DEG]]",
                    "Compares render A with reference B (docs/conventions.md): hit/miss disagreement,\n"
                    "median and p99 of |t - t_ref| / diag, mean and p99 normal angle (degrees); with\n"
                    "--occlusion, A's occlusion factors: the fraction of depth-continuous neighbour\n"
                    "pairs that differ by more than 0.1, and the mean difference from --occlusion-ref.");
    app->add_option("A.depth.exr", o->a, "the render's depth")->required();
    app->add_option("B.depth.exr", o->b, "the reference's depth")->required();
    CLI::Option_group* diagonal = app->add_option_group("The diagonal (one of these is required)");
    CLI::Option* diag =
        options::add_parsed(
            *diagonal, "--diag", o->diag,
            [](const std::string& text) { return options::parse_positive(text, "--diag"); }, "the mesh's bbox diagonal")
            ->type_name("D");
    diagonal->add_option("--diag-of", o->diag_of, "take the diagonal from an .adf's, a scene file's or a mesh's bbox")
        ->type_name("FILE")
        ->excludes(diag);
    diagonal->require_option(1, 0);
    app->add_option("--normal-a", o->normal_a, "A's normals")->type_name("A.exr");
    app->add_option("--normal-b", o->normal_b, "B's normals")->type_name("B.exr");
    app->add_option("--heatmap", o->heatmap,
                    "per-pixel |t - t_ref| / diag as a heat map, full scale at S;\n"
                    "hit/miss disagreements are white")
        ->type_name("ERR.png");
    options::add_parsed(
        *app, "--heatmap-scale", o->heatmap_scale,
        [](const std::string& text) { return options::parse_positive(text, "--heatmap-scale"); },
        "the heat map's full scale (default 2e-3)")
        ->type_name("S");
    CLI::Option* occlusion = app->add_option("--occlusion", o->occlusion,
                                             "A's occlusion factors (vkadf render --view ao: PNG, or a 1-channel EXR)")
                                 ->type_name("A-AO.png");
    app->add_option("--occlusion-ref", o->occlusion_ref, "the reference's factors (vkadf-embree-peer --ao)")
        ->type_name("B-AO.png")
        ->needs(occlusion);
    options::add_parsed(
        *app, "--fov", o->fov,
        [](const std::string& text) { return options::parse_number(text, "--fov", 1e-3, 179.0); },
        "A's vertical field of view, which sets a pixel's footprint (default 40, as render's)")
        ->type_name("DEG");
    app->add_flag("--json", o->json, "print the metrics as one JSON object");
    return {app, "two depth EXRs (A and B)", [o] { return run_compare(*o); }};
}

}  // namespace vkadf::cli
