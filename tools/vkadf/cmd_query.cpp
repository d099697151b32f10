#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>

#include "cli.h"
#include "common/options.h"
#include "gpu/frame_plan.h"
#include "scene.h"
#include "util/atomic_file.h"
#include "util/parallel.h"
#include "util/statistics.h"
#include "vkadf/query.h"
#include "vkadf/scene.h"

namespace vkadf::cli {

namespace {

struct Samples {
    std::vector<glm::vec3> points;
    std::vector<float> distances;
};

Result<Samples> read_samples(const std::string& path) {
    std::ifstream file(path, std::ios::binary | std::ios::ate);
    if (!file) return Error{"cannot open '" + path + "'"};
    const std::uint64_t size = std::uint64_t(file.tellg());
    file.seekg(0);
    std::uint64_t count = 0;
    if (size < 8 || !file.read(reinterpret_cast<char*>(&count), 8))
        return Error{"'" + path + "' is not a samples file: too short for its count"};
    if (count > (size - 8) / 16 || 8 + count * 16 != size)
        return Error{"'" + path + "' declares " + std::to_string(count) + " points but holds " +
                     std::to_string((size - 8) / 16) + " (expected uint64 count, then x, y, z, d float32 each)"};
    std::vector<float> raw(count * 4);
    if (!file.read(reinterpret_cast<char*>(raw.data()), std::streamsize(count * 16)))
        return Error{"cannot read '" + path + "'"};
    Samples s;
    s.points.resize(count);
    s.distances.resize(count);
    for (std::uint64_t i = 0; i < count; ++i) {
        s.points[i] = glm::vec3(raw[4 * i], raw[4 * i + 1], raw[4 * i + 2]);
        s.distances[i] = raw[4 * i + 3];
        if (!std::isfinite(raw[4 * i]) || !std::isfinite(raw[4 * i + 1]) || !std::isfinite(raw[4 * i + 2]) ||
            !std::isfinite(raw[4 * i + 3]))
            return Error{"'" + path + "': point " + std::to_string(i) + " is not finite"};
    }
    return s;
}

Json error_stats(std::vector<double> errors) {
    if (errors.empty()) return {{"count", 0}};
    double sum2 = 0.0;
    for (double e : errors) sum2 += e * e;
    std::sort(errors.begin(), errors.end());
    const std::size_t p99 = std::min(errors.size() - 1, std::size_t(std::ceil(0.99 * double(errors.size()))) - 1);
    return {{"count", errors.size()},
            {"max", errors.back()},
            {"rms", std::sqrt(sum2 / double(errors.size()))},
            {"p99", errors[p99]}};
}

struct QueryOptions {
    std::string input, points, out;
    bool json = false, gpu = false, check = false, validation = false;
    std::optional<CornerPath> corners;  // with --gpu; unset: the device's choice
    int rounds = 1;                     // with --gpu: timed queries (and references, with --check)
};

// The scene's distance at world points: the minimum over its instances (the union of their
// solids), each instance's distance its ADF's, scaled to world units. That needs similarity
// transforms (mirrors allowed); any other transform is refused. A point outside an instance's
// root cube is clamped to the cube and the distance from there added (an upper bound of that
// instance's distance, so the nearest instance still decides the minimum), and an instance whose
// bounds are farther than the best distance so far is skipped.
struct SceneQuery {
    std::vector<float> values;
    double root = 0.0, promised = 0.0, band = 0.0;  // the coarsest instance's, in world units
};

// Errors against exact distances need world distances: a scene of similarities only (the GPU
// query's lower bound for the other maps is no distance to compare).
Result<void> only_similarities(const AdfScene& scene) {
    for (std::size_t k = 0; k < scene.instances.size(); ++k) {
        const SceneInstance& instance = scene.instances[k];
        if (!is_similarity_with_mirror(instance.transform))
            return Error{"instance " + std::to_string(k) + (instance.name.empty() ? "" : " ('" + instance.name + "')") +
                             " is not a similarity (it scales non-uniformly or shears), so its ADF's distances are "
                             "not world distances times one factor: query the merged build (`vkadf build` without "
                             "--scene) instead",
                         ErrorKind::unsupported};
    }
    return success();
}

double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The GPU query of every point (vkadf/query.h), timed after a warm-up batch; with `check`, the
// C++ reference too, timed on all cores, and how far the GPU is from it. With several rounds the
// two alternate, so that both see the same spells of a shared machine; the medians are reported.
struct GpuRun {
    std::vector<float> values;
    Json json;
};

Result<GpuRun> query_on_gpu(const QueryOptions& o, const AdfScene& scene, const std::vector<glm::vec3>& points) {
    auto made = make_context(o.validation);
    if (!made) return made.error();
    Context& context = *made.value();
    auto uploaded = upload_adfs(context, scene.adfs, o.corners.value_or(preferred_corner_path(context)));
    if (!uploaded) return uploaded.error();
    GpuAdf gpu_adf = uploaded.value();
    const std::vector<TraceInstance> instances = trace_instances(scene);
    GpuRun run;
    std::vector<glm::vec4> results, reference;
    std::vector<std::uint32_t> nearest;
    std::vector<double> gpu_seconds, reference_seconds, speedups;
    {
        auto query = Query::create(context);  // bind() compiles the two pipelines query_points uses
        if (!query) {
            destroy_gpu_adf(context, gpu_adf);
            return query.error();
        }
        auto give_up = [&](const Error& e) -> Result<GpuRun> {
            query.value().reset();
            destroy_gpu_adf(context, gpu_adf);
            return e;
        };
        const std::size_t warm = std::min<std::size_t>(points.size(), 4096);
        auto warmed = query_points(context, *query.value(), gpu_adf, instances, std::span(points).first(warm));
        if (!warmed) return give_up(warmed.error());
        for (int round = 0; round < o.rounds; ++round) {
            auto start = std::chrono::steady_clock::now();
            auto queried = query_points(context, *query.value(), gpu_adf, instances, points);
            gpu_seconds.push_back(seconds_since(start));
            if (!queried) return give_up(queried.error());
            results = std::move(queried.value());
            if (!o.check) continue;
            start = std::chrono::steady_clock::now();
            auto referenced = query_reference(scene.adfs, instances, points, &nearest);
            reference_seconds.push_back(seconds_since(start));
            if (!referenced) return give_up(referenced.error());
            reference = std::move(referenced.value());
            speedups.push_back(reference_seconds.back() / std::max(gpu_seconds.back(), 1e-9));
        }
    }
    destroy_gpu_adf(context, gpu_adf);
    if (context.validation_message_count() > 0)
        return Error{std::to_string(context.validation_message_count()) + " Vulkan validation messages (see above)",
                     ErrorKind::internal};
    run.values.resize(results.size());
    for (std::size_t i = 0; i < results.size(); ++i) run.values[i] = results[i].x;
    const double seconds = percentile(gpu_seconds, 0.5);
    run.json = {{"device", context.device_name()},
                {"corners", to_string(gpu_adf.corner_path)},
                {"rounds", o.rounds},
                {"seconds", seconds},
                {"round_seconds", gpu_seconds},
                {"points_per_second", double(points.size()) / std::max(seconds, 1e-9)}};
    if (!o.check) return run;
    // Each point's error in finest cells of its nearest instance, in world units (by the least
    // stretch of its map).
    std::vector<double> cells;
    for (const TraceInstance& instance : instances) {
        const Adf& adf = scene.adfs[instance.adf];
        cells.push_back(double(least_world_per_root(instance.transform, adf.root_min, adf.root_size)) /
                        double(1u << adf.max_level));
    }
    // Near the surface (within 2 finest cells) apart: far from it a float distance itself rounds
    // by more than 1e-5 of a cell.
    double worst = 0.0, worst_near = 0.0, worst_gradient = 0.0;
    std::size_t near = 0, over = 0;
    for (std::size_t i = 0; i < results.size(); ++i) {
        const glm::vec4 r = reference[i], g = results[i];
        if (nearest[i] == kNoInstance) continue;
        const double cell = cells[nearest[i]], e = std::fabs(double(g.x) - double(r.x)) / cell;
        worst = std::max(worst, e);
        if (std::fabs(r.x) <= 2.0 * cell) {
            ++near;
            worst_near = std::max(worst_near, e);
            over += e > 1e-5;
        }
        worst_gradient = std::max(worst_gradient, double(glm::length(glm::vec3(g.y - r.y, g.z - r.z, g.w - r.w))));
    }
    const double reference_median = percentile(reference_seconds, 0.5);
    run.json["check"] = {{"reference_threads", hardware_threads()},
                         {"reference_seconds", reference_median},
                         {"reference_round_seconds", reference_seconds},
                         {"reference_points_per_second", double(points.size()) / std::max(reference_median, 1e-9)},
                         // Each round's reference time over its GPU time, the median of them.
                         {"speedup", percentile(speedups, 0.5)},
                         {"speedup_min", *std::min_element(speedups.begin(), speedups.end())},
                         {"speedup_max", *std::max_element(speedups.begin(), speedups.end())},
                         {"max_error_cells", worst},
                         {"near_surface_points", near},
                         {"near_surface_max_error_cells", worst_near},
                         {"near_surface_points_over_1e-5_cells", over},
                         {"max_gradient_error", worst_gradient}};
    return run;
}

Result<SceneQuery> query_scene(const AdfScene& scene, const std::vector<glm::vec3>& points) {
    struct Placed {
        const Adf* adf;
        glm::dmat4 to_local;
        double scale;
        glm::dvec3 lo, hi;  // world bounds of its bbox
    };
    std::vector<Placed> placed;
    SceneQuery out;
    if (Result<void> s = only_similarities(scene); !s) return s.error();
    for (std::size_t k = 0; k < scene.instances.size(); ++k) {
        const SceneInstance& instance = scene.instances[k];
        double scale = 1.0;
        is_similarity_with_mirror(instance.transform, &scale);
        const Adf& adf = scene.adfs[instance.adf];
        AdfScene one;
        one.adfs.push_back(Adf{});
        one.adfs[0].bbox_min = adf.bbox_min;
        one.adfs[0].bbox_max = adf.bbox_max;
        one.instances.push_back(instance);
        one.instances[0].adf = 0;
        glm::vec3 lo, hi;
        scene_bounds(one, lo, hi);
        placed.push_back({&adf, glm::inverse(instance.transform), scale, glm::dvec3(lo), glm::dvec3(hi)});
        out.root = std::max(out.root, scale * adf.root_size);
        out.promised = std::max(out.promised, scale * adf.max_error * adf.root_size);
        out.band = std::max(out.band, 2.0 * scale * adf.root_size / double(1u << adf.max_level));
    }
    out.values.resize(points.size());
    parallel_for(points.size(), 1024, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
            const glm::dvec3 p(points[i]);
            double best = std::numeric_limits<double>::infinity();
            for (const Placed& instance : placed) {
                const double to_box =
                    glm::length(glm::max(glm::dvec3(0.0), glm::max(instance.lo - p, p - instance.hi)));
                if (to_box > 0.0 && to_box >= best) continue;
                const glm::dvec3 q(instance.to_local * glm::dvec4(p, 1.0));
                const Adf& adf = *instance.adf;
                const glm::dvec3 c = glm::clamp(q, adf.root_min, adf.root_min + glm::dvec3(adf.root_size));
                const double d = double(sample(adf, glm::vec3(c))) + glm::length(q - c);
                best = std::min(best, instance.scale * d);
            }
            out.values[i] = float(best);
        }
    });
    return out;
}

