// The vkadf command line as a user meets it: help on every command, clear errors with a
// non-zero exit code for bad input, no partial or clobbered output, and the main jobs working.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "shaders/layout.h"
#include "support.h"
#include "vkadf/adf.h"
#include "vkadf/reconstruct.h"
#include "vkadf/tracer.h"

namespace fs = std::filesystem;

namespace {

struct CliRun {
    int status;
    std::string output;  // stdout and stderr
};

// `streams`: which outputs are captured ("2>&1": both; "2>/dev/null": stdout alone). Every run
// is under the validation layer (VKADF_VALIDATION=1: any message fails the command, and the CLI
// prints each one to stderr, those at teardown too); a captured stderr must hold none.
CliRun run_vkadf(const std::string& arguments, const std::string& streams = "2>&1") {
    const std::string command = "VKADF_VALIDATION=1 " + std::string(VKADF_CLI) + " " + arguments + " " + streams;
    FILE* pipe = popen(command.c_str(), "r");
    std::string output;
    char buffer[4096];
    while (pipe && fgets(buffer, sizeof buffer, pipe)) output += buffer;
    const int status = pipe ? pclose(pipe) : -1;
    for (const std::string& line : vkadf::test::validation_lines(output)) ADD_FAILURE() << arguments << ": " << line;
    return {WIFEXITED(status) ? WEXITSTATUS(status) : 128, output};
}

std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

// Files in a directory (temporary files left behind would show up here).
std::size_t file_count(const std::string& dir) {
    std::size_t n = 0;
    for (auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
    return n;
}

}  // namespace

TEST(Cli, EveryCommandHasHelp) {
    for (const char* command : {"build", "render", "info", "query", "compare", "bench"}) {
        const CliRun r = run_vkadf(std::string(command) + " --help");
        EXPECT_EQ(r.status, 0) << command;
        EXPECT_NE(r.output.find("usage: vkadf " + std::string(command)), std::string::npos) << r.output;
    }
    EXPECT_EQ(run_vkadf("--help").status, 0);
    EXPECT_NE(run_vkadf("--version").output.find("vkadf "), std::string::npos);
    EXPECT_NE(run_vkadf("frobnicate").status, 0);
}

// A command line of the wrong shape prints its usage to stderr, after a line that says what is
// wrong, and exits with 2 (a stray value after a flag, say, is not silently ignored).
TEST(Cli, WrongShapedCommandLinesSayWhatIsWrong) {
    const std::string mesh = vkadf::test::sample_mesh();
    struct Case {
        std::string args, expect;
    };
    const std::vector<Case> cases = {
        {"build " + mesh + " -o x.adf --json stats.json", "vkadf build: unexpected argument 'stats.json'"},
        {"build " + mesh, "vkadf build: missing -o OUT.adf"},
        {"render -o x.png", "vkadf render: missing one input"},
        {"info", "vkadf info: missing one .adf file"},
        {"query x.adf", "vkadf query: missing --points"},
        {"compare a.exr b.exr", "vkadf compare: missing --diag D or --diag-of FILE"},
        {"compare a.exr --diag 1", "vkadf compare: missing two depth EXRs"},
        {"bench", "vkadf bench: missing an input"},
    };
    for (const Case& c : cases) {
        const CliRun r = run_vkadf(c.args);
        EXPECT_EQ(r.status, 2) << c.args;
        EXPECT_EQ(r.output.rfind(c.expect, 0), 0u) << c.args << "\n" << r.output;
        EXPECT_NE(r.output.find("usage: vkadf"), std::string::npos) << c.args;
        const CliRun quiet = run_vkadf(c.args, "2>/dev/null");
        EXPECT_EQ(quiet.output, "") << c.args << ": the usage goes to stderr";
    }
}

TEST(Cli, AbsurdParametersAreRefusedClearlyAndWriteNothing) {
    const std::string dir = vkadf::test::temp_dir();
    const std::string mesh = vkadf::test::sample_mesh();
    struct Case {
        std::string args, expect;
    };
    const std::vector<Case> cases = {
        {"build " + mesh + " -o " + dir + "/a.adf --max-level 30", "max-level"},
        {"build " + mesh + " -o " + dir + "/a.adf --max-level 0", "max-level"},
        {"build " + mesh + " -o " + dir + "/a.adf --max-error 0", "max error"},
        {"build " + mesh + " -o " + dir + "/a.adf --max-error nan", "--max-error"},
        {"build " + mesh + " -o " + dir + "/a.adf --mode cubic", "unknown reconstruction"},
        {"build " + mesh + " -o " + dir + "/a.adf --surface --full", "exclude"},
        {"build " + dir + "/missing.glb -o " + dir + "/a.adf", "missing.glb"},
        {"render " + mesh + " -o " + dir + "/a.png --camera orbit:nan,0,1", "orbit"},
        {"render " + mesh + " -o " + dir + "/a.png --camera orbit:30,20", "orbit"},
        {"render " + mesh + " -o " + dir + "/a.png --fov 0", "fov"},
        {"render " + mesh + " -o " + dir + "/a.png --fov 180", "fov"},
        {"render " + mesh + " -o " + dir + "/a.png --size 0x0", "width"},
        {"render " + mesh + " -o " + dir + "/a.png --size 100000x100000", "width"},
        {"render " + mesh + " -o " + dir + "/a.png --bogus", "unknown option"},
        // (info on a glTF file lists its meshes as `build --scene` numbers them: docs/scaling.md)
        {"info " + std::string(VKADF_SOURCE_DIR) + "/README.md", "not a .adf"},
        {"query " + dir + "/none.adf --points " + dir + "/none.bin", "none.adf"},
    };
    for (const Case& c : cases) {
        const CliRun r = run_vkadf(c.args);
        EXPECT_NE(r.status, 0) << c.args;
        EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.args << "\n" << r.output;
        EXPECT_EQ(r.output.find("terminate"), std::string::npos) << r.output;
    }
    EXPECT_EQ(file_count(dir), 0u) << "a failed command left a file behind";
}

TEST(Cli, BuildInfoQueryRenderEndToEnd) {
    const std::string dir = vkadf::test::temp_dir();
    const std::string adf = dir + "/bunny.adf";
    CliRun r = run_vkadf("build " + vkadf::test::sample_mesh() + " -o " + adf + " --max-level 7 --json");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto built = nlohmann::json::parse(r.output);
    for (const char* key : {"cells", "leaves", "max_level", "mode", "bytes", "root_min", "root_size", "build_seconds"})
        EXPECT_TRUE(built.contains(key)) << key;
    EXPECT_EQ(built["mode"], "pseudo-tricubic");
    EXPECT_EQ(built["max_level"], 7);

    r = run_vkadf("info " + adf + " --json");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto info = nlohmann::json::parse(r.output);
    EXPECT_EQ(info["cells"], built["cells"]);
    EXPECT_EQ(info["bytes"], built["bytes"]);

    r = run_vkadf("render " + adf + " -o " + dir + "/b.png --depth " + dir + "/b.exr --size 96x64 --validation");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("frame time"), std::string::npos) << r.output;
    EXPECT_GT(fs::file_size(dir + "/b.png"), 1000u);
    EXPECT_TRUE(fs::exists(dir + "/b.exr"));

