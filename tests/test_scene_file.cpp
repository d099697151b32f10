// Scene files (vkadf/scene.h) and the commands that make and read them: a scene survives saving
// and loading bit for bit, a plain .adf loads as one identity instance, every hostile file is
// refused with a message saying what is wrong, `build --scene` makes one ADF per glTF mesh with
// the node hierarchy's instances, `--mesh N` on several processes plus `assemble` gives the same
// file byte for byte, and a scene renders as close to exact ray casting as the merged build does.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <zlib.h>

#include "support.h"
#include "vkadf/exact_render.h"
#include "vkadf/image.h"
#include "vkadf/offscreen.h"
#include "vkadf/scene.h"
#include "vkadf/scene_build.h"
#include "vkadf/tracer.h"

using namespace vkadf;
namespace fs = std::filesystem;

namespace {

using Bytes = std::vector<std::uint8_t>;

struct CliRun {
    int status;
    std::string output;  // stdout and stderr
};

// As test_cli runs the CLI: under the validation layer, whose messages fail the test.
CliRun run_vkadf(const std::string& arguments, const std::string& streams = "2>&1") {
    const std::string command = "VKADF_VALIDATION=1 " + std::string(VKADF_CLI) + " " + arguments + " " + streams;
    FILE* pipe = popen(command.c_str(), "r");
    std::string output;
    char buffer[4096];
    while (pipe && fgets(buffer, sizeof buffer, pipe)) output += buffer;
    const int status = pipe ? pclose(pipe) : -1;
    for (const std::string& line : test::validation_lines(output)) ADD_FAILURE() << arguments << ": " << line;
    return {WIFEXITED(status) ? WEXITSTATUS(status) : 128, output};
}

int run_shell(const std::string& command) {
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

Bytes read_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return Bytes((std::istreambuf_iterator<char>(in)), {});
}

std::string gltf(const std::string& name) { return std::string(VKADF_SOURCE_DIR) + "/tests/data/gltf/" + name; }

void put_u32(Bytes& b, std::size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) b[at + i] = std::uint8_t(v >> (8 * i));
}
void put_u64(Bytes& b, std::size_t at, std::uint64_t v) {
    put_u32(b, at, std::uint32_t(v));
    put_u32(b, at + 4, std::uint32_t(v >> 32));
}
void put_f64(Bytes& b, std::size_t at, double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, 8);
    put_u64(b, at, bits);
}
void reseal(Bytes& b) {
    put_u32(b, b.size() - 4, std::uint32_t(crc32(crc32(0L, Z_NULL, 0), b.data(), uInt(b.size() - 4))));
}

Adf cube_adf(int level, Mode mode = Mode::pseudo_tricubic) {
    BuildParams params;
    params.max_level = level;
    params.mode = mode;
    return test::build_mesh_adf(std::string(VKADF_SOURCE_DIR) + "/tests/fuzz_corpus/gltf/cube_trs.glb", params);
}

// Two ADFs, three instances: a similarity, a mirror with a name, a non-uniform scale.
AdfScene small_scene() {
    AdfScene scene;
    scene.adfs = {cube_adf(3), cube_adf(2)};
    scene.instances.push_back({0, glm::translate(glm::dmat4(1.0), glm::dvec3(3.0, 0.0, 0.0)), 0, glm::vec3(1.0f), ""});
    scene.instances.push_back(
        {1, glm::scale(glm::dmat4(1.0), glm::dvec3(-1.0, 1.0, 1.0)), 1, glm::vec3(0.5f, 1.0f, 0.25f), "mirrored"});
    scene.instances.push_back(
        {0, glm::scale(glm::dmat4(1.0), glm::dvec3(2.0, 0.5, 1.0)), 2, glm::vec3(1.0f), "squashed"});
    scene_bounds(scene, scene.bbox_min, scene.bbox_max);
    return scene;
}

// Offsets in the scene file (engine/src/format/scene_file.cpp).
constexpr std::size_t kRecords = 64;
std::size_t record(const AdfScene& scene, std::size_t k) { return kRecords + 8 * scene.adfs.size() + 152 * k; }

}  // namespace