int run_query(const QueryOptions& o) {
    if (o.check && !o.gpu) return fail("--check compares the GPU query with the C++ reference: it needs --gpu");
    if (o.corners && !o.gpu) return fail("--corners chooses how the GPU holds the corners: it needs --gpu");
    if (o.rounds != 1 && !o.gpu) return fail("--rounds times the GPU query: it needs --gpu");
    auto samples = read_samples(o.points);
    const bool scene_file = is_scene_file(o.input);
    double root = 0.0, promised = 0.0, relative = 0.0, band = 0.0;
    std::vector<float> values;
    Json j;
    if (o.gpu) {
        // A plain .adf is a scene of it placed once (load_scene): one code path for both.
        auto scene = load_scene(o.input);
        if (!scene) return fail(scene.message());
        if (!samples) return fail(samples.message());
        if (Result<void> s = only_similarities(scene.value()); !s) return fail(s.message());
        auto run = query_on_gpu(o, scene.value(), samples->points);
        if (!run) return fail(run.message());
        values = std::move(run->values);
        for (const SceneInstance& instance : scene->instances) {
            const Adf& adf = scene->adfs[instance.adf];
            double scale = 1.0;
            is_similarity_with_mirror(instance.transform, &scale);
            root = std::max(root, scale * adf.root_size);
            promised = std::max(promised, scale * adf.max_error * adf.root_size);
            band = std::max(band, 2.0 * scale * adf.root_size / double(1u << adf.max_level));
        }
        relative = promised / root;
        j["points"] = values.size();
        if (scene_file) {
            j["instances"] = scene->instances.size();
            j["adfs"] = scene->adfs.size();
        }
        j["path"] = "gpu";
        j["gpu"] = run->json;
    } else if (scene_file) {
        auto scene = load_scene(o.input);
        if (!scene) return fail(scene.message());
        if (!samples) return fail(samples.message());
        const auto start = std::chrono::steady_clock::now();
        auto queried = query_scene(scene.value(), samples->points);
        if (!queried) return fail(queried.message());
        const double seconds = seconds_since(start);
        values = std::move(queried->values);
        root = queried->root;
        promised = queried->promised;
        relative = promised / root;
        band = queried->band;
        j["points"] = values.size();
        j["instances"] = scene->instances.size();
        j["adfs"] = scene->adfs.size();
        j["path"] = "cpu";
        j["cpu"] = {{"threads", hardware_threads()},
                    {"seconds", seconds},
                    {"points_per_second", double(values.size()) / std::max(seconds, 1e-9)}};
    } else {
        auto adf = load_adf(o.input);
        if (!adf) return fail(adf.message());
        if (!samples) return fail(samples.message());
        values.resize(samples->points.size());
        const auto start = std::chrono::steady_clock::now();
        parallel_for(values.size(), 1024, [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) values[i] = sample(adf.value(), samples->points[i]);
        });
        const double seconds = seconds_since(start);
        root = adf->root_size;
        promised = adf->max_error * root;
        relative = adf->max_error;
        band = 2.0 * root / double(1u << adf->max_level);
        j["points"] = values.size();
        j["path"] = "cpu";
        j["cpu"] = {{"threads", hardware_threads()},
                    {"seconds", seconds},
                    {"points_per_second", double(values.size()) / std::max(seconds, 1e-9)}};
    }
    const std::size_t n = values.size();
    std::vector<double> all, near;
    for (std::size_t i = 0; i < n; ++i) {
        const double e = std::fabs(double(values[i]) - double(samples->distances[i]));
        all.push_back(e);
        if (std::fabs(samples->distances[i]) <= band) near.push_back(e);
    }
    j["root_size"] = root;
    j["max_error_promised"] = promised;
    j["all"] = error_stats(all);
    j["near_surface"] = error_stats(near);
    j["near_surface_band"] = band;
    if (!o.out.empty()) {
        std::vector<std::uint8_t> bytes(n * 4);
        std::memcpy(bytes.data(), values.data(), n * 4);
        if (Result<void> s = write_file_atomically(o.out, bytes); !s) return fail(s.message());
    }
    if (o.json) {
        std::printf("%s\n", j.dump().c_str());
        return 0;
    }
    std::printf("%zu points; promised max error %.4g (world), %.3g of the root side\n", n, promised, relative);
    const Json& timing = j[j["path"] == "gpu" ? "gpu" : "cpu"];
    const std::string medians = o.rounds > 1 ? ", medians of " + std::to_string(o.rounds) + " rounds" : "";
    std::printf("%s query: %.4g points/s (%.3f s%s)\n", j["path"] == "gpu" ? "GPU" : "C++",
                double(timing["points_per_second"]), double(timing["seconds"]), medians.c_str());
    if (timing.contains("check")) {
        const Json& c = timing["check"];
        char spread[64] = "";
        if (o.rounds > 1)
            std::snprintf(spread, sizeof spread, " (rounds %.3g-%.3gx)", double(c["speedup_min"]),
                          double(c["speedup_max"]));
        std::printf(
            "C++ reference on %u threads: %.4g points/s; GPU %.3gx%s; max |GPU - C++| %.3g of the finest cell "
            "near the surface (%zu of %zu points over 1e-5), %.3g anywhere; gradient %.3g\n",
            unsigned(c["reference_threads"]), double(c["reference_points_per_second"]), double(c["speedup"]), spread,
            double(c["near_surface_max_error_cells"]), std::size_t(c["near_surface_points_over_1e-5_cells"]),
            std::size_t(c["near_surface_points"]), double(c["max_error_cells"]), double(c["max_gradient_error"]));
    }
    for (const char* part : {"all", "near_surface"}) {
        const Json& s = j[part];
        if (s["count"] == 0) continue;
        std::printf("%-13s %8zu points: max %.4g (%.3g x promised), RMS %.4g, p99 %.4g\n", part,
                    std::size_t(s["count"]), double(s["max"]), double(s["max"]) / promised, double(s["rms"]),
                    double(s["p99"]));
    }
    return 0;
}

}  // namespace