    // The occlusion view and its metrics, against itself: no difference, some smooth pairs.
    r = run_vkadf("render " + adf + " --view ao -o " + dir + "/ao.png --depth " + dir + "/ao.exr --size 96x64");
    ASSERT_EQ(r.status, 0) << r.output;
    r = run_vkadf("compare " + dir + "/ao.exr " + dir + "/ao.exr --diag-of " + adf + " --occlusion " + dir +
                  "/ao.png --occlusion-ref " + dir + "/ao.png --json");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto occlusion = nlohmann::json::parse(r.output);
    EXPECT_GT(occlusion["occlusion_hit"].get<int>(), 500);
    EXPECT_GT(occlusion["occlusion_smooth_pairs"].get<int>(), 500);
    EXPECT_EQ(occlusion["occlusion_mean_difference"].get<double>(), 0.0);
    EXPECT_GE(occlusion["occlusion_jump_fraction"].get<double>(), 0.0);
    EXPECT_LE(occlusion["occlusion_jump_fraction"].get<double>(), 1.0);
}

TEST(Cli, QueryAgainstTheSharedReference) {
    VKADF_REQUIRE_SHARED();
    const std::string dir = vkadf::test::temp_dir();
    const std::string adf = dir + "/bunny.adf";
    CliRun r = run_vkadf("build " + vkadf::test::sample_mesh() + " -o " + adf + " --max-level 7 --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    r = run_vkadf("query " + adf + " --points " + vkadf::test::shared_dir() +
                  "/reference/bunny.samples.bin --json --out " + dir + "/d.bin");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto q = nlohmann::json::parse(r.output);
    EXPECT_EQ(q["points"], 100000);
    EXPECT_EQ(fs::file_size(dir + "/d.bin"), 400000u);
    // Near the surface the error stays within a small multiple of the promise (the 27 test
    // points do not see everything between them, and leaves at the max level are not held to
    // it: DESIGN.md). Measured at level 7: p99 0.848x, max 3.51x the promise.
    const double promised = double(q["max_error_promised"]);
    EXPECT_LT(double(q["near_surface"]["p99"]), 1.1 * promised);
    EXPECT_LT(double(q["near_surface"]["max"]), 4.6 * promised);
}

