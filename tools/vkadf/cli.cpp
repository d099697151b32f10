#include "cli.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <sys/resource.h>

#include "shaders/layout.h"
#include "util/statistics.h"

namespace vkadf::cli {

int fail(const std::string& message) {
    std::fprintf(stderr, "vkadf: %s\n", message.c_str());
    return 1;
}

CLI::App* add_command(CLI::App& vkadf, const std::string& name, const std::string& summary, const std::string& usage,
                      const std::string& description) {
    CLI::App* app = vkadf.add_subcommand(name, summary)->group("Commands");
    options::describe(*app, "vkadf " + name + " " + usage, description);
    return app;
}

RayStats ray_stats(const Frame& frame) {
    RayStats r;
    std::vector<double> steps(frame.stats.size());
    for (std::size_t p = 0; p < frame.stats.size(); ++p) {
        steps[p] = layout::stats_steps(frame.stats[p]);
        const double cells = layout::stats_cells(frame.stats[p]);
        const bool hit = p < frame.depth.size() && std::isfinite(frame.depth[p]);
        r.rays += 1;
        r.hits += hit;
        r.steps += steps[p];
        r.cells += cells;
        r.hit_steps += hit ? steps[p] : 0.0;
        r.hit_cells += hit ? cells : 0.0;
        if (p < frame.instance.size()) r.instances_entered += layout::instance_target_visits(frame.instance[p]);
    }
    if (!steps.empty()) {
        r.steps_max = std::uint32_t(*std::max_element(steps.begin(), steps.end()));
        r.steps_p99 = percentile(steps, 0.99);
        r.steps_p999 = percentile(steps, 0.999);
    }
    return r;
}

bool is_mesh_path(const std::string& path) {
    const std::string ext = std::filesystem::path(path).extension().string();
    return ext == ".glb" || ext == ".gltf" || ext == ".GLB" || ext == ".GLTF";
}

Result<LoadedAdf> load_or_build(const std::string& path, const options::MeshBuild& build, bool progress) {
    LoadedAdf out;
    if (!is_mesh_path(path)) {
        auto adf = load_adf(path);
        if (!adf) return adf.error();
        out.adf = std::move(adf.value());
        return out;
    }
    if (Result<void> s = validate(build.params); !s) return s.error();
    auto mesh = load_gltf(path, &out.gltf);
    if (!mesh) return mesh.error();
    out.load_seconds = out.gltf.seconds;
    const auto oracle_start = std::chrono::steady_clock::now();
    auto oracle = DistanceOracle::create(mesh.value(), build.sign);
    if (!oracle) return oracle.error();
    out.oracle_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - oracle_start).count();
    const MeshTopology topology = analyze_topology(mesh.value());
    if (progress) {
        std::fprintf(stderr, "read %s: %s\n", path.c_str(), describe(out.gltf).c_str());
        for (const std::string& w : out.gltf.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
        std::fprintf(stderr, "mesh %s: %zu vertices, %zu triangles, %s; sign by %s (%s)\n", path.c_str(),
                     mesh->positions.size(), mesh->triangles.size(),
                     topology.closed() ? "closed" : "open or non-manifold", to_string(oracle.value()->sign_method()),
                     oracle.value()->sign_reason().c_str());
        if (!topology.closed())
            std::fprintf(stderr,
                         "warning: %zu boundary and %zu non-manifold edges: inside/outside is decided by "
                         "the winding number and may be uncertain near holes\n",
                         topology.boundary_edges, topology.nonmanifold_edges);
    }
    BuildParams p = build.params;
    if (progress) {
        p.progress = [](const BuildProgress& pr) {
            std::fprintf(stderr, "  level %2d: %9zu cells  (%zu so far, %.2f s)\n", pr.level, pr.cells_at_level,
                         pr.cells_so_far, pr.seconds);
        };
    }
    auto adf = build_adf(*oracle.value(), p, &out.stats);
    if (!adf) return adf.error();
    out.adf = std::move(adf.value());
    out.built = true;
    return out;
}

Json adf_json(const Adf& adf) {
    int deepest = 0;
    // The deepest level actually present: walk the breadth-first node order.
    std::vector<std::uint8_t> depth(adf.nodes.size(), 0);
    for (std::size_t i = 0; i < adf.nodes.size(); ++i)
        if (layout::file_node_type(adf.nodes[i]) == layout::FILE_NODE_INTERNAL) {
            const std::uint32_t first = layout::file_node_payload(adf.nodes[i]);
            for (int c = 0; c < 8; ++c) depth[first + c] = std::uint8_t(depth[i] + 1);
            deepest = std::max(deepest, depth[i] + 1);
        }
    std::size_t surface_leaves = 0;
    for (std::uint32_t w : adf.nodes) surface_leaves += layout::file_node_type(w) == layout::FILE_NODE_SURFACE;
    Json j;
    j["mode"] = to_string(adf.mode);
    j["cells"] = adf.nodes.size();
    j["leaves"] = adf.leaf_count();
    j["surface_leaves"] = surface_leaves;
    j["corners"] = adf.corner_count();
    j["max_level"] = adf.max_level;
    j["deepest_level"] = deepest;
    j["max_error"] = adf.max_error;
    j["max_error_absolute"] = adf.max_error * adf.root_size;
    j["surface"] = adf.surface;
    const GpuFootprint gpu = gpu_footprint(adf);
    j["gradients"] = to_string(adf.gradients);
    j["bytes"] = gpu.bytes();
    j["bytes_per_corner"] = bytes_per_corner(adf.mode, adf.gradients);
    j["gpu"] = {{"node_bytes", gpu.node_bytes}, {"hash_bytes", gpu.hash_bytes}, {"corner_bytes", gpu.corner_bytes},
                {"corners", gpu.corners},       {"slots", gpu.slots},           {"clear_leaves", gpu.clear_leaves}};
    j["root_min"] = {adf.root_min.x, adf.root_min.y, adf.root_min.z};
    j["root_size"] = adf.root_size;
    j["bbox_min"] = {adf.bbox_min.x, adf.bbox_min.y, adf.bbox_min.z};
    j["bbox_max"] = {adf.bbox_max.x, adf.bbox_max.y, adf.bbox_max.z};
    return j;
}

double peak_memory_mib() {
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    return double(usage.ru_maxrss) / 1024.0;  // kilobytes on Linux
}

Json build_stats_json(const BuildStats& stats) {
    Json levels = Json::array();
    for (std::size_t l = 0; l < stats.levels.size(); ++l)
        levels.push_back({{"level", l},
                          {"cells", stats.levels[l].cells},
                          {"leaves", stats.levels[l].leaves},
                          {"tested", stats.levels[l].tested}});
    return {{"build_seconds", stats.seconds},
            {"distance_queries", stats.distance_queries},
            {"sign", to_string(stats.sign)},
            {"sign_reason", stats.sign_reason},
            {"signs_carried", stats.signs_carried},
            {"peak_memory_mib", peak_memory_mib()},
            {"levels", levels}};
}

Json gltf_report_json(const GltfLoadReport& r) {
    return {{"nodes", r.nodes},
            {"hidden_nodes", r.hidden_nodes},
            {"meshes", r.meshes},
            {"primitives", r.primitives},
            {"skipped_primitives", r.skipped_primitives},
            {"instances", r.instances},
            {"gpu_instances", r.gpu_instances},
            {"vertices", r.vertices},
            {"triangles", r.triangles},
            {"extensions_used", r.extensions_used},
            {"extensions_required", r.extensions_required},
            {"quantized_accessors", r.quantized_accessors},
            {"meshopt_views", r.meshopt_views},
            {"draco_primitives", r.draco_primitives},
            {"compressed_bytes", r.compressed_bytes},
            {"decoded_bytes", r.decoded_bytes},
            {"warnings", r.warnings},
            {"seconds", r.seconds}};
}

void print_adf_summary(const Adf& adf) {
    const Json j = adf_json(adf);
    std::printf("%s ADF, %s: %zu cells, %zu leaves (%zu near the surface), %zu corners, deepest level %d of %u\n",
                to_string(adf.mode), adf.surface ? "surface" : "full", adf.nodes.size(), adf.leaf_count(),
                std::size_t(j["surface_leaves"]), adf.corner_count(), int(j["deepest_level"]), adf.max_level);
    std::printf("max error %.3g of the root side (%.4g world units); root cube min (%.4g, %.4g, %.4g), side %.4g\n",
                adf.max_error, adf.max_error * adf.root_size, adf.root_min.x, adf.root_min.y, adf.root_min.z,
                adf.root_size);
    const Json& gpu = j["gpu"];  // adf_json() encoded the GPU layout once already
    const double mib = 1024.0 * 1024.0;
    std::printf(
        "GPU memory %.3f MiB: octree %.3f, corner hash %.3f, %zu leaf corners in %zu slots of "
        "%u bytes (%s gradients) %.3f\n",
        double(j["bytes"]) / mib, double(gpu["node_bytes"]) / mib, double(gpu["hash_bytes"]) / mib,
        std::size_t(gpu["corners"]), std::size_t(gpu["slots"]), bytes_per_corner(adf.mode, adf.gradients),
        adf.mode == Mode::trilinear ? "no" : to_string(adf.gradients), double(gpu["corner_bytes"]) / mib);
}

void print_build_stats(const BuildStats& stats, const Adf& adf) {
    std::printf("level      cells     leaves     tested\n");
    for (std::size_t l = 0; l < stats.levels.size(); ++l)
        std::printf("%5zu %10zu %10zu %10zu\n", l, stats.levels[l].cells, stats.levels[l].leaves,
                    stats.levels[l].tested);
    print_adf_summary(adf);
    std::printf("built in %.2f s (%zu exact distance queries, sign by %s: %s", stats.seconds, stats.distance_queries,
                to_string(stats.sign), stats.sign_reason.c_str());
    if (stats.sign == SignMethod::winding_number)
        std::printf("; %zu signs carried from neighbours, %zu evaluated", stats.signs_carried,
                    stats.distance_queries - stats.signs_carried);
    std::printf("), peak memory %.0f MiB\n", peak_memory_mib());
}

Result<std::unique_ptr<Context>> make_context(bool validation) {
    ContextCreateInfo info;
    info.validation = validation;
    if (info.validation)
        info.on_validation_message = [](const std::string& m) { std::fprintf(stderr, "%s\n", m.c_str()); };
    return Context::create(info);
}

}  // namespace vkadf::cli
