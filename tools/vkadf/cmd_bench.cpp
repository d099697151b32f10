#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>

#include <unistd.h>

#include "bench_host_lighting.h"
#include "bench_replay.h"
#include "cli.h"
#include "scene.h"
#include "util/atomic_file.h"
#include "util/statistics.h"
#include "vkadf/offscreen.h"
#include "vkadf/tracer.h"

namespace vkadf::cli {

namespace {

struct BenchOptions {
    std::vector<std::string> inputs;
    std::string modes = "trilinear,pseudo-tricubic", json;
    std::string corners;  // comma-separated corner paths; empty: the device's choice
    glm::ivec2 size{512, 512};
    int frames = 20, warmup = 3, sweep = 0, batch = 8;
    options::CameraOptions camera;
    TraceOptions trace;
    options::MeshBuild build;
    bool validation = false, effects = false, effects_each = false, no_cull = false, no_clear = false,
         replayable = false, host_lighting = false;
};

int run_bench(const BenchOptions& o) {
    const glm::ivec2 size = o.size;
    const int sweep = o.sweep;
    const double fov = o.camera.fov;

    // A mode's name, with the gradient format where it is not the default.
    auto adf_label = [](const Adf& adf) {
        return std::string(to_string(adf.mode)) + (adf.mode != Mode::trilinear && adf.gradients != Gradients::oct16
                                                       ? std::string("/") + to_string(adf.gradients)
                                                       : "");
    };
    // What to benchmark: (label, ADF) pairs, built or loaded up front.
    struct Input {
        std::string label;
        LoadedAdf loaded;
        bool shadows = false, occlusion = false;
        bool cull = true;
        bool cross_clear = true;
        std::optional<CornerPath> corners = std::nullopt;  // unset: the device's choice
        // A scene file: every instance in one trace (loaded.adf is unused).
        std::shared_ptr<const AdfScene> scene = nullptr;
        std::vector<TraceInstance> instances = {};
    };
    std::vector<Input> inputs;
    for (const std::string& path : o.inputs) {
        if (!is_mesh_path(path) && is_scene_file(path)) {
            auto scene = load_scene(path);
            if (!scene) return fail(scene.message());
            Input input;
            input.label = "scene " + adf_label(scene->adfs.front());
            input.instances = trace_instances(scene.value());
            input.scene = std::make_shared<const AdfScene>(std::move(scene.value()));
            inputs.push_back(std::move(input));
            continue;
        }
        if (!is_mesh_path(path)) {
            auto loaded = load_or_build(path, o.build, false);
            if (!loaded) return fail(loaded.message());
            inputs.push_back({adf_label(loaded->adf), std::move(loaded.value())});
            continue;
        }
        std::stringstream modes(o.modes);
        for (std::string name; std::getline(modes, name, ',');) {
            auto mode = parse_mode(name);
            if (!mode) return fail(mode.message());
            options::MeshBuild with_mode = o.build;
            with_mode.params.mode = mode.value();
            std::fprintf(stderr, "building %s (%s)...\n", path.c_str(), to_string(mode.value()));
            auto loaded = load_or_build(path, with_mode, false);
            if (!loaded) return fail(loaded.message());
            std::fprintf(stderr, "  %zu cells, %.3f MiB, %.2f s\n", loaded->adf.nodes.size(),
                         double(gpu_bytes(loaded->adf)) / (1 << 20), loaded->stats.seconds);
            inputs.push_back({adf_label(loaded->adf), std::move(loaded.value())});
        }
    }

    if (o.effects) {
        const std::size_t plain = inputs.size();
        for (std::size_t i = 0; i < plain; ++i) {
            Input effects = inputs[i];
            effects.label += "+shadows+ao";
            effects.shadows = effects.occlusion = true;
            inputs.push_back(std::move(effects));
        }
    }
    if (o.effects_each) {
        // After the combined effects, so that the first "+shadows" entry stays the one
        // scripts/bench-scenes.sh reads.
        const std::size_t plain = inputs.size();
        for (std::size_t i = 0; i < plain; ++i) {
            if (inputs[i].shadows || inputs[i].occlusion) continue;
            Input shadows = inputs[i], occlusion = inputs[i];
            shadows.label += "+shadows";
            shadows.shadows = true;
            occlusion.label += "+ao";
            occlusion.occlusion = true;
            inputs.push_back(std::move(shadows));
            inputs.push_back(std::move(occlusion));
        }
    }
    if (o.no_cull) {
        const std::size_t culled = inputs.size();
        for (std::size_t i = 0; i < culled; ++i) {
            Input traced = inputs[i];
            traced.label += " no-cull";
            traced.cull = false;
            inputs.push_back(std::move(traced));
        }
    }
    if (o.no_clear) {
        const std::size_t crossing = inputs.size();
        for (std::size_t i = 0; i < crossing; ++i) {
            Input traced = inputs[i];
            traced.label += " no-clear";
            traced.cross_clear = false;
            inputs.push_back(std::move(traced));
        }
    }

    if (!o.corners.empty()) {
        // Each input once per corner path, side by side in one run.
        std::vector<CornerPath> paths;
        std::stringstream list(o.corners);
        for (std::string name; std::getline(list, name, ',');) {
            auto path = parse_corner_path(name);
            if (!path) return fail("--corners: " + path.message());
            paths.push_back(path.value());
        }
        std::vector<Input> each;
        for (const Input& input : inputs)
            for (CornerPath path : paths) {
                Input with_path = input;
                with_path.label += std::string(" ") + to_string(path);
                with_path.corners = path;
                each.push_back(std::move(with_path));
            }
        inputs = std::move(each);
    }

    auto context = make_context(o.validation);
    if (!context) return fail(context.message());
    Context& ctx = *context.value();
    const CornerPath device_corners = preferred_corner_path(ctx);
    auto tracer = Tracer::create(ctx);
    if (!tracer) return fail(tracer.message());
    // Each input as the replay and host-lighting benches take it: its ADFs, instances and bounds.
    std::vector<ReplayInput> replays;
    for (const Input& input : inputs) {
        ReplayInput r;
        r.label = input.label;
        r.adfs = input.scene ? std::span<const Adf>(input.scene->adfs) : std::span<const Adf>(&input.loaded.adf, 1);
        r.instances = input.scene ? input.instances : std::vector<TraceInstance>{TraceInstance{}};
        r.bbox_min = input.scene ? input.scene->bbox_min : input.loaded.adf.bbox_min;
        r.bbox_max = input.scene ? input.scene->bbox_max : input.loaded.adf.bbox_max;
        replays.push_back(std::move(r));
    }
    if (o.replayable) {
        ReplayBench bench{size, o.frames, o.warmup, o.camera.orbit, float(fov), o.trace};
        auto results = bench_replayable(ctx, *tracer.value(), replays, bench);
        if (!results) return fail(results.message());
        if (!o.json.empty()) {
            const std::string text = Json{{"device", ctx.device_name()}, {"replayable", *results}}.dump(2) + "\n";
            if (Result<void> s = write_file_atomically(o.json, std::vector<std::uint8_t>(text.begin(), text.end())); !s)
                return fail(s.message());
        }
        if (ctx.validation_message_count() > 0)
            return fail(std::to_string(ctx.validation_message_count()) + " Vulkan validation messages");
        return 0;
    }

    // Every input is uploaded, with a renderer of its own, before any frame: the timed frames
    // then go round the inputs in turn, so that a slow spell of a shared machine falls on all
    // of them alike instead of on whichever input it came during.
    struct Run {
        GpuAdf gpu;
        std::unique_ptr<OffscreenRenderer> renderer;
        std::vector<double> gpu_ms, wall_ms, record_ms, update_ms, traced_ms, misses_ms;
        double steps_sum = 0.0, cells_sum = 0.0, steps_max = 0.0, hits = 0.0, rays = 0.0, entered_sum = 0.0;
    };
    std::vector<Run> runs(inputs.size());
    auto release = [&] {
        for (Run& run : runs) {
            run.renderer.reset();
            if (run.gpu.upload_id != 0) destroy_gpu_adf(ctx, run.gpu);
        }
    };
    for (std::size_t k = 0; k < inputs.size(); ++k) {
        const CornerPath corners = inputs[k].corners.value_or(device_corners);
        auto gpu = inputs[k].scene ? upload_adfs(ctx, inputs[k].scene->adfs, corners)
                                   : upload_adf(ctx, inputs[k].loaded.adf, corners);
        if (!gpu) {
            release();
            return fail(gpu.message());
        }
        runs[k].gpu = gpu.value();
        auto renderer = OffscreenRenderer::create(ctx, *tracer.value(), std::uint32_t(size.x), std::uint32_t(size.y));
        if (!renderer) {
            release();
            return fail(renderer.message());
        }
        runs[k].renderer = std::move(renderer.value());
    }

    const double pixels = double(size.x) * size.y;
    const int views = sweep > 0 ? sweep : 1;
    const bool progress = isatty(fileno(stderr)) != 0;  // a line redrawn in place: terminals only
    Result<void> status = success();
    for (int v = 0; v < views && status; ++v) {
        std::vector<Camera> cameras;
        std::vector<TraceOptions> options(inputs.size());
        // A scene's instances in one trace; an ADF alone as it always was.
        auto render = [&](std::size_t k, const TraceOptions& option, FrameTiming* timing, bool read_back) {
            Run& run = runs[k];
            if (!inputs[k].scene) return run.renderer->render(run.gpu, cameras[k], option, timing, read_back);
            return run.renderer->render(run.gpu, trace_camera(cameras[k], std::uint32_t(size.x), std::uint32_t(size.y)),
                                        option, inputs[k].instances, timing, read_back);
        };
        for (std::size_t k = 0; k < inputs.size() && status; ++k) {
            const Adf& adf = inputs[k].loaded.adf;
            Orbit orbit = o.camera.orbit;
            if (sweep > 0) orbit.azimuth_degrees += 360.0f * float(v) / float(sweep);
            const glm::vec3 lo = inputs[k].scene ? inputs[k].scene->bbox_min : adf.bbox_min;
            const glm::vec3 hi = inputs[k].scene ? inputs[k].scene->bbox_max : adf.bbox_max;
            cameras.push_back(orbit_camera(orbit, lo, hi, float(fov)));
            TraceOptions& option = options[k];
            option.stats = true;
            option.instance = inputs[k].scene != nullptr;  // the instances each ray entered
            option.max_steps = o.trace.max_steps;
            option.hit_epsilon = o.trace.hit_epsilon;
            option.soft_shadows = inputs[k].shadows;
            option.ambient_occlusion = inputs[k].occlusion;
            option.cull_tiles = inputs[k].cull;
            option.cross_clear_leaves = inputs[k].cross_clear;
            // Statistics from one read-back frame; timings from frames that only render.
            Run& run = runs[k];
            auto frame = render(k, option, nullptr, true);
            if (!frame) {
                status = frame.error();
                break;
            }
            const RayStats stats = ray_stats(frame.value());
            run.steps_sum += stats.steps;
            run.cells_sum += stats.cells;
            run.steps_max = std::max(run.steps_max, double(stats.steps_max));
            run.hits += stats.hits;
            run.entered_sum += stats.instances_entered;
            run.rays += pixels;
            option.stats = false;
            option.instance = false;
            option.depth = false;
            option.normal = false;
        }
        // The warm-up, then the timed frames, in batches of --batch frames per submit, going
        // round the inputs batch by batch.
        for (bool timed : {false, true}) {
            const int total = timed ? o.frames : o.warmup;
            for (int done = 0; done < total && status;) {
                const int n = std::min(o.batch, total - done);
                for (std::size_t k = 0; k < inputs.size(); ++k) {
                    Run& run = runs[k];
                    FrameTiming timings[OffscreenRenderer::kMaxTimedFrames];
                    if (!inputs[k].scene)
                        status = run.renderer->time_frames(run.gpu, cameras[k], options[k],
                                                           std::span(timings, std::size_t(n)));
                    else
                        status = run.renderer->time_frames(
                            run.gpu, trace_camera(cameras[k], std::uint32_t(size.x), std::uint32_t(size.y)), options[k],
                            inputs[k].instances, std::span(timings, std::size_t(n)));
                    if (!status) break;
                    for (int j = 0; j < n && timed; ++j) {
                        run.gpu_ms.push_back(timings[j].gpu_ms);
                        run.wall_ms.push_back(timings[j].wall_ms);
                        run.record_ms.push_back(timings[j].record_ms);
                        run.update_ms.push_back(timings[j].update_ms);
                        run.traced_ms.push_back(timings[j].traced_ms);
                        run.misses_ms.push_back(timings[j].misses_ms);
                    }
                }
                done += n;
            }
        }
        if (progress) std::fprintf(stderr, "\r  timing: view %d/%d", v + 1, views);
    }
    if (progress) std::fprintf(stderr, "\r%30s\r", "");
    std::vector<std::pair<CornerPath, std::uint64_t>> uploaded;  // each run's corner path and bytes
    for (const Run& run : runs) uploaded.push_back({run.gpu.corner_path, run.gpu.corner_bytes()});
    release();
    if (!status) return fail(status.message());

    Json results = Json::array();
    double first_median = 0.0;
    std::printf("%-30s %9s %9s %9s %9s %9s %9s %10s %9s %9s %9s %7s\n", "mode", "cells", "MiB", "median", "p95", "min",
                "wall", "Mrays/s", "steps", "max", "cells/ray", "ratio");
    for (std::size_t k = 0; k < inputs.size(); ++k) {
        const std::string& label = inputs[k].label;
        const LoadedAdf& loaded = inputs[k].loaded;
        const Adf& adf = loaded.adf;
        const Run& run = runs[k];
        const std::vector<double>& gpu_ms = run.gpu_ms;
        const double rays = run.rays;
        const double median = percentile(gpu_ms, 0.5), p95 = percentile(gpu_ms, 0.95);
        if (first_median == 0.0) first_median = median;
        Json j;
        std::size_t cells = 0, bytes = 0;
        if (inputs[k].scene) {
            j = scene_json(*inputs[k].scene);
            j.erase("per_adf");  // `vkadf info --json` has them
            cells = j["cells"];
            bytes = j["bytes"];
        } else {
            j = adf_json(adf);
            cells = adf.nodes.size();
            bytes = gpu_bytes(adf);
        }
        j["mode"] = label;
        j["tile_culling"] = inputs[k].cull;
        j["corners"] = to_string(uploaded[k].first);
        j["corner_bytes"] = uploaded[k].second;
        j["cross_clear_leaves"] = inputs[k].cross_clear;
        j["width"] = size.x;
        j["height"] = size.y;
        j["frames"] = gpu_ms.size();
        j["frames_per_submit"] = o.batch;
        j["views"] = views;
        j["median_ms"] = median;
        j["p95_ms"] = p95;
        j["min_ms"] = percentile(gpu_ms, 0.0);
        j["wall_median_ms"] = percentile(run.wall_ms, 0.5);
        j["wall_p95_ms"] = percentile(run.wall_ms, 0.95);
        j["record_median_ms"] = percentile(run.record_ms, 0.5);
        // The GPU time of record()'s stages: the tile-list update, the traced tiles, the misses.
        j["stages_median_ms"] = {{"tile_list", percentile(run.update_ms, 0.5)},
                                 {"traced", percentile(run.traced_ms, 0.5)},
                                 {"misses", percentile(run.misses_ms, 0.5)}};
        j["mrays_per_s"] = pixels / (median * 1e3);
        j["mean_steps"] = run.steps_sum / rays;
        j["max_steps"] = run.steps_max;
        j["mean_cells"] = run.cells_sum / rays;
        j["hit_fraction"] = run.hits / rays;
        if (inputs[k].scene) j["mean_instances_entered"] = run.entered_sum / rays;
        j["ratio_to_first"] = median / first_median;
        if (loaded.built) {
            j["build_seconds"] = loaded.stats.seconds;
            j["build_peak_memory_mib"] = peak_memory_mib();
        }
        std::printf("%-30s %9zu %9.3f %9.2f %9.2f %9.2f %9.2f %10.2f %9.1f %9.0f %9.1f %7.2f\n", label.c_str(), cells,
                    double(bytes) / (1 << 20), median, p95, percentile(gpu_ms, 0.0), percentile(run.wall_ms, 0.5),
                    pixels / (median * 1e3), run.steps_sum / rays, run.steps_max, run.cells_sum / rays,
                    median / first_median);
        results.push_back(j);
    }
    std::printf("(%dx%d on %s; times in ms from GPU timestamps, %d frames after %d warm-up per view, %d per submit)\n",
                size.x, size.y, ctx.device_name().c_str(), o.frames, o.warmup, o.batch);
    std::printf("corner bytes as uploaded: ");
    for (std::size_t k = 0; k < inputs.size(); ++k)
        std::printf("%s%s %.3f MiB", k ? ", " : "", inputs[k].label.c_str(), double(uploaded[k].second) / (1 << 20));
    std::printf(" (the device's choice: %s)\n", to_string(device_corners));
    Json host_lighting;
    if (o.host_lighting) {
        // Once per input (its plain entry; the variants above change only the tracer).
        std::vector<ReplayInput> plain;
        for (std::size_t k = 0; k < inputs.size(); ++k)
            if (!inputs[k].shadows && !inputs[k].occlusion && inputs[k].cull && inputs[k].cross_clear &&
                !inputs[k].corners)
                plain.push_back(replays[k]);
        auto timed = bench_host_lighting(ctx, plain, {size, o.frames, o.warmup, o.camera.orbit, float(fov)});
        if (!timed) return fail(timed.message());
        host_lighting = std::move(timed.value());
    }
    if (!o.json.empty()) {
        Json out{{"device", ctx.device_name()}, {"device_corners", to_string(device_corners)}, {"modes", results}};
        if (o.host_lighting) out["host_lighting"] = host_lighting;
        const std::string text = out.dump(2) + "\n";
        if (Result<void> s = write_file_atomically(o.json, std::vector<std::uint8_t>(text.begin(), text.end())); !s)
            return fail(s.message());
    }
    if (ctx.validation_message_count() > 0)
        return fail(std::to_string(ctx.validation_message_count()) + " Vulkan validation messages");
    return 0;
}

}  // namespace

Command bench_command(CLI::App& vkadf) {
    auto o = std::make_shared<BenchOptions>();
    CLI::App* app = add_command(
        vkadf, "bench", "frame times of the reconstructions side by side", "IN.adf|MESH.glb [IN2.adf ...] [options]",
        "Renders offscreen and reports, per reconstruction, the median and p95 frame time from\n"
        "GPU timestamps and from the wall clock, Mrays/s, sphere-tracing steps and cells per ray,\n"
        "and the ratio to the first mode, all from one run, whose timed frames go round the\n"
        "inputs in turn. A mesh is built once per mode; .adf files are benchmarked as they are, and\n"
        "a scene file as one entry: all its instances in one trace.");
    app->add_option("inputs", o->inputs, "IN.adf files and meshes (.glb or .gltf)")->required();
    app->add_option("--modes", o->modes, "with a mesh: comma-separated (default " + o->modes + ")")->type_name("LIST");
    options::add_size_option(*app, o->size);
    options::add_integer(*app, "--frames", o->frames, 1, 100000, "timed frames per mode and view (default 20)");
    options::add_integer(*app, "--warmup", o->warmup, 0, 1000, "untimed frames first (default 3)")->type_name("K");
    options::add_integer(*app, "--batch", o->batch, 1, int(OffscreenRenderer::kMaxTimedFrames),
                         "frames recorded per submit (default 8; 1: a submit and a wait per frame)")
        ->type_name("N");
    options::add_camera_options(*app, o->camera);
    options::add_integer(*app, "--orbit-sweep", o->sweep, 1, 360,
                         "N views evenly around the model instead of one camera");
    options::add_trace_options(*app, o->trace);
    app->add_flag("--effects", o->effects, "also time each input with soft shadows and ambient occlusion");
    app->add_flag("--effects-each", o->effects_each,
                  "also time each input with soft shadows alone and with ambient occlusion alone\n"
                  "(where the effects' time goes)");
    app->add_flag("--no-cull", o->no_cull,
                  "also time each input with every tile traced (tile culling off:\n"
                  "the same image, the cost of rays that cannot reach the model)");
    app->add_flag("--no-clear", o->no_clear,
                  "also time each input with its clear leaves sphere-traced (the\n"
                  "same hits; what crossing them whole saves)");
    app->add_flag("--replayable", o->replayable,
                  "time frames recorded once and replayed instead (record_replayable):\n"
                  "write_frame's CPU time and the GPU time of each stage, with the tiles\n"
                  "culled on the CPU (write_frame) and on the GPU (the recorded culling pass)");
    app->add_flag("--host-lighting", o->host_lighting,
                  "also time the host-geometry pass (HostLighting::record, shadows and\n"
                  "occlusion) on a ground plane under each input, at the same size:\n"
                  "median, p95 and min GPU time (JSON: \"host_lighting\")");
    app->add_option("--json", o->json, "also write the results as JSON")->type_name("OUT.json");
    app->add_option("--corners", o->corners,
                    "comma-separated corner paths (hash, image): each input once per path,\n"
                    "in one run (default: the device's choice; image on GPUs, hash on CPU devices)")
        ->type_name("LIST");
    options::add_validation_flag(*app, o->validation, true);
    options::add_build_options(*app, o->build, "Build options, when IN is a mesh (--modes replaces --mode)", false);
    return {app, "an input (IN.adf or MESH.glb)", [o] { return run_bench(*o); }};
}

}  // namespace vkadf::cli