// `vkadf build --strict` keeps the bound between the test points too (README): the
// reconstruction of every tested leaf (a surface leaf above the max level), sampled on the
// 4x4x4 points halfway between its 5x5x5 strict test points, where it strays furthest from
// them, stays within the max error of the exact distance. The chapter's 27 points do not
// (DESIGN.md: max ~1.6x): the same check on a default build is the control that the sampling
// sees what lies between test points.
TEST(Cli, StrictBuildKeepsTheBoundBetweenTestPoints) {
    const std::string dir = vkadf::test::temp_dir();
    auto mesh = vkadf::load_gltf(vkadf::test::sample_mesh());
    ASSERT_TRUE(mesh) << mesh.message();
    auto oracle = vkadf::DistanceOracle::create(*mesh);
    ASSERT_TRUE(oracle) << oracle.message();
    double worst[2] = {0.0, 0.0};  // default, strict; relative to the max error
    std::size_t leaves[2] = {0, 0};
    for (int strict = 0; strict < 2; ++strict) {
        const std::string adf_path = dir + (strict ? "/strict.adf" : "/default.adf");
        const CliRun r = run_vkadf("build " + vkadf::test::sample_mesh() + " -o " + adf_path +
                                   " --max-level 6 --quiet" + (strict ? " --strict" : ""));
        ASSERT_EQ(r.status, 0) << r.output;
        auto adf = vkadf::load_adf(adf_path);
        ASSERT_TRUE(adf) << adf.message();
        std::vector<glm::dvec3> points;
        std::vector<float> values;
        vkadf::test::for_each_leaf(*adf, [&](const vkadf::test::LeafVisit& leaf) {
            if (vkadf::layout::file_node_type(leaf.word) != vkadf::layout::FILE_NODE_SURFACE ||
                leaf.level == int(adf->max_level))
                return;  // untested: empty, or at the max level, where the bound is not promised
            ++leaves[strict];
            const vkadf::CellSamples cell = vkadf::cell_samples(*adf, vkadf::layout::file_node_payload(leaf.word));
            const float h = 1.0f / float(1u << leaf.level);
            for (int z = 0; z < 4; ++z)
                for (int y = 0; y < 4; ++y)
                    for (int x = 0; x < 4; ++x) {
                        const glm::vec3 uvw = (glm::vec3(x, y, z) + 0.5f) / 4.0f;
                        points.push_back(adf->root_min +
                                         adf->root_size * (glm::dvec3(leaf.cell) + glm::dvec3(uvw)) * double(h));
                        values.push_back(vkadf::reconstruct_value(adf->mode, cell, uvw, h));
                    }
        });
        std::vector<vkadf::DistanceSample> exact(points.size());
        (*oracle)->query_many(points, exact);
        for (std::size_t i = 0; i < points.size(); ++i)
            worst[strict] =
                std::max(worst[strict], std::fabs(values[i] - exact[i].distance / adf->root_size) / adf->max_error);
    }
    std::printf(
        "bunny level 6: max error between test points, in max errors: %.3f (default, %zu tested leaves), "
        "%.3f (--strict, %zu tested leaves)\n",
        worst[0], leaves[0], worst[1], leaves[1]);
    EXPECT_GT(leaves[1], 1000u);
    EXPECT_LE(worst[1], 1.0);  // the promise (measured 0.971)
    EXPECT_GT(worst[0], 1.2);  // the control (measured 1.589)
}

