// Sections 7 and 8: frame time of the schemes on the bunny from one run, and the OpenVDB peer
// side by side with the pseudo-tricubic ADF.
#include <cstdio>
#include <filesystem>
#include <map>

#include "report.h"
#include "util/atomic_file.h"
#include "vkadf/exact_render.h"
#include "vkadf/mesh.h"

namespace vkadf::reproduce {

struct MeshRuns;
// Defined in meshes.cpp; only the bunny ADFs are needed here.
const std::map<std::string, Adf>& bunny_adfs(const MeshRuns& runs);

namespace {

struct Timed {
    std::string mode;
    const Adf* adf = nullptr;
    GpuAdf gpu;
    std::vector<double> ms;
};

std::string shell_quote(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

}  // namespace

Result<BunnyScores> section_frame_time(Setup& setup, const MeshRuns& runs) {
    Report& report = setup.report;
    const int size = setup.quick ? 128 : 512;
    const int warmup = setup.quick ? 1 : 3, frames = setup.quick ? 5 : 12;
    progress(fmt("Frame time: bunny level 8 at %dx%d", size, size));
    auto mesh = load_gltf(setup.shared_dir + "/meshes/bunny.glb");
    if (!mesh) return mesh.error();
    auto caster = ExactRayCaster::create(mesh.value());
    if (!caster) return caster.error();
    const Camera camera = orbit_camera(Orbit{30.0f, 20.0f, 1.6f}, mesh->bbox_min, mesh->bbox_max);
    BunnyScores scores;
    scores.size = size;
    scores.diag = glm::length(glm::dvec3(mesh->bbox_max - mesh->bbox_min));
    auto exact = render_exact(*caster.value(), camera, size, size);
    if (!exact) return exact.error();
    scores.exact = std::move(exact.value());

    std::vector<Timed> timed;
    const std::map<std::string, Adf>& adfs = bunny_adfs(runs);
    for (const char* name : {"trilinear", "pseudo-tricubic", "tricubic", "trilinear-normals"}) {
        auto it = adfs.find(name);
        if (it == adfs.end()) continue;
        Timed t;
        t.mode = name;
        t.adf = &it->second;
        timed.push_back(std::move(t));
    }
    if (timed.empty()) return Error{"frame time: the bunny was not built"};
    auto free_all = [&] {
        for (Timed& t : timed)
            if (t.gpu.nodes.buffer) destroy_gpu_adf(setup.context, t.gpu);
    };
    for (Timed& t : timed) {
        auto gpu = upload_adf(setup.context, *t.adf);
        if (!gpu) {
            free_all();
            return gpu.error();
        }
        t.gpu = gpu.value();
    }
    auto renderer = OffscreenRenderer::create(setup.context, setup.tracer, std::uint32_t(size), std::uint32_t(size));
    if (!renderer) {
        free_all();
        return renderer.error();
    }
    // Timing frames render colour only (as `vkadf bench`); the modes take turns frame by frame so
    // that a change in the machine's load hits them all alike.
    TraceOptions timing_options;
    timing_options.depth = false;
    timing_options.normal = false;
    for (int i = 0; i < warmup + frames; ++i)
        for (Timed& t : timed) {
            FrameTiming timing;
            auto f = renderer.value()->render(t.gpu, camera, timing_options, &timing, false);
            if (!f) {
                free_all();
                return f.error();
            }
            if (i >= warmup) t.ms.push_back(timing.gpu_ms);
        }
    std::vector<Rgba> images;
    std::vector<std::vector<std::string>> rows;
    Json j = Json::array();
    double trilinear_ms = 0.0, pseudo_ms = 0.0, trilinear_min = 0.0, pseudo_min = 0.0;
    TraceOptions full;
    full.stats = true;
    for (Timed& t : timed) {
        auto frame = renderer.value()->render(t.gpu, camera, full);
        if (!frame) {
            free_all();
            return frame.error();
        }
        auto cmp = compare_frames(frame.value(), scores.exact, scores.diag);
        if (!cmp) {
            free_all();
            return cmp.error();
        }
        double steps = 0.0, cells = 0.0;
        for (std::uint32_t s : frame->stats) steps += s & 0xFFFF, cells += s >> 16;
        const double pixels = double(size) * size;
        const double med = median(t.ms);
        if (t.mode == "trilinear") trilinear_ms = med, trilinear_min = percentile(t.ms, 0.0);
        if (t.mode == "pseudo-tricubic") {
            pseudo_ms = med;
            pseudo_min = percentile(t.ms, 0.0);
            scores.pseudo = cmp.value();
            scores.pseudo_bytes = gpu_bytes(*t.adf);
            scores.pseudo_ms = med;
        }
        images.push_back(from_frame(frame.value()));
        const FrameComparison& c = cmp.value();
        rows.push_back({t.mode, thousands(t.adf->nodes.size()), mib(gpu_bytes(*t.adf)), fmt("%.1f", med),
                        fmt("%.1f", percentile(t.ms, 0.0)), fmt("%.1f", percentile(t.ms, 1.0)),
                        fmt("%.2f", pixels / (med * 1e3)), fmt("%.2f", steps / pixels), fmt("%.2f", cells / pixels),
                        trilinear_ms > 0 ? fmt("%.2f", med / trilinear_ms) : "–",
                        fmt("%.3f%%", 100.0 * c.hit_miss_disagreement), fmt("%.2e", c.depth_error_p99),
                        fmt("%.2f° / %.1f°", c.normal_angle_mean, c.normal_angle_p99)});
        j.push_back({{"mode", t.mode}, {"cells", t.adf->nodes.size()}, {"gpu_bytes", gpu_bytes(*t.adf)},
                     {"frame_ms", t.ms}, {"median_ms", med}, {"mean_steps", steps / pixels},
                     {"mean_cells", cells / pixels}, {"hit_miss", c.hit_miss_disagreement},
                     {"depth_median", c.depth_error_median}, {"depth_p99", c.depth_error_p99},
                     {"normal_mean_deg", c.normal_angle_mean}, {"normal_p99_deg", c.normal_angle_p99}});
        progress(fmt("  %s: median %.1f ms", t.mode.c_str(), med));
    }
    renderer.value().reset();
    free_all();
    images.push_back(from_frame(scores.exact));
    if (Status s = save_png(report, "frame_time_bunny.png", compose(images, int(images.size()))); !s) return s.error();

    report.section("7. Frame time: the schemes on the bunny (level 8, max error 1e-3)");
    report.text(fmt("%dx%d, orbit:30,20,1.6, on %s. GPU timestamps around the dispatch; %d warm-up frames, then %d "
                    "timed frames per scheme, the schemes taking turns frame by frame in one run; colour only while "
                    "timing. Image scores from one more frame with depth and normals, against exact ray casting. "
                    "Steps per ray count sphere-tracing steps inside surface cells.",
                    size, size, setup.context.device_name().c_str(), warmup, frames));
    std::string names;
    for (const Timed& t : timed) names += t.mode + ", ";
    report.image("frame_time_bunny.png", "Left to right: " + names + "exact ray casting");
    report.table({"scheme", "cells", "MiB", "median ms", "min", "max", "Mrays/s", "steps/ray", "cells/ray",
                  "× trilinear", "hit/miss", "depth p99", "normal mean / p99"},
                 rows);
    if (trilinear_ms > 0 && pseudo_ms > 0) {
        const double ratio = pseudo_ms / trilinear_ms;
        report.goal("pseudo-tricubic frame time within the chapter's ~30% of trilinear", ratio <= 1.3,
                    fmt("%.1f ms vs %.1f ms, %.2f×", pseudo_ms, trilinear_ms, ratio));
        // Medians decide; the ratio of the fastest frames shows how much of it is noise.
        report.goal("pseudo-tricubic no slower than trilinear (closing the chapter's gap)", ratio <= 1.0,
                    fmt("median %.2f×, fastest frames %.2f×", ratio, pseudo_min / trilinear_min));
    }
    report.json["frame_time"] = {{"device", setup.context.device_name()}, {"width", size}, {"height", size},
                                 {"warmup", warmup}, {"frames", frames}, {"modes", j}};
    return scores;
}

Status section_openvdb(Setup& setup, const BunnyScores& bunny) {
    Report& report = setup.report;
    report.section("8. OpenVDB, side by side");
    const std::string& peer = setup.openvdb_peer;
    if (!std::filesystem::exists(peer)) {
        report.text("`vkadf-openvdb-peer` was not found at " + peer +
                    " (beside `vkadf-reproduce` unless --openvdb-peer says otherwise): it is built only when libopenvdb-dev is installed. No OpenVDB numbers in this run.");
        report.goal("a pseudo-tricubic ADF of max level 8 beats OpenVDB on hit/miss, depth p99, normal mean and p99 "
                    "in ≤ 1.1 MiB",
                    std::nullopt, "the OpenVDB peer is not built");
        report.json["openvdb"] = {{"available", false}};
        return success();
    }
    progress("OpenVDB peer on the bunny");
    const std::string depth = report.out_dir + "/openvdb_depth.exr", normal = report.out_dir + "/openvdb_normal.exr";
    const std::string command = shell_quote(peer) + " " + shell_quote(setup.shared_dir + "/meshes/bunny.glb") +
                                " --voxels-per-root 256 --camera orbit:30,20,1.6 --size " + std::to_string(bunny.size) +
                                "x" + std::to_string(bunny.size) + " --frames " + (setup.quick ? "3" : "10") +
                                " --threads 2 --depth " + shell_quote(depth) + " --normal " + shell_quote(normal) +
                                " --json";
    std::string output;
    FILE* pipe = popen(command.c_str(), "r");
    if (!pipe) return Error{"could not start " + peer};
    char buffer[4096];
    for (std::size_t n; (n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0;) output.append(buffer, n);
    const int rc = pclose(pipe);
    Json peer_json = Json::parse(output, nullptr, false);
    auto peer_depth = read_depth_exr(depth);
    auto peer_normal = read_normal_exr(normal);
    if (rc != 0 || peer_json.is_discarded() || !peer_depth || !peer_normal) {
        report.text("`vkadf-openvdb-peer` failed (exit status " + std::to_string(rc) + ") on `" + command +
                    "`; its output:\n\n```\n" + output + "\n```");
        report.goal("a pseudo-tricubic ADF of max level 8 beats OpenVDB on hit/miss, depth p99, normal mean and p99 "
                    "in ≤ 1.1 MiB",
                    std::nullopt, "the OpenVDB peer failed");
        report.json["openvdb"] = {{"available", true}, {"failed", true}, {"output", output}};
        return success();
    }
    Frame vdb = std::move(peer_depth.value());
    vdb.normal = std::move(peer_normal->normal);
    auto cmp = compare_frames(vdb, bunny.exact, bunny.diag);
    if (!cmp) return cmp.error();
    const FrameComparison &v = cmp.value(), &p = bunny.pseudo;
    const std::size_t vdb_bytes = peer_json.value("mem_bytes", std::size_t(0));
    const double vdb_ms = peer_json.value("median_ms", 0.0);
    report.text(fmt("`vkadf-openvdb-peer` converts the bunny into an OpenVDB narrow-band level set with 256 voxels "
                    "along the root cube (ADF level 8) and ray-casts it with OpenVDB's LevelSetRayIntersector on the "
                    "CPU (2 threads), along the same rays; both are scored against exact ray casting at %dx%d. The frame "
                    "times come from different clocks (GPU timestamps on lavapipe, the CPU wall clock for OpenVDB) "
                    "but the same 2 cores.",
                    bunny.size, bunny.size));
    report.table({"renderer", "MiB", "frame ms", "hit/miss", "depth median", "depth p99", "normal mean", "normal p99"},
                 {{"vkadf pseudo-tricubic, level 8, 1e-3", mib(bunny.pseudo_bytes), fmt("%.1f (GPU timestamps)", bunny.pseudo_ms),
                   fmt("%.3f%%", 100 * p.hit_miss_disagreement), fmt("%.2e", p.depth_error_median),
                   fmt("%.2e", p.depth_error_p99), fmt("%.2f°", p.normal_angle_mean), fmt("%.2f°", p.normal_angle_p99)},
                  {"OpenVDB level set, 256 voxels / root", mib(vdb_bytes), fmt("%.1f (CPU wall clock)", vdb_ms),
                   fmt("%.3f%%", 100 * v.hit_miss_disagreement), fmt("%.2e", v.depth_error_median),
                   fmt("%.2e", v.depth_error_p99), fmt("%.2f°", v.normal_angle_mean), fmt("%.2f°", v.normal_angle_p99)}});
    const bool better = p.hit_miss_disagreement < v.hit_miss_disagreement && p.depth_error_p99 < v.depth_error_p99 &&
                        p.normal_angle_mean < v.normal_angle_mean && p.normal_angle_p99 < v.normal_angle_p99;
    const bool small = double(bunny.pseudo_bytes) <= 1.1 * double(1 << 20);
    report.goal("a pseudo-tricubic ADF of max level 8 beats OpenVDB on hit/miss, depth p99, normal mean and p99 in ≤ "
                "1.1 MiB",
                better && small,
                fmt("hit/miss %.3f%% vs %.3f%%, depth p99 %.2e vs %.2e, normal mean %.2f° vs %.2f°, p99 %.2f° vs "
                    "%.2f°, %s MiB%s",
                    100 * p.hit_miss_disagreement, 100 * v.hit_miss_disagreement, p.depth_error_p99, v.depth_error_p99,
                    p.normal_angle_mean, v.normal_angle_mean, p.normal_angle_p99, v.normal_angle_p99,
                    mib(bunny.pseudo_bytes).c_str(), small ? "" : " > 1.1 MiB"));
    report.json["openvdb"] = {{"available", true},
                              {"peer", peer_json},
                              {"hit_miss", v.hit_miss_disagreement},
                              {"depth_median", v.depth_error_median},
                              {"depth_p99", v.depth_error_p99},
                              {"normal_mean_deg", v.normal_angle_mean},
                              {"normal_p99_deg", v.normal_angle_p99},
                              {"pseudo_bytes", bunny.pseudo_bytes},
                              {"pseudo_better", better},
                              {"pseudo_within_1_1_mib", small}};
    return success();
}

}  // namespace vkadf::reproduce