Command query_command(CLI::App& vkadf) {
    auto o = std::make_shared<QueryOptions>();
    CLI::App* app = add_command(vkadf, "query", "reconstruction error against exact distances",
                                "IN.adf|SCENE.adf --points P.samples.bin [--gpu [--check]] [--json] [--out D.bin]",
                                "Evaluates the ADF (C++ reference reconstruction) at the points of a samples file\n"
                                "(uint64 count, then x, y, z, d float32; docs/conventions.md) and prints the error\n"
                                "against the file's exact distances: max, RMS, 99th percentile, over all points and\n"
                                "over points within 2 finest cells of the surface. Errors are in world units and,\n"
                                "relative to the root side, comparable with --max-error. A scene file's distance is\n"
                                "the minimum over its instances (similarity transforms only). --gpu queries on the\n"
                                "GPU (the same output; --json reports which path ran and its points per second).");
    app->add_option("IN.adf", o->input, "the ADF")->required();
    app->add_option("--points", o->points, "the samples file")->type_name("P.samples.bin")->required();
    app->add_option("--out", o->out, "also write the N reconstructed distances (float32, file order)")
        ->type_name("D.bin");
    app->add_flag("--json", o->json, "print the errors as one JSON object");
    app->add_flag("--gpu", o->gpu, "query on the GPU (vkadf/query.h) instead of the C++ reference");
    app->add_flag("--check", o->check,
                  "with --gpu: also run the C++ reference on all cores; report its throughput and the GPU's "
                  "largest difference from it");
    options::add_corners_option(*app, o->corners);
    app->add_option("--rounds", o->rounds,
                    "with --gpu: time the query N times (with --check, each followed by the C++ reference) and "
                    "report the medians (default 1)")
        ->type_name("N")
        ->check(CLI::Range(1, 100));
    options::add_validation_flag(*app, o->validation, true);
    return {app, "one .adf file", [o] { return run_query(*o); }};
}

}  // namespace vkadf::cli