TEST(SceneFile, SavesAndLoadsBitForBit) {
    const AdfScene scene = small_scene();
    ASSERT_TRUE(validate_scene(scene)) << validate_scene(scene).message();
    const std::string path = test::temp_dir() + "/scene.adf";
    ASSERT_TRUE(save_scene(scene, path));
    EXPECT_TRUE(is_scene_file(path));
    auto loaded = load_scene(path);
    ASSERT_TRUE(loaded) << loaded.message();
    ASSERT_EQ(loaded->adfs.size(), 2u);
    ASSERT_EQ(loaded->instances.size(), 3u);
    for (std::size_t a = 0; a < 2; ++a) EXPECT_EQ(serialize_adf(loaded->adfs[a]), serialize_adf(scene.adfs[a]));
    for (std::size_t k = 0; k < 3; ++k) {
        EXPECT_EQ(loaded->instances[k].adf, scene.instances[k].adf);
        EXPECT_EQ(loaded->instances[k].transform, scene.instances[k].transform);
        EXPECT_EQ(loaded->instances[k].id, scene.instances[k].id);
        EXPECT_EQ(loaded->instances[k].colour, scene.instances[k].colour);
        EXPECT_EQ(loaded->instances[k].name, scene.instances[k].name);
    }
    EXPECT_EQ(loaded->bbox_min, scene.bbox_min);
    EXPECT_EQ(loaded->bbox_max, scene.bbox_max);
    EXPECT_EQ(read_bytes(path), serialize_scene(loaded.value()));
    // Each ADF is embedded as its .adf file, byte for byte.
    const Bytes file = read_bytes(path), first = serialize_adf(scene.adfs[0]);
    EXPECT_NE(std::search(file.begin(), file.end(), first.begin(), first.end()), file.end());
}

// A .adf file written as always (save_adf untouched) reads as a scene of one identity instance.
TEST(SceneFile, APlainAdfLoadsAsOneIdentityInstance) {
    const Adf adf = cube_adf(3);
    const std::string path = test::temp_dir() + "/cube.adf";
    ASSERT_TRUE(save_adf(adf, path));
    EXPECT_FALSE(is_scene_file(path));
    auto scene = load_scene(path);
    ASSERT_TRUE(scene) << scene.message();
    ASSERT_EQ(scene->adfs.size(), 1u);
    ASSERT_EQ(scene->instances.size(), 1u);
    EXPECT_EQ(scene->instances[0].adf, 0u);
    EXPECT_EQ(scene->instances[0].transform, glm::dmat4(1.0));
    EXPECT_EQ(scene->bbox_min, adf.bbox_min);
    EXPECT_EQ(scene->bbox_max, adf.bbox_max);
    EXPECT_EQ(serialize_adf(scene->adfs[0]), read_bytes(path));
}