// The bench takes its inputs' frames in turn; every input gets all its frames and views, and
// the same ADF twice gives the same statistics (they come from a read-back frame each).
TEST(Cli, BenchTimesEveryInputAndWritesJson) {
    const std::string dir = vkadf::test::temp_dir();
    const std::string adf = dir + "/bunny.adf", trilinear = dir + "/trilinear.adf";
    CliRun r = run_vkadf("build " + vkadf::test::sample_mesh() + " -o " + adf + " --max-level 6 --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    r = run_vkadf("build " + vkadf::test::sample_mesh() + " -o " + trilinear +
                  " --max-level 6 --mode trilinear --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    r = run_vkadf("bench " + adf + " " + trilinear + " " + adf +
                  " --size 64x48 --frames 3 --warmup 1 --orbit-sweep 2 "
                  "--validation --json " +
                  dir + "/bench.json");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto bench = nlohmann::json::parse(read_file(dir + "/bench.json"));
    ASSERT_EQ(bench["modes"].size(), 3u);
    for (const auto& m : bench["modes"]) {
        for (const char* key :
             {"mode", "median_ms", "p95_ms", "mrays_per_s", "mean_steps", "width", "height", "frames"})
            EXPECT_TRUE(m.contains(key)) << key;
        EXPECT_EQ(m["frames"], 6);  // 3 per view, 2 views
        EXPECT_EQ(m["width"], 64);
        EXPECT_EQ(m["height"], 48);
        EXPECT_GT(double(m["median_ms"]), 0.0);
    }
    EXPECT_EQ(bench["modes"][0]["mode"], "pseudo-tricubic");
    EXPECT_EQ(bench["modes"][1]["mode"], "trilinear");
    EXPECT_EQ(bench["modes"][0]["mean_steps"], bench["modes"][2]["mean_steps"]);
    EXPECT_EQ(bench["modes"][0]["mean_cells"], bench["modes"][2]["mean_cells"]);
    EXPECT_GT(double(bench["modes"][0]["hit_fraction"]), 0.05);
}

// --no-clear adds each input again with its clear leaves sphere-traced: the same ADF, flagged
// in the JSON, never in fewer steps.
TEST(Cli, BenchNoClearTimesTheClearLeavesTraced) {
    const std::string dir = vkadf::test::temp_dir();
    const std::string adf = dir + "/bunny.adf";
    CliRun r = run_vkadf("build " + vkadf::test::sample_mesh() + " -o " + adf + " --max-level 7 --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    r = run_vkadf("bench " + adf + " --size 64x64 --frames 2 --warmup 1 --no-clear --json " + dir + "/bench.json");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto bench = nlohmann::json::parse(read_file(dir + "/bench.json"));
    ASSERT_EQ(bench["modes"].size(), 2u);
    const auto &crossing = bench["modes"][0], traced = bench["modes"][1];
    EXPECT_EQ(crossing["mode"], "pseudo-tricubic");
    EXPECT_EQ(traced["mode"], "pseudo-tricubic no-clear");
    EXPECT_EQ(crossing["cross_clear_leaves"], true);
    EXPECT_EQ(traced["cross_clear_leaves"], false);
    EXPECT_GT(std::size_t(crossing["gpu"]["clear_leaves"]), 0u);
    EXPECT_EQ(crossing["gpu"]["clear_leaves"], traced["gpu"]["clear_leaves"]);
    EXPECT_GE(double(traced["mean_steps"]), double(crossing["mean_steps"]));
}

// --host-lighting times the host-geometry pass once per input (not per tracer variant), under
// the validation layer, and writes its times beside the tracer's.
TEST(Cli, BenchHostLightingTimesThePassPerInput) {
    const std::string dir = vkadf::test::temp_dir();
    const std::string adf = dir + "/bunny.adf";
    CliRun r = run_vkadf("build " + vkadf::test::sample_mesh() + " -o " + adf + " --max-level 6 --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    r = run_vkadf("bench " + adf +
                  " --size 64x48 --frames 3 --warmup 1 --effects --host-lighting --validation --json " + dir +
                  "/bench.json");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("host lighting"), std::string::npos) << r.output;
    const auto bench = nlohmann::json::parse(read_file(dir + "/bench.json"));
    ASSERT_EQ(bench["modes"].size(), 2u);  // plain and +shadows+ao
    ASSERT_EQ(bench["host_lighting"].size(), 1u);
    const auto& pass = bench["host_lighting"][0];
    EXPECT_EQ(pass["mode"], "pseudo-tricubic");
    EXPECT_EQ(pass["frames"], 3);
    EXPECT_EQ(pass["width"], 64);
    EXPECT_EQ(pass["height"], 48);
    EXPECT_GT(std::size_t(pass["plane_pixels"]), 64u * 48u / 4u);  // the plane fills much of the view
    EXPECT_GT(double(pass["median_ms"]), 0.0);
    EXPECT_GE(double(pass["p95_ms"]), double(pass["median_ms"]));
    EXPECT_LE(double(pass["min_ms"]), double(pass["median_ms"]));
}

