#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <optional>

#include "cli.h"
#include "scene.h"
#include "vkadf/exact_render.h"
#include "vkadf/offscreen.h"
#include "vkadf/tracer.h"

namespace vkadf::cli {

namespace {

Result<View> parse_view(const std::string& text) {
    if (text == "shaded") return View::shaded;
    if (text == "normals") return View::normals;
    if (text == "level") return View::level_heatmap;
    if (text == "steps") return View::steps_heatmap;
    if (text == "ao" || text == "occlusion") return View::occlusion;
    if (text == "shadow") return View::shadow;
    return Error{"unknown view '" + text + "': use shaded, normals, level, steps, ao or shadow"};
}

struct RenderOptions {
    std::string input, out, depth, normal;
    options::CameraOptions camera;
    glm::ivec2 size{512, 512};
    TraceOptions trace;
    options::MeshBuild build;
    bool exact = false, validation = false, json = false, quiet = false;
    std::optional<CornerPath> corners;  // unset: the device's choice
};

Result<void> write_outputs(const RenderOptions& o, const Frame& frame) {
    if (Result<void> s = write_png(o.out, frame.width, frame.height, frame.colour); !s) return s;
    if (!o.depth.empty())
        if (Result<void> s = write_depth_exr(o.depth, frame); !s) return s;
    if (!o.normal.empty())
        if (Result<void> s = write_normal_exr(o.normal, frame); !s) return s;
    return success();
}

// One warm-up frame (lavapipe compiles lazily), then the median of 5 timed frames; the images of
// the last are written. `description` starts the JSON (adf_json or scene_json).
int timed_render(const RenderOptions& o, Context& ctx, const Json& description,
                 const std::function<Result<Frame>(FrameTiming*, bool)>& render) {
    const glm::ivec2 size = o.size;
    const bool json = o.json;
    int status = 0;
    std::vector<double> gpu_ms, wall_ms;
    Result<Frame> frame = Error{"not rendered"};
    for (int i = 0; i < 6 && (i == 0 || frame); ++i) {
        FrameTiming timing;
        frame = render(&timing, i == 5);
        if (i > 0) {
            gpu_ms.push_back(timing.gpu_ms);
            wall_ms.push_back(timing.wall_ms);
        }
    }
    if (!frame) {
        status = fail(frame.message());
    } else {
        std::sort(gpu_ms.begin(), gpu_ms.end());
        std::sort(wall_ms.begin(), wall_ms.end());
        const double median = gpu_ms[gpu_ms.size() / 2];
        const RayStats stats = ray_stats(frame.value());
        const double pixels = double(size.x) * size.y;
        if (Result<void> s = write_outputs(o, frame.value()); !s) status = fail(s.message());
        if (json) {
            Json j = description;
            j["device"] = ctx.device_name();
            j["width"] = size.x;
            j["height"] = size.y;
            j["gpu_ms"] = median;
            j["wall_ms"] = wall_ms[wall_ms.size() / 2];
            j["mrays_per_s"] = pixels / (median * 1e3);
            j["mean_steps"] = stats.steps / pixels;
            j["mean_cells"] = stats.cells / pixels;
            j["hit_fraction"] = stats.hits / pixels;
            j["hit_mean_steps"] = stats.hits > 0.0 ? stats.hit_steps / stats.hits : 0.0;
            j["hit_mean_cells"] = stats.hits > 0.0 ? stats.hit_cells / stats.hits : 0.0;
            j["steps_p99"] = stats.steps_p99;
            j["steps_p999"] = stats.steps_p999;
            j["steps_max"] = stats.steps_max;
            std::printf("%s\n", j.dump().c_str());
        } else if (status == 0) {
            std::printf(
                "frame time %.2f ms (GPU timestamps, median of %zu; wall %.2f ms) for %dx%d on %s: "
                "%.1f Mrays/s, %.1f steps per ray, %.1f%% of pixels hit\n",
                median, gpu_ms.size(), wall_ms[wall_ms.size() / 2], size.x, size.y, ctx.device_name().c_str(),
                pixels / (median * 1e3), stats.steps / pixels, 100.0 * stats.hits / pixels);
            std::printf("wrote %s\n", o.out.c_str());
        }
    }
    return status;
}

// A scene file: every instance in one trace, the camera framing the scene's bounds.
int run_scene_render(const RenderOptions& o, const TraceOptions& options) {
    auto scene = load_scene(o.input);
    if (!scene) return fail(scene.message());
    auto context = make_context(o.validation);
    if (!context) return fail(context.message());
    Context& ctx = *context.value();
    auto gpu = upload_adfs(ctx, scene->adfs, o.corners.value_or(preferred_corner_path(ctx)));
    if (!gpu) return fail(gpu.message());
    GpuAdf gpu_adf = gpu.value();
    const std::vector<TraceInstance> instances = trace_instances(scene.value());
    int status = 0;
    {
        auto tracer = Tracer::create(ctx);
        if (!tracer) {
            destroy_gpu_adf(ctx, gpu_adf);
            return fail(tracer.message());
        }
        auto renderer =
            OffscreenRenderer::create(ctx, *tracer.value(), std::uint32_t(o.size.x), std::uint32_t(o.size.y));
        if (!renderer) {
            destroy_gpu_adf(ctx, gpu_adf);
            return fail(renderer.message());
        }
        const Camera camera = orbit_camera(o.camera.orbit, scene->bbox_min, scene->bbox_max, float(o.camera.fov));
        const TraceCamera trace = trace_camera(camera, std::uint32_t(o.size.x), std::uint32_t(o.size.y));
        Json description = scene_json(scene.value());
        description.erase("per_adf");  // `vkadf info --json` has them
        description["corners"] = to_string(gpu_adf.corner_path);
        description["corner_bytes"] = gpu_adf.corner_bytes();
        status = timed_render(o, ctx, description, [&](FrameTiming* timing, bool read_back) {
            return renderer.value()->render(gpu_adf, trace, options, instances, timing, read_back);
        });
    }
    destroy_gpu_adf(ctx, gpu_adf);
    if (ctx.validation_message_count() > 0)
        status = fail(std::to_string(ctx.validation_message_count()) + " Vulkan validation messages (see above)");
    return status;
}

int run_render(const RenderOptions& o) {
    const std::string& input = o.input;
    const Orbit& orbit = o.camera.orbit;
    const double fov = o.camera.fov;
    const glm::ivec2 size = o.size;
    TraceOptions options = o.trace;
    if (Result<void> s = validate(options); !s) return fail(s.message());
    options.stats = true;
    const bool json = o.json;

    if (o.exact) {
        if (!is_mesh_path(input)) return fail("--exact ray-casts a mesh: give a .glb or .gltf, not '" + input + "'");
        auto mesh = load_gltf(input);
        if (!mesh) return fail(mesh.message());
        auto caster = ExactRayCaster::create(mesh.value());
        if (!caster) return fail(caster.message());
        const Camera camera = orbit_camera(orbit, mesh->bbox_min, mesh->bbox_max, float(fov));
        const auto start = std::chrono::steady_clock::now();
        auto frame = render_exact(*caster.value(), camera, size.x, size.y);
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
        if (!frame) return fail(frame.message());
        if (Result<void> s = write_outputs(o, frame.value()); !s) return fail(s.message());
        if (json)
            std::printf(
                "%s\n",
                Json{{"renderer", "exact"}, {"width", size.x}, {"height", size.y}, {"cpu_ms", ms}}.dump().c_str());
        else
            std::printf("exact ray casting: %dx%d in %.1f ms (CPU, all threads); wrote %s\n", size.x, size.y, ms,
                        o.out.c_str());
        return 0;
    }

    if (!is_mesh_path(input) && is_scene_file(input)) return run_scene_render(o, options);
    auto loaded = load_or_build(input, o.build, !o.quiet && !json);
    if (!loaded) return fail(loaded.message());
    const Adf& adf = loaded->adf;
    if (loaded->built && !json) print_build_stats(loaded->stats, adf);
    auto context = make_context(o.validation);
    if (!context) return fail(context.message());
    Context& ctx = *context.value();
    auto gpu = upload_adf(ctx, adf, o.corners.value_or(preferred_corner_path(ctx)));
    if (!gpu) return fail(gpu.message());
    GpuAdf gpu_adf = gpu.value();
    int status = 0;
    {
        auto tracer = Tracer::create(ctx);
        if (!tracer) {
            destroy_gpu_adf(ctx, gpu_adf);
            return fail(tracer.message());
        }
        auto renderer = OffscreenRenderer::create(ctx, *tracer.value(), std::uint32_t(size.x), std::uint32_t(size.y));
        if (!renderer) {
            destroy_gpu_adf(ctx, gpu_adf);
            return fail(renderer.message());
        }
        const Camera camera = orbit_camera(orbit, adf.bbox_min, adf.bbox_max, float(fov));
        Json description = adf_json(adf);
        description["corners"] = to_string(gpu_adf.corner_path);
        description["corner_bytes"] = gpu_adf.corner_bytes();
        status = timed_render(o, ctx, description, [&](FrameTiming* timing, bool read_back) {
            return renderer.value()->render(gpu_adf, camera, options, timing, read_back);
        });
    }
    destroy_gpu_adf(ctx, gpu_adf);
    if (ctx.validation_message_count() > 0)
        status = fail(std::to_string(ctx.validation_message_count()) + " Vulkan validation messages (see above)");
    return status;
}

}  // namespace

Command render_command(CLI::App& vkadf) {
    auto o = std::make_shared<RenderOptions>();
    CLI::App* app = add_command(vkadf, "render", "sphere-trace it on the GPU (or --exact: ray-cast the mesh)",
                                "IN.adf|MESH.glb -o OUT.png [options]",
                                "Sphere-traces an ADF with the Vulkan compute tracer (a mesh is built first), or with\n"
                                "--exact ray-casts the mesh itself: the reference every ADF image is judged against.\n"
                                "Rays, depth and normals follow docs/conventions.md.");
    app->add_option("input", o->input, "IN.adf, or MESH.glb (.glb or .gltf)")->required();
    app->add_option("-o", o->out, "shaded colour image")->type_name("OUT.png")->required();
    options::add_depth_normal_outputs(*app, o->depth, o->normal);
    options::add_camera_options(*app, o->camera);
    options::add_size_option(*app, o->size);
    // What only the ADF tracer reads: --exact ray-casts the mesh itself, without them.
    CLI::Option* exact = app->add_flag("--exact", o->exact,
                                       "exact ray casting of the mesh (needs a mesh; not with the\n"
                                       "ADF tracer's options below or the build options)");
    std::vector<CLI::Option*> adf_only = {
        options::add_parsed(*app, "--view", o->trace.view, parse_view,
                            "shaded (default), normals, level (octree level heat "
                            "map),\nsteps (sphere-tracing steps heat map), ao, shadow (the\n"
                            "occlusion and shadow factors as grey, 1 = open / lit)")
            ->type_name("V")};
    for (CLI::Option* option : options::add_trace_options(*app, o->trace)) adf_only.push_back(option);
    adf_only.push_back(
        app->add_flag("--shadows", o->trace.soft_shadows, "soft shadows of the key light, traced through the ADF"));
    adf_only.push_back(app->add_flag("--ao", o->trace.ambient_occlusion, "ambient occlusion from the ADF's distances"));
    adf_only.push_back(options::add_corners_option(*app, o->corners));
    options::add_validation_flag(*app, o->validation, true);
    app->add_flag("--json", o->json, "print timings and statistics as JSON");
    app->add_flag("--quiet", o->quiet, "no build progress");
    for (CLI::Option* option : options::add_build_options(*app, o->build, "Build options, when IN is a mesh"))
        adf_only.push_back(option);
    for (CLI::Option* option : adf_only) exact->excludes(option);
    return {app, "one input (IN.adf or MESH.glb)", [o] { return run_render(*o); }};
}

}  // namespace vkadf::cli