// Every way a file can be wrong is refused, with a message that says what is wrong; a scene
// that is wrong in memory is not written (and leaves no file behind).
TEST(SceneFile, HostileFilesAreRefusedSayingWhatIsWrong) {
    const AdfScene scene = small_scene();
    const Bytes good = serialize_scene(scene);
    ASSERT_TRUE(parse_scene(good.data(), good.size()));
    struct Case {
        const char* what;
        std::function<void(Bytes&)> edit;
        bool seal;
        const char* expected;
    };
    const std::size_t r1 = record(scene, 1);
    const std::vector<Case> cases = {
        {"missing ADF", [&](Bytes& b) { put_u32(b, r1, 7); }, true, "names ADF 7, but the scene has 2"},
        {"NaN transform", [&](Bytes& b) { put_f64(b, r1 + 24 + 8 * 12, std::nan("")); }, true, "not finite"},
        {"infinite transform", [&](Bytes& b) { put_f64(b, r1 + 24, INFINITY); }, true, "not finite"},
        {"singular transform", [&](Bytes& b) { put_f64(b, r1 + 24 + 8 * 5, 1e-12); }, true, "singular"},
        {"zero transform",
         [&](Bytes& b) {
             for (int i = 0; i < 16; ++i) put_f64(b, r1 + 24 + 8 * i, 0.0);
         },
         true, "not affine"},
        {"projective transform", [&](Bytes& b) { put_f64(b, r1 + 24 + 8 * 3, 0.5); }, true, "not affine"},
        {"NaN colour", [&](Bytes& b) { put_u32(b, r1 + 8, 0x7fc00000u); }, true, "colour"},
        {"id past the instance target", [&](Bytes& b) { put_u32(b, r1 + 4, 0xffffffu); }, true, "id"},
        {"bad checksum", [&](Bytes& b) { b[r1 + 30] ^= 1; }, false, "checksum mismatch"},
        {"huge instance count", [&](Bytes& b) { put_u32(b, 16, 0xffffffffu); }, true, "4294967295 instances"},
        {"more instances than the file holds", [&](Bytes& b) { put_u32(b, 16, 100000); }, true, "more than the"},
        {"huge ADF count", [&](Bytes& b) { put_u32(b, 12, 0x10000000u); }, true, "ADFs; a scene has 1.."},
        {"no ADF", [&](Bytes& b) { put_u32(b, 12, 0); }, true, "0 ADFs"},
        {"no instance", [&](Bytes& b) { put_u32(b, 16, 0); }, true, "0 instances"},
        {"huge ADF size", [&](Bytes& b) { put_u64(b, kRecords, std::uint64_t(1) << 60); }, true, "bytes long"},
        {"huge name", [&](Bytes& b) { put_u32(b, r1 + 20, 0xfffffff0u); }, true, "-byte name"},
        {"name longer than the file", [&](Bytes& b) { put_u32(b, r1 + 20, 4000); }, true, "need"},
        {"newer version", [&](Bytes& b) { put_u32(b, 8, 9); }, true, "newer vkadf"},
        {"reserved bytes", [&](Bytes& b) { put_u32(b, 52, 1); }, true, "reserved"},
        {"trailing bytes", [&](Bytes& b) { b.insert(b.end() - 4, 8, 0); }, true, "trailing bytes"},
        {"not a scene", [&](Bytes& b) { b[1] = 'X'; }, true, "magic"},
    };
    for (const Case& c : cases) {
        Bytes b = good;
        c.edit(b);
        if (c.seal) reseal(b);
        auto parsed = parse_scene(b.data(), b.size());
        ASSERT_FALSE(parsed) << c.what;
        EXPECT_NE(parsed.message().find(c.expected), std::string::npos) << c.what << ": " << parsed.message();
    }
    // Every truncation, resealed or not.
    for (std::size_t n = 0; n < good.size(); ++n) {
        Bytes b(good.begin(), good.begin() + std::ptrdiff_t(n));
        EXPECT_FALSE(parse_scene(b.data(), b.size())) << n;
        if (n >= 4) {
            reseal(b);
            EXPECT_FALSE(parse_scene(b.data(), b.size())) << n << " resealed";
        }
    }
    // A damaged embedded ADF (its own checksum) is refused too, naming it.
    {
        Bytes b = good;
        b[b.size() - 40] ^= 0x55;
        reseal(b);
        auto parsed = parse_scene(b.data(), b.size());
        ASSERT_FALSE(parsed);
        EXPECT_NE(parsed.message().find("ADF 1"), std::string::npos) << parsed.message();
    }
    // In memory: mixed modes, a missing ADF, a singular transform are not saved, and no file appears.
    const std::string dir = test::temp_dir();
    AdfScene mixed = scene;
    mixed.adfs[1] = cube_adf(2, Mode::trilinear);
    AdfScene missing = scene;
    missing.instances[2].adf = 2;
    AdfScene singular = scene;
    singular.instances[0].transform = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 0.0, 1.0));
    for (const auto& [bad, expected] : {std::pair{&mixed, "share their reconstruction mode"},
                                        std::pair{&missing, "names ADF 2"}, std::pair{&singular, "singular"}}) {
        Result<void> saved = save_scene(*bad, dir + "/bad.adf");
        ASSERT_FALSE(saved) << expected;
        EXPECT_NE(saved.message().find(expected), std::string::npos) << saved.message();
    }
    EXPECT_TRUE(fs::is_empty(dir));
}