TEST(Cli, AFailedRunKeepsAnExistingOutput) {
    const std::string dir = vkadf::test::temp_dir();
    const std::string keep = dir + "/keep.png";
    std::ofstream(keep) << "precious";
    const CliRun r = run_vkadf("render " + vkadf::test::sample_mesh() + " -o " + keep + " --camera orbit:0,90,0");
    EXPECT_NE(r.status, 0);
    EXPECT_EQ(read_file(keep), "precious");
    EXPECT_EQ(file_count(dir), 1u);
}

TEST(Cli, HostileAdfIsRefused) {
    const std::string dir = vkadf::test::temp_dir();
    std::ofstream(dir + "/junk.adf") << "VKADF\r\n\x1a not really an ADF";
    const CliRun r = run_vkadf("render " + dir + "/junk.adf -o " + dir + "/x.png");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.output.find("junk.adf"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir + "/x.png"));
}

// ---- The command line's syntax (CLI11, tools/common/options.h) -----------------------------

// --opt=value and --opt value are the same, and a repeated option takes its last value.
TEST(Cli, OptionsTakeTheirValueAfterAnEqualsSignToo) {
    const std::string dir = vkadf::test::temp_dir();
    const CliRun r = run_vkadf("build " + vkadf::test::sample_mesh() + " -o " + dir +
                               "/a.adf --max-level=9 --mode=trilinear --max-level 5 --max-error=2e-3 --json");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto built = nlohmann::json::parse(r.output);
    EXPECT_EQ(built["max_level"], 5);
    EXPECT_EQ(built["mode"], "trilinear");
    EXPECT_EQ(built["max_error"], 2e-3);
}

// Options that exclude each other are refused together, naming both, with nothing written.
TEST(Cli, ExclusiveOptionsAreRefusedTogether) {
    const std::string dir = vkadf::test::temp_dir();
    const std::string mesh = vkadf::test::sample_mesh();
    struct Case {
        std::string args, first, second;
    };
    const std::vector<Case> cases = {
        {"build " + mesh + " -o " + dir + "/a.adf --surface --full", "--surface", "--full"},
        {"render " + mesh + " -o " + dir + "/a.png --exact --view level", "--exact", "--view"},
        {"render " + mesh + " -o " + dir + "/a.png --exact --max-level 5", "--exact", "--max-level"},
        {"compare a.exr b.exr --diag 1 --diag-of " + mesh, "--diag", "--diag-of"},
    };
    for (const Case& c : cases) {
        const CliRun r = run_vkadf(c.args);
        EXPECT_EQ(r.status, 1) << c.args;
        EXPECT_NE(r.output.find("vkadf: " + c.first + " excludes " + c.second), std::string::npos) << c.args << "\n"
                                                                                                   << r.output;
    }
    EXPECT_EQ(file_count(dir), 0u);
}

// A value out of its range is refused with the range, which comes from the engine's constants.
TEST(Cli, ARangeViolationNamesTheRange) {
    const std::string mesh = vkadf::test::sample_mesh();
    const std::string levels = std::to_string(vkadf::kMinLevel) + ".." + std::to_string(vkadf::kMaxLevel);
    struct Case {
        std::string args, expect;
    };
    const std::vector<Case> cases = {
        {"build " + mesh + " -o x.adf --max-level 30",
         "vkadf: --max-level must be an integer in " + levels + ", not '30'"},
        {"build " + mesh + " -o x.adf --max-level=0",
         "vkadf: --max-level must be an integer in " + levels + ", not '0'"},
        {"render x.adf -o x.png --max-steps 70000",
         "vkadf: --max-steps must be an integer in 1.." + std::to_string(vkadf::kMaxTraceSteps) + ", not '70000'"},
        {"render x.adf -o x.png --size 100000x64",
         "vkadf: --size '100000x64' is not WxH with width and height in 1.." + std::to_string(vkadf::kMaxImageSide)},
        {"bench x.adf --frames 0", "vkadf: --frames must be an integer in 1..100000, not '0'"},
        {"render x.adf -o x.png --fov=180", "vkadf: --fov must be between 0 and 180 degrees (exclusive), not '180'"},
    };
    for (const Case& c : cases) {
        const CliRun r = run_vkadf(c.args);
        EXPECT_EQ(r.status, 1) << c.args;
        EXPECT_EQ(r.output.rfind(c.expect, 0), 0u) << c.args << "\n" << r.output;
    }
}

