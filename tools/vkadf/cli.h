// Shared pieces of the vkadf command line: the commands, loading or building an ADF, JSON
// output. Each command lives in its own cmd_*.cpp, with its options; main.cpp parses.
#pragma once

#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/options.h"
#include "vkadf/adf.h"
#include "vkadf/build.h"
#include "vkadf/camera.h"
#include "vkadf/gpu.h"
#include "vkadf/image.h"
#include "vkadf/result.h"

namespace vkadf::cli {

using Json = nlohmann::ordered_json;

// One command: its CLI11 subcommand (which holds its options), what its positional arguments
// are for the messages about them ("missing one mesh (MESH.glb)"), and what runs it once its
// command line has been parsed.
struct Command {
    CLI::App* app = nullptr;
    std::string arguments;
    std::function<int()> run;
};
// A subcommand of vkadf with its usage line (after "vkadf ") and help text.
CLI::App* add_command(CLI::App& vkadf, const std::string& name, const std::string& summary, const std::string& usage,
                      const std::string& description);

Command build_command(CLI::App& vkadf);
Command render_command(CLI::App& vkadf);
Command info_command(CLI::App& vkadf);
Command query_command(CLI::App& vkadf);
Command compare_command(CLI::App& vkadf);
Command bench_command(CLI::App& vkadf);
Command assemble_command(CLI::App& vkadf);

bool is_mesh_path(const std::string& path);  // .glb / .gltf
// Loads an .adf, or builds one from a mesh with progress on stderr.
struct LoadedAdf {
    Adf adf;
    BuildStats stats;
    bool built = false;
    GltfLoadReport gltf;          // what the mesh file held (when built)
    double load_seconds = 0.0;    // reading the glTF (parse, decode, flatten)
    double oracle_seconds = 0.0;  // the distance oracle's set-up (BVH)
};
Result<LoadedAdf> load_or_build(const std::string& path, const options::MeshBuild& build, bool progress);

// Sphere-tracing steps and cells per ray from a frame's statistics target (layout.h:
// layout::stats_steps / stats_cells), over all rays and over the rays that hit; the instances
// each ray entered from the instance target (layout::instance_target_visits).
struct RayStats {
    double rays = 0, hits = 0;
    double steps = 0, cells = 0, hit_steps = 0, hit_cells = 0;  // sums
    double instances_entered = 0;                               // sum, from the instance target where the frame has one
    std::uint32_t steps_max = 0;
    double steps_p99 = 0, steps_p999 = 0;
};
RayStats ray_stats(const Frame& frame);

Json adf_json(const Adf& adf);  // the fields of `info --json`
Json build_stats_json(const BuildStats& stats);
Json gltf_report_json(const GltfLoadReport& report);
double peak_memory_mib();  // of this process so far
void print_adf_summary(const Adf& adf);
void print_build_stats(const BuildStats& stats, const Adf& adf);

// A context for the commands, with the validation layer on or off (options::add_validation_flag).
Result<std::unique_ptr<Context>> make_context(bool validation);

int fail(const std::string& message);  // prints "vkadf: message", returns 1

}  // namespace vkadf::cli