// build --scene: one ADF per glTF mesh, the instances of the node hierarchy (GPU instancing
// included); --json and info --json report both; without --scene a glTF is merged as before.
TEST(SceneFile, BuildSceneMakesOneAdfPerMeshAndEveryInstance) {
    const std::string dir = test::temp_dir();
    struct Case {
        const char* file;
        std::size_t adfs, instances;
    };
    for (const Case& c : {Case{"cubes6.glb", 1, 6}, Case{"cubes6_instanced.glb", 1, 6}, Case{"field200.glb", 5, 200},
                          Case{"field200_instanced.glb", 5, 200}}) {
        const std::string out = dir + "/" + c.file + ".adf";
        CliRun r = run_vkadf("build " + gltf(c.file) + " --scene --max-level 4 --json -o " + out, "2>/dev/null");
        ASSERT_EQ(r.status, 0) << r.output;
        const auto built = nlohmann::json::parse(r.output);
        EXPECT_EQ(built["adfs"], c.adfs) << c.file;
        EXPECT_EQ(built["instances"], c.instances) << c.file;
        ASSERT_EQ(built["per_adf"].size(), c.adfs);
        std::size_t placed = 0;
        for (const auto& a : built["per_adf"]) {
            placed += std::size_t(a["instances"]);
            // No mesh's finest cell, in world units, is coarser than the merged build's.
            EXPECT_LE(double(a["finest_cell_world"]), double(built["finest_cell"]) * (1.0 + 1e-9)) << c.file;
            EXPECT_GT(double(a["build_seconds"]), 0.0);
        }
        EXPECT_EQ(placed, c.instances);
        r = run_vkadf("info --json " + out, "2>/dev/null");
        ASSERT_EQ(r.status, 0) << r.output;
        const auto info = nlohmann::json::parse(r.output);
        EXPECT_EQ(info["adfs"], c.adfs);
        EXPECT_EQ(info["instances"], c.instances);
        auto scene = load_scene(out);
        ASSERT_TRUE(scene) << scene.message();
        EXPECT_EQ(scene->instances.size(), c.instances);
        EXPECT_EQ(scene->adfs.size(), c.adfs);
    }
    // Without --scene: one merged ADF, a plain .adf file.
    CliRun r = run_vkadf("build " + gltf("cubes6.glb") + " --max-level 4 --quiet -o " + dir + "/merged.adf");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_FALSE(is_scene_file(dir + "/merged.adf"));
    EXPECT_TRUE(load_adf(dir + "/merged.adf"));
    // --scene with --mesh is refused, and a mesh index past the scene's.
    r = run_vkadf("build " + gltf("cubes6.glb") + " --scene --mesh 0 -o " + dir + "/x.adf");
    EXPECT_NE(r.status, 0);
    r = run_vkadf("build " + gltf("cubes6.glb") + " --mesh 1 -o " + dir + "/x.adf");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.output.find("--mesh 0..0"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir + "/x.adf"));
}

TEST(SceneFile, TwoCylinderEngineBuildsOneAdfPerMesh) {
    VKADF_REQUIRE_SHARED();
    const std::string out = test::temp_dir() + "/engine.adf";
    CliRun r = run_vkadf("build " + test::shared_mesh("2CylinderEngine") + " --scene --max-level 5 --json -o " + out,
                         "2>/dev/null");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto built = nlohmann::json::parse(r.output);
    EXPECT_EQ(built["adfs"], 29);  // the glTF's 29 meshes, each used by one or more nodes
    EXPECT_EQ(built["instances"], 67);
}

// Each mesh's root cube is root_cube() of its bbox grown about its centre until its finest cell,
// placed by its largest stretch, is the merged build's exactly (not up to half of it, which
// tested nearly every cell of the level above for little: docs/benchmarks.md, "Building a
// scene's meshes"), with the same world error bound. A mesh placed by the identity alone keeps
// its own cube, the merged build's: its ADF is the merged one, byte for byte.
TEST(SceneFile, EachMeshsFinestCellIsTheMergedBuildsExactly) {
    for (int level : {4, 7}) {
        auto gltf_scene = load_gltf_scene(gltf("field200.glb"));
        ASSERT_TRUE(gltf_scene) << gltf_scene.message();
        BuildParams merged;
        merged.max_level = level;
        auto plan = plan_scene_build(gltf_scene.value(), merged);
        ASSERT_TRUE(plan) << plan.message();
        ASSERT_EQ(plan->meshes.size(), 5u);
        for (const SceneMeshPlan& entry : plan->meshes) {
            const SceneMesh& mesh = gltf_scene->meshes[entry.mesh];
            glm::dvec3 own_min;
            double own_size = 0.0;
            root_cube(mesh.bbox_min, mesh.bbox_max, own_min, own_size);
            EXPECT_GE(entry.root_size, own_size);
            EXPECT_LT(entry.root_size, 2.0 * own_size);
            for (int a = 0; a < 3; ++a)
                EXPECT_NEAR(entry.root_min[a] + 0.5 * entry.root_size, own_min[a] + 0.5 * own_size, 1e-12 * own_size);
            EXPECT_EQ(entry.params.root_min, entry.root_min);
            EXPECT_EQ(entry.params.root_size, entry.root_size);
            const double finest = entry.world_scale * entry.root_size / double(1u << entry.params.max_level);
            if (entry.params.max_level == level + entry.level_offset)  // not clamped
                EXPECT_NEAR(finest, plan->finest_cell, 1e-12 * finest) << entry.gltf_mesh;
            else
                EXPECT_LE(finest, plan->finest_cell) << entry.gltf_mesh;
            const double world_error = entry.params.max_error * entry.world_scale * entry.root_size;
            EXPECT_NEAR(world_error, merged.max_error * plan->merged_root_size, 1e-12 * world_error);
        }
    }

    auto bunny = load_gltf_scene(test::sample_mesh());
    ASSERT_TRUE(bunny) << bunny.message();
    bunny->instances.resize(1);
    bunny->instances[0].transform = glm::dmat4(1.0);
    auto plan = plan_scene_build(bunny.value(), BuildParams{});
    ASSERT_TRUE(plan) << plan.message();
    ASSERT_EQ(plan->meshes.size(), 1u);
    glm::dvec3 own_min;
    double own_size = 0.0;
    const SceneMesh& mesh = bunny->meshes[plan->meshes[0].mesh];
    root_cube(mesh.bbox_min, mesh.bbox_max, own_min, own_size);
    EXPECT_EQ(plan->meshes[0].root_min, own_min);
    EXPECT_EQ(plan->meshes[0].root_size, own_size);
    EXPECT_EQ(plan->meshes[0].params.max_level, BuildParams{}.max_level);
    EXPECT_EQ(plan->meshes[0].params.max_error, BuildParams{}.max_error);
}