// Each command's help is generated from its options: all of them are listed, on stdout.
TEST(Cli, CommandHelpListsItsOptions) {
    const CliRun r = run_vkadf("render --help", "2>/dev/null");
    EXPECT_EQ(r.status, 0);
    EXPECT_EQ(r.output.rfind("usage: vkadf render IN.adf|MESH.glb -o OUT.png [options]\n", 0), 0u) << r.output;
    for (const char* option : {"-o OUT.png",
                               "--depth D.exr",
                               "--normal N.exr",
                               "--camera orbit:AZ,EL,DIST",
                               "--fov DEG",
                               "--size WxH",
                               "--view V",
                               "--max-steps N",
                               "--hit-epsilon E",
                               "--shadows",
                               "--ao",
                               "--exact",
                               "--validation",
                               "--json",
                               "--quiet",
                               "--mode M",
                               "--max-level N",
                               "--max-error E",
                               "--gradients G",
                               "--surface",
                               "--full",
                               "--strict",
                               "--max-memory MIB",
                               "--sign S"})
        EXPECT_NE(r.output.find("\n  " + std::string(option)), std::string::npos) << option << "\n" << r.output;
    const std::string levels = std::to_string(vkadf::kMinLevel) + ".." + std::to_string(vkadf::kMaxLevel);
    EXPECT_NE(r.output.find("deepest octree level, " + levels), std::string::npos) << r.output;
    // The tool's help lists the commands.
    const CliRun top = run_vkadf("--help", "2>/dev/null");
    EXPECT_EQ(top.status, 0);
    for (const char* command : {"build", "render", "info", "query", "compare", "bench"})
        EXPECT_NE(top.output.find("\n  " + std::string(command) + " "), std::string::npos) << command << top.output;
}

// No command, or one vkadf does not have, prints the tool's usage to stderr and exits with 2;
// an option without its value or one the command does not take exits with 1.
TEST(Cli, UnknownCommandsAndOptionsAreRefused) {
    CliRun r = run_vkadf("frobnicate --json");
    EXPECT_EQ(r.status, 2);
    EXPECT_EQ(r.output.rfind("vkadf: unknown command 'frobnicate'\n", 0), 0u) << r.output;
    EXPECT_NE(r.output.find("usage: vkadf <command>"), std::string::npos) << r.output;
    EXPECT_EQ(run_vkadf("frobnicate", "2>/dev/null").output, "");
    r = run_vkadf("");
    EXPECT_EQ(r.status, 2);
    EXPECT_EQ(r.output.rfind("usage: vkadf <command>", 0), 0u) << r.output;
    r = run_vkadf("info x.adf --frobnicate");
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.output, "vkadf: unknown option '--frobnicate' (see vkadf info --help)\n");
    r = run_vkadf("build x.glb -o");
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.output, "vkadf: option -o needs a value (see vkadf build --help)\n");
}