// The batch recipe of docs/scaling.md: the meshes built by several processes at once with
// --mesh N, joined by assemble, give the file build --scene gives, byte for byte. Parts in the
// wrong order, or too few, are refused. Each --mesh N process builds its mesh alone (the builder
// parallel inside), while --scene builds those of field200's meshes with less than a core's
// share of its triangles one mesh a core, at once (build_plan_meshes, tools/vkadf/scene.h, on a
// machine of 2 or more cores): the same bytes either way.
TEST(SceneFile, MeshPartsBuiltInParallelAssembleToTheSameFileAsScene) {
    const std::string dir = test::temp_dir();
    const std::string scene = gltf("field200.glb"), options = " --max-level 5 --max-error 2e-3 --quiet";
    CliRun r = run_vkadf("build " + scene + " --scene -o " + dir + "/scene.adf" + options);
    ASSERT_EQ(r.status, 0) << r.output;
    const std::string batch = "seq 0 4 | xargs -P 3 -I{} env VKADF_VALIDATION=1 " + std::string(VKADF_CLI) + " build " +
                              scene + " --mesh {} -o " + dir + "/part{}.adf" + options;
    ASSERT_EQ(run_shell(batch), 0) << batch;
    std::string parts;
    for (int m = 0; m < 5; ++m) parts += " " + dir + "/part" + std::to_string(m) + ".adf";
    r = run_vkadf("assemble " + scene + parts + " -o " + dir + "/assembled.adf");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_EQ(read_bytes(dir + "/assembled.adf"), read_bytes(dir + "/scene.adf"));

    r = run_vkadf("assemble " + scene + " " + dir + "/part1.adf " + dir + "/part0.adf " + dir + "/part2.adf " + dir +
                  "/part3.adf " + dir + "/part4.adf -o " + dir + "/wrong.adf");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.output.find("is not the scene's mesh 0"), std::string::npos) << r.output;
    r = run_vkadf("assemble " + scene + " " + dir + "/part0.adf -o " + dir + "/wrong.adf");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.output.find("5 meshes to build"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir + "/wrong.adf"));
}

// assemble reads the build parameters from the parts: parts of one build are joined (and say
// which merged --max-level and world error bound they came from); a part of another mode or
// gradient format is refused always, one of another --max-level or --max-error unless
// --allow-mixed (then with a warning). A refusal writes nothing.
TEST(SceneFile, AssembleRefusesPartsBuiltWithDifferentParameters) {
    const std::string dir = test::temp_dir();
    // Level 6: field200's small meshes get levels 2 to 3, none clamped to 1 (which would hide
    // the merged level: at --max-level 4 every part is built at level 1).
    const std::string scene = gltf("field200.glb"), options = " --max-level 6 --max-error 2e-3 --quiet";
    for (int m = 0; m < 5; ++m) {
        CliRun r = run_vkadf("build " + scene + " --mesh " + std::to_string(m) + " -o " + dir + "/part" +
                             std::to_string(m) + ".adf" + options);
        ASSERT_EQ(r.status, 0) << r.output;
    }
    struct Variant {
        std::string name, options;
    };
    for (const Variant& v : {Variant{"trilinear", " --mode trilinear"}, Variant{"fp16", " --gradients fp16"},
                             Variant{"level7", " --max-level 7"}, Variant{"error4", " --max-error 4e-3"}}) {
        CliRun r =
            run_vkadf("build " + scene + " --mesh 2 -o " + dir + "/part2-" + v.name + ".adf" + options + v.options);
        ASSERT_EQ(r.status, 0) << r.output;
    }
    const auto parts = [&](const std::string& second) {
        std::string list;
        for (int m = 0; m < 5; ++m) list += " " + dir + "/part" + std::to_string(m) + (m == 2 ? second : "") + ".adf";
        return list;
    };

    CliRun r = run_vkadf("assemble " + scene + parts("") + " -o " + dir + "/alike.adf --json", "2>/dev/null");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto alike = nlohmann::json::parse(r.output);
    EXPECT_EQ(alike["max_level"], nlohmann::json::array({6, 6}));
    EXPECT_TRUE(alike["parameter_warnings"].empty());
    auto planned = load_scene(dir + "/alike.adf");
    ASSERT_TRUE(planned) << planned.message();

    struct Refusal {
        std::string part, message;
    };
    for (const Refusal& c :
         {Refusal{"-trilinear", "a scene holds one kind of ADF"}, Refusal{"-fp16", "a scene holds one kind of ADF"},
          Refusal{"-level7", "build every part with the same --max-level"},
          Refusal{"-error4", "build every part with the same --max-error"}}) {
        const std::string out = dir + "/mixed" + c.part + ".adf";
        r = run_vkadf("assemble " + scene + parts(c.part) + " -o " + out);
        EXPECT_NE(r.status, 0) << c.part << ": " << r.output;
        EXPECT_NE(r.output.find("part 2"), std::string::npos) << c.part << ": " << r.output;
        EXPECT_NE(r.output.find(c.message), std::string::npos) << c.part << ": " << r.output;
        EXPECT_FALSE(fs::exists(out)) << out;
    }
    // --allow-mixed: a differing level or error bound is a warning; a differing kind is not.
    r = run_vkadf("assemble " + scene + parts("-level7") + " -o " + dir + "/mixed.adf --allow-mixed");
    EXPECT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("warning: part 2"), std::string::npos) << r.output;
    EXPECT_TRUE(fs::exists(dir + "/mixed.adf"));
    r = run_vkadf("assemble " + scene + parts("-trilinear") + " -o " + dir + "/kind.adf --allow-mixed");
    EXPECT_NE(r.status, 0) << r.output;
    EXPECT_FALSE(fs::exists(dir + "/kind.adf"));
}