// `vkadf query --gpu`: the same output file as the C++ path, inside the root cube within 1e-4 of
// a finest cell of it (the GPU maps points to root units more exactly than sample() does:
// vkadf/query.h); outside it the GPU adds the way to the cube, where sample() stops at the cube.
// `--check` holds it against the C++ reference of the query within 1e-5 of a cell near the
// surface and reports both throughputs, with --rounds the medians of alternated rounds and the
// same output; --check, --rounds and --corners alone are refused, and so is a missing points file,
// leaving no output. Both corner paths write the same file.
TEST(Cli, QueryOnTheGpuWritesWhatTheCpuQueryWrites) {
    const std::string dir = vkadf::test::temp_dir();
    const std::string adf_path = dir + "/bunny.adf";
    CliRun r = run_vkadf("build " + vkadf::test::sample_mesh() + " -o " + adf_path + " --max-level 7 --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    auto adf = vkadf::load_adf(adf_path);
    ASSERT_TRUE(adf) << adf.message();
    std::vector<float> samples;
    std::mt19937 rng(5);  // random points: a point on a leaf's face may read either leaf on either side
    std::uniform_real_distribution<double> u(-0.2, 1.2);
    for (int i = 0; i < 5000; ++i) {
        const glm::dvec3 p = adf->root_min + adf->root_size * glm::dvec3(u(rng), u(rng), u(rng));
        for (float v : {float(p.x), float(p.y), float(p.z), 0.0f}) samples.push_back(v);
    }
    {
        std::ofstream out(dir + "/p.bin", std::ios::binary);
        const std::uint64_t count = samples.size() / 4;
        out.write(reinterpret_cast<const char*>(&count), 8);
        out.write(reinterpret_cast<const char*>(samples.data()), std::streamsize(samples.size() * 4));
    }
    r = run_vkadf("query " + adf_path + " --points " + dir + "/p.bin --out " + dir + "/cpu.bin --json", "2>/dev/null");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_EQ(nlohmann::json::parse(r.output)["path"], "cpu");
    r = run_vkadf("query " + adf_path + " --points " + dir + "/p.bin --gpu --check --out " + dir + "/gpu.bin --json",
                  "2>/dev/null");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto j = nlohmann::json::parse(r.output);
    EXPECT_EQ(j["path"], "gpu");
    EXPECT_EQ(j["points"], 5000);
    EXPECT_GT(double(j["gpu"]["points_per_second"]), 0.0);
    EXPECT_GT(double(j["gpu"]["check"]["reference_points_per_second"]), 0.0);
    EXPECT_GT(std::size_t(j["gpu"]["check"]["near_surface_points"]), 100u);
    EXPECT_LE(double(j["gpu"]["check"]["near_surface_max_error_cells"]), 1e-5);
    const std::string cpu = read_file(dir + "/cpu.bin"), gpu = read_file(dir + "/gpu.bin");
    ASSERT_EQ(cpu.size(), 5000u * 4);
    ASSERT_EQ(gpu.size(), cpu.size());
    const double cell = adf->root_size / double(1u << adf->max_level);
    for (std::size_t i = 0; i < 5000; ++i) {
        float a, b;
        std::memcpy(&a, cpu.data() + 4 * i, 4);
        std::memcpy(&b, gpu.data() + 4 * i, 4);
        const glm::vec3 local =
            (glm::vec3(samples[4 * i], samples[4 * i + 1], samples[4 * i + 2]) - glm::vec3(adf->root_min)) /
            float(adf->root_size);
        if (glm::all(glm::greaterThanEqual(local, glm::vec3(0.0f))) &&
            glm::all(glm::lessThanEqual(local, glm::vec3(1.0f))))
            EXPECT_NEAR(a, b, 1e-4 * cell + 1e-6 * std::fabs(a)) << i;
        else
            EXPECT_GT(b, a) << i;
    }
    r = run_vkadf("query " + adf_path + " --points " + dir + "/p.bin --gpu --check --rounds 3 --corners image --out " +
                      dir + "/rounds.bin --json",
                  "2>/dev/null");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto rounds = nlohmann::json::parse(r.output)["gpu"];
    EXPECT_EQ(rounds["rounds"], 3);
    EXPECT_EQ(rounds["corners"], "image");
    EXPECT_EQ(rounds["round_seconds"].size(), 3u);
    EXPECT_EQ(rounds["check"]["reference_round_seconds"].size(), 3u);
    EXPECT_LE(double(rounds["check"]["speedup_min"]), double(rounds["check"]["speedup"]));
    EXPECT_LE(double(rounds["check"]["speedup"]), double(rounds["check"]["speedup_max"]));
    EXPECT_EQ(read_file(dir + "/rounds.bin"), gpu);
    for (const char* alone : {" --check", " --rounds 2", " --corners hash"}) {
        r = run_vkadf("query " + adf_path + " --points " + dir + "/p.bin" + alone);
        EXPECT_NE(r.status, 0) << alone;
        EXPECT_NE(r.output.find(std::string(alone).substr(1, 7)), std::string::npos) << r.output;
    }
    r = run_vkadf("query " + adf_path + " --points " + dir + "/none.bin --gpu --out " + dir + "/none.d");
    EXPECT_NE(r.status, 0);
    EXPECT_FALSE(fs::exists(dir + "/none.d"));
}