// A scene built from field200 (five meshes, 200 instances, some mirrored, some scaled
// non-uniformly) renders as close to exact ray casting of the merged mesh as the merged build
// does, at the same finest world cell, through the CLI's scene render too.
TEST(SceneFile, SceneRenderMatchesExactRayCastingAsTheMergedBuildDoes) {
    const std::string dir = test::temp_dir();
    const std::string file = gltf("field200.glb"), options = " --max-level 7 --quiet";
    CliRun r = run_vkadf("build " + file + " --scene -o " + dir + "/scene.adf" + options);
    ASSERT_EQ(r.status, 0) << r.output;
    r = run_vkadf("build " + file + " -o " + dir + "/merged.adf" + options);
    ASSERT_EQ(r.status, 0) << r.output;
    auto scene = load_scene(dir + "/scene.adf");
    ASSERT_TRUE(scene) << scene.message();
    auto merged = load_adf(dir + "/merged.adf");
    ASSERT_TRUE(merged) << merged.message();
    auto mesh = load_gltf(file);
    ASSERT_TRUE(mesh) << mesh.message();
    EXPECT_EQ(scene->bbox_min, mesh->bbox_min);  // the merged mesh's bounds, exactly
    EXPECT_EQ(scene->bbox_max, mesh->bbox_max);

    constexpr std::uint32_t size = 160;
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto tracer = Tracer::create(*context);
    ASSERT_TRUE(tracer) << tracer.message();
    auto renderer = OffscreenRenderer::create(*context, *tracer.value(), size, size);
    ASSERT_TRUE(renderer) << renderer.message();
    auto scene_gpu = upload_adfs(*context, scene->adfs);
    ASSERT_TRUE(scene_gpu) << scene_gpu.message();
    auto merged_gpu = upload_adf(*context, merged.value());
    ASSERT_TRUE(merged_gpu) << merged_gpu.message();
    std::vector<TraceInstance> instances;
    for (const SceneInstance& s : scene->instances) instances.push_back({s.adf, s.transform, s.id, s.colour});

    const Camera camera = orbit_camera(*parse_orbit("orbit:30,35,1.0"), mesh->bbox_min, mesh->bbox_max);
    auto caster = ExactRayCaster::create(mesh.value());
    ASSERT_TRUE(caster) << caster.message();
    auto exact = render_exact(*caster.value(), camera, int(size), int(size));
    ASSERT_TRUE(exact) << exact.message();
    auto traced =
        renderer.value()->render(scene_gpu.value(), trace_camera(camera, size, size), TraceOptions{}, instances);
    ASSERT_TRUE(traced) << traced.message();
    auto alone = renderer.value()->render(merged_gpu.value(), camera, TraceOptions{});
    ASSERT_TRUE(alone) << alone.message();
    const double diag = glm::length(mesh->bbox_max - mesh->bbox_min);
    auto s = compare_frames(traced.value(), exact.value(), diag);
    auto m = compare_frames(alone.value(), exact.value(), diag);
    ASSERT_TRUE(s && m);
    std::printf("merged: hit/miss %.5f depth p99 %.2e normal mean %.2f; scene: %.5f %.2e %.2f (%zu pixels hit)\n",
                m->hit_miss_disagreement, m->depth_error_p99, m->normal_angle_mean, s->hit_miss_disagreement,
                s->depth_error_p99, s->normal_angle_mean, s->both_hit);
    EXPECT_GT(s->both_hit, std::size_t(size * size / 10));
    EXPECT_LE(s->hit_miss_disagreement, std::max(1.5 * m->hit_miss_disagreement, 1e-3));
    EXPECT_LE(s->depth_error_p99, 1.5 * m->depth_error_p99);
    EXPECT_LE(s->normal_angle_mean, 1.3 * m->normal_angle_mean);
    destroy_gpu_adf(*context, scene_gpu.value());
    destroy_gpu_adf(*context, merged_gpu.value());
    renderer.value().reset();
    tracer.value().reset();

    // The CLI renders the scene file with the same camera (the scene's bounds are the merged
    // mesh's) and times it in bench as one entry of "modes".
    r = run_vkadf("render " + dir + "/scene.adf -o " + dir + "/scene.png --size 64x64 --validation --json",
                  "2>/dev/null");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto rendered = nlohmann::json::parse(r.output);
    EXPECT_EQ(rendered["instances"], 200);
    EXPECT_GT(double(rendered["hit_fraction"]), 0.05);
    r = run_vkadf("bench " + dir + "/scene.adf " + dir +
                  "/merged.adf --size 48x48 --frames 2 --warmup 1 --batch 2 --validation "
                  "--json " +
                  dir + "/bench.json");
    ASSERT_EQ(r.status, 0) << r.output;
    std::ifstream in(dir + "/bench.json");
    const auto bench = nlohmann::json::parse(in);
    ASSERT_EQ(bench["modes"].size(), 2u);
    for (const char* key : {"median_ms", "p95_ms", "mrays_per_s", "record_median_ms"})
        EXPECT_TRUE(bench["modes"][0].contains(key)) << key;
    EXPECT_EQ(bench["modes"][0]["instances"], 200);
    EXPECT_FALSE(bench["modes"][1].contains("instances"));
    // A scene's frames are batched like a single ADF's, under validation.
    EXPECT_EQ(bench["modes"][0]["frames_per_submit"], 2);
    EXPECT_EQ(bench["modes"][1]["frames_per_submit"], 2);
}

// query on a scene: the minimum over instances in world units. A cube ADF placed by a
// similarity (scale 2, rotation, translation) reads twice the distance at the mapped point;
// a non-uniform scale is refused, naming the instance.
TEST(SceneFile, QueryScalesDistancesOfSimilarInstancesAndRefusesOthers) {
    const std::string dir = test::temp_dir();
    const Adf adf = cube_adf(4);
    ASSERT_TRUE(save_adf(adf, dir + "/cube.adf"));
    glm::dmat4 similar = glm::translate(glm::dmat4(1.0), glm::dvec3(10.0, -3.0, 2.0));
    similar = glm::rotate(similar, 0.7, glm::normalize(glm::dvec3(1.0, 2.0, 0.5)));
    similar = glm::scale(similar, glm::dvec3(2.0));
    AdfScene scene;
    scene.adfs = {adf};
    scene.instances.push_back({0, similar, 0, glm::vec3(1.0f), "big"});
    scene_bounds(scene, scene.bbox_min, scene.bbox_max);
    ASSERT_TRUE(save_scene(scene, dir + "/scene.adf"));

    // Points inside the root cube, in the ADF's space and mapped to the world.
    std::vector<float> local, world;
    const glm::dvec3 lo = adf.root_min, side(adf.root_size);
    for (int i = 0; i < 200; ++i) {
        const glm::dvec3 f((i * 37 % 101) / 100.0, (i * 53 % 97) / 96.0, (i * 71 % 89) / 88.0);
        const glm::dvec3 p = lo + side * (0.05 + 0.9 * f);
        const glm::dvec3 q(similar * glm::dvec4(p, 1.0));
        for (float v : {float(p.x), float(p.y), float(p.z), 0.0f}) local.push_back(v);
        for (float v : {float(q.x), float(q.y), float(q.z), 0.0f}) world.push_back(v);
    }
    auto write_samples = [](const std::string& path, const std::vector<float>& values) {
        std::ofstream out(path, std::ios::binary);
        const std::uint64_t count = values.size() / 4;
        out.write(reinterpret_cast<const char*>(&count), 8);
        out.write(reinterpret_cast<const char*>(values.data()), std::streamsize(values.size() * 4));
    };
    write_samples(dir + "/local.bin", local);
    write_samples(dir + "/world.bin", world);
    CliRun r = run_vkadf("query " + dir + "/cube.adf --points " + dir + "/local.bin --out " + dir + "/local.d");
    ASSERT_EQ(r.status, 0) << r.output;
    r = run_vkadf("query " + dir + "/scene.adf --points " + dir + "/world.bin --out " + dir + "/world.d --json",
                  "2>/dev/null");
    ASSERT_EQ(r.status, 0) << r.output;
    const auto j = nlohmann::json::parse(r.output);
    EXPECT_EQ(j["instances"], 1);
    EXPECT_NEAR(double(j["root_size"]), 2.0 * adf.root_size, 1e-9);
    const Bytes a = read_bytes(dir + "/local.d"), b = read_bytes(dir + "/world.d");
    ASSERT_EQ(a.size(), 200u * 4);
    ASSERT_EQ(b.size(), a.size());
    for (std::size_t i = 0; i < 200; ++i) {
        float da, db;
        std::memcpy(&da, a.data() + 4 * i, 4);
        std::memcpy(&db, b.data() + 4 * i, 4);
        // The mapped point comes back through float, so it moves by rounding, and may land in a
        // neighbouring cell: within twice the error bound of each (a wrong scale would be off by
        // half the distance, up to 0.5 here).
        EXPECT_NEAR(db, 2.0f * da, 4.0 * adf.max_error * adf.root_size + 1e-4) << i;
    }

    scene.instances[0].transform = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 2.0, 1.0));
    ASSERT_TRUE(save_scene(scene, dir + "/stretched.adf"));
    r = run_vkadf("query " + dir + "/stretched.adf --points " + dir + "/world.bin");
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.output.find("instance 0 ('big') is not a similarity"), std::string::npos) << r.output;
}

// The inputs fuzz_scene saved (tests/fuzz_corpus/regressions/scene-*), replayed with its
// properties, resealed as it reseals them: refused with a message, or a scene that validates.
// scene-adf-inverted-bbox: a plain .adf whose bbox has min > max loaded as a scene with those
// bounds, which validate_scene refuses; the bounds are now ordered (scene_bounds).
TEST(SceneFile, SavedFuzzInputsKeepTheFuzzersProperties) {
    std::size_t cases = 0;
    for (const auto& entry : fs::directory_iterator(fs::path(VKADF_SOURCE_DIR) / "tests/fuzz_corpus/regressions")) {
        if (entry.path().filename().string().rfind("scene-", 0) != 0) continue;
        ++cases;
        Bytes b = read_bytes(entry.path().string());
        if (b.size() >= 4) reseal(b);
        auto scene = parse_scene(b.data(), b.size());
        if (!scene) {
            EXPECT_FALSE(scene.message().empty()) << entry.path();
            continue;
        }
        EXPECT_TRUE(validate_scene(*scene)) << entry.path() << ": " << validate_scene(*scene).message();
    }
    EXPECT_GE(cases, 1u);
}
