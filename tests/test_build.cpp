// Properties of the ADF builder: the error bound holds at the test points, corners are shared,
// the octree is a valid tree, pseudo-tricubic needs far fewer cells than trilinear, parameters
// and memory budgets are checked, the build is the same on every run.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "analytic.h"
#include "format/octree.h"
#include "shaders/layout.h"
#include "support.h"
#include "util/key_table.h"
#include "vkadf/adf.h"
#include "vkadf/build.h"
#include "vkadf/distance.h"
#include "vkadf/mesh.h"
#include "vkadf/reconstruct.h"

using namespace vkadf;

namespace {

Adf build(const DistanceOracle& oracle, Mode mode, int level, double error, bool surface = true,
          BuildStats* stats = nullptr, Gradients gradients = Gradients::oct16) {
    BuildParams params;
    params.mode = mode;
    params.gradients = gradients;
    params.max_level = level;
    params.max_error = error;
    params.surface = surface;
    auto adf = build_adf(oracle, params, stats);
    EXPECT_TRUE(adf.ok()) << (adf.ok() ? "" : adf.message());
    return adf.ok() ? std::move(adf.value()) : Adf{};
}

// The mean angle between the reconstruction's gradient and the sphere's normal on the sphere.
double sphere_normal_error_degrees(const Adf& adf, glm::dvec3 centre, double radius) {
    std::mt19937 rng(11);
    std::normal_distribution<double> normal;
    double sum = 0.0;
    const int n = 4000;
    for (int i = 0; i < n; ++i) {
        const glm::dvec3 dir = glm::normalize(glm::dvec3(normal(rng), normal(rng), normal(rng)));
        glm::vec3 g;
        sample(adf, glm::vec3(centre + radius * dir), &g);
        const double c = glm::dot(glm::normalize(glm::dvec3(g)), dir);
        sum += std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
    }
    return sum / n;
}

}  // namespace

TEST(Build, RejectsAbsurdParameters) {
    const auto sphere_oracle = test::sphere_oracle(glm::dvec3(0.0), 0.4);
    ASSERT_TRUE(sphere_oracle);
    const DistanceOracle& sphere = *sphere_oracle;
    for (auto [level, error] : std::vector<std::pair<int, double>>{
             {30, 1e-3}, {0, 1e-3}, {-1, 1e-3}, {8, 0.0}, {8, -1e-3}, {8, NAN}, {8, INFINITY}, {8, 2.0}}) {
        BuildParams params;
        params.max_level = level;
        params.max_error = error;
        auto adf = build_adf(sphere, params);
        ASSERT_FALSE(adf.ok()) << level << " " << error;
        EXPECT_NE(adf.message().find("max"), std::string::npos) << adf.message();
    }
}

TEST(Build, StopsAtTheMemoryBudgetWithAClearError) {
    const auto sphere_oracle = test::sphere_oracle(glm::dvec3(0.0), 0.4);
    ASSERT_TRUE(sphere_oracle);
    const DistanceOracle& sphere = *sphere_oracle;
    BuildParams params;
    params.max_level = 12;
    params.max_error = 1e-6;
    params.surface = false;
    params.max_memory_bytes = 8u << 20;
    auto adf = build_adf(sphere, params);
    ASSERT_FALSE(adf.ok());
    EXPECT_NE(adf.message().find("memory budget"), std::string::npos) << adf.message();
}

TEST(Build, ErrorBoundHoldsAtTheTestPointsOfEveryTestedLeaf) {
    const auto sphere_oracle = test::sphere_oracle(glm::dvec3(0.1, -0.2, 0.3), 0.4);
    ASSERT_TRUE(sphere_oracle);
    const DistanceOracle& sphere = *sphere_oracle;
    for (Mode mode : {Mode::trilinear, Mode::pseudo_tricubic, Mode::tricubic}) {
        const double max_error = 1e-3;
        const Adf adf = build(sphere, mode, 6, max_error);
        ASSERT_TRUE(validate(adf).ok());
        // Walk all leaves: every surface leaf above the max level meets the bound at the 27 points.
        std::size_t checked = 0;
        std::vector<std::pair<std::uint32_t, glm::ivec4>> stack{{0u, glm::ivec4(0, 0, 0, 0)}};  // node, origin+level
        while (!stack.empty()) {
            auto [node, cell] = stack.back();
            stack.pop_back();
            const std::uint32_t word = adf.nodes[node];
            const int level = cell.w;
            if (layout::file_node_type(word) == layout::FILE_NODE_INTERNAL) {
                for (int c = 0; c < 8; ++c)
                    stack.push_back({layout::file_node_payload(word) + c,
                                     glm::ivec4(2 * cell.x + (c & 1), 2 * cell.y + ((c >> 1) & 1),
                                                2 * cell.z + (c >> 2), level + 1)});
                continue;
            }
            if (layout::file_node_type(word) != layout::FILE_NODE_SURFACE || level == 6) continue;
            const CellSamples samples = cell_samples(adf, layout::file_node_payload(word));
            const float h = 1.0f / float(1 << level);
            for (int z = 0; z <= 4; ++z)
                for (int y = 0; y <= 4; ++y)
                    for (int x = 0; x <= 4; ++x) {
                        const bool frisken = x % 2 == 0 && y % 2 == 0 && z % 2 == 0;
                        const bool interior = x % 2 == 1 && y % 2 == 1 && z % 2 == 1;
                        if (!frisken && !interior) continue;
                        const glm::vec3 uvw = glm::vec3(x, y, z) * 0.25f;
                        const glm::dvec3 p = adf.root_min + adf.root_size *
                                                                (glm::dvec3(cell.x, cell.y, cell.z) + glm::dvec3(uvw)) *
                                                                double(h);
                        const double exact = sphere.query(p).distance / adf.root_size;
                        const double value = reconstruct(mode, samples, uvw, h).value;
                        EXPECT_LE(std::fabs(value - exact), max_error * 1.0001) << to_string(mode);
                        ++checked;
                    }
        }
        EXPECT_GT(checked, 100u);
    }
}

TEST(Build, CornersAreSharedBetweenLeaves) {
    const auto sphere_oracle = test::sphere_oracle(glm::dvec3(0.0), 0.4);
    ASSERT_TRUE(sphere_oracle);
    const DistanceOracle& sphere = *sphere_oracle;
    BuildStats stats;
    const Adf adf = build(sphere, Mode::pseudo_tricubic, 7, 1e-4, true, &stats);
    const double per_leaf = double(adf.corner_count()) / double(adf.leaf_count());
    EXPECT_LT(per_leaf, 1.82) << "corners per leaf";  // measured 1.766
    EXPECT_EQ(stats.corners, adf.corner_count());
    EXPECT_EQ(stats.cells, adf.nodes.size());
    EXPECT_EQ(stats.leaves, adf.leaf_count());
}

TEST(Build, FullAdfBoundsTheErrorEverywhere) {
    const auto sphere_oracle = test::sphere_oracle(glm::dvec3(0.0), 0.4);
    ASSERT_TRUE(sphere_oracle);
    const DistanceOracle& sphere = *sphere_oracle;
    const Adf adf = build(sphere, Mode::pseudo_tricubic, 6, 2e-3, false);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    double worst = 0.0;
    for (int i = 0; i < 5000; ++i) {
        const glm::dvec3 p = adf.root_min + adf.root_size * glm::dvec3(u(rng), u(rng), u(rng));
        worst = std::max(worst, std::fabs(sample(adf, glm::vec3(p)) - sphere.query(p).distance) / adf.root_size);
    }
    // Between test points the error may exceed the bound a little (DESIGN.md: ~1.6x near a
    // mesh's surface; the sphere's field is smooth).
    std::printf("full ADF, level 6, 2e-3: worst error at 5000 random points %.3f x the max error\n", worst / 2e-3);
    EXPECT_LT(worst, 1.2 * 2e-3);  // measured 0.916x
}

// Figure 6.4's measurement: a sphere (radius 0.4 of a unit root) at uniform level 4.
TEST(Build, PseudoTricubicSphereNormalsAreAHundredTimesBetterThanTrilinear) {
    const auto sphere_oracle = test::sphere_oracle(glm::dvec3(0.0), 0.4);
    ASSERT_TRUE(sphere_oracle);
    const DistanceOracle& sphere = *sphere_oracle;
    // max_error tiny: every cell near the surface is split down to the level: uniform level.
    // With fp16 gradients (the chapter's precision); oct16 gradients carry their own 0.32 deg
    // mean error, which sets a floor of about 0.12 deg here.
    const Adf tri = build(sphere, Mode::trilinear, 4, 1e-9);
    const Adf pseudo = build(sphere, Mode::pseudo_tricubic, 4, 1e-9, true, nullptr, Gradients::fp16);
    const Adf pseudo_oct = build(sphere, Mode::pseudo_tricubic, 4, 1e-9, true, nullptr, Gradients::oct16);
    const double e_tri = sphere_normal_error_degrees(tri, glm::dvec3(0.0), 0.4);
    const double e_pseudo = sphere_normal_error_degrees(pseudo, glm::dvec3(0.0), 0.4);
    const double e_oct = sphere_normal_error_degrees(pseudo_oct, glm::dvec3(0.0), 0.4);
    std::printf(
        "sphere level 4, mean normal error: trilinear %.3f deg, pseudo-tricubic %.4f deg with fp16 gradients "
        "(ratio %.0f), %.4f deg with oct16 (ratio %.0f)\n",
        e_tri, e_pseudo, e_tri / e_pseudo, e_oct, e_tri / e_oct);
    // Measured: trilinear 2.312 deg, pseudo-tricubic 0.0180 (fp16, ratio 129), 0.1160 (oct16, 20).
    EXPECT_LT(e_pseudo * 100.0, e_tri);
    EXPECT_LT(e_oct * 15.0, e_tri);
    EXPECT_LT(e_pseudo, 0.0234);
    EXPECT_LT(e_oct, 0.151);
}

TEST(Build, BunnyPseudoTricubicNeedsLessThanHalfTheCells) {
    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh.ok()) << mesh.message();
    auto oracle = DistanceOracle::create(mesh.value());
    ASSERT_TRUE(oracle.ok()) << oracle.message();
    const Adf tri = build(*oracle.value(), Mode::trilinear, 8, 1e-3);
    const Adf pseudo = build(*oracle.value(), Mode::pseudo_tricubic, 8, 1e-3);
    const double ratio = double(pseudo.nodes.size()) / double(tri.nodes.size());
    std::printf("bunny level 8, 1e-3: %zu trilinear, %zu pseudo-tricubic cells (ratio %.3f)\n", tri.nodes.size(),
                pseudo.nodes.size(), ratio);
    EXPECT_LT(ratio, 0.45);  // measured 0.437
    // The reference builder of DESIGN.md gets 78,577 and 34,209; oct16 gradients move a few
    // cells (measured 78,585 and 34,321).
    EXPECT_NEAR(double(tri.nodes.size()), 78577.0, 0.01 * 78577.0);
    EXPECT_NEAR(double(pseudo.nodes.size()), 34209.0, 0.01 * 34209.0);
}

TEST(Build, KeyTableFindsEveryKeyThroughParallelInsertsAndGrowth) {
    // The builder's cache of evaluated points: batches inserted on all threads, each growing
    // the table, must all be found with their values afterwards, and absent keys not.
    KeyTable table;
    std::vector<std::uint64_t> keys;
    std::uint32_t next = 0;
    for (std::size_t batch : {1u, 1000u, 5000u, 100000u}) {
        keys.clear();
        for (std::size_t i = 0; i < batch; ++i, ++next) keys.push_back(std::uint64_t(next) * 2654435761u + 7u);
        table.insert_all(keys, next - std::uint32_t(batch));
    }
    ASSERT_EQ(table.size(), next);
    for (std::uint32_t i = 0; i < next; ++i) ASSERT_EQ(table.find(std::uint64_t(i) * 2654435761u + 7u), i);
    EXPECT_EQ(table.find(8u), KeyTable::kNone);
    // One at a time (the GPU encoder): the first value stays.
    KeyTable single;
    for (std::uint32_t i = 0; i < 3000; ++i) EXPECT_TRUE(single.find_or_insert(i * 3u, i).second);
    const auto [value, inserted] = single.find_or_insert(300u, 42u);
    EXPECT_FALSE(inserted);
    EXPECT_EQ(value, 100u);
}

TEST(Build, SameAdfOnEveryRun) {
    // Queries, cache inserts and sorts run on all threads; the ADF must not depend on timing.
    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh.ok()) << mesh.message();
    auto oracle = DistanceOracle::create(*mesh, SignMethod::winding_number);
    ASSERT_TRUE(oracle.ok()) << oracle.message();
    const Adf first = build(**oracle, Mode::pseudo_tricubic, 6, 1e-3);
    for (int run = 0; run < 2; ++run) {
        const Adf again = build(**oracle, Mode::pseudo_tricubic, 6, 1e-3);
        EXPECT_EQ(again.nodes, first.nodes);
        EXPECT_EQ(again.leaf_corners, first.leaf_corners);
        EXPECT_EQ(again.corner_values, first.corner_values);
    }
}

// BuildParams::root_min/root_size: root_cube() of the bbox given explicitly builds the same ADF
// as the default; a larger cube is used as given (plan_scene_build grows each scene mesh's cube
// so that its finest cell is the merged build's); a cube that does not hold the mesh, or is not
// finite, is refused.
TEST(Build, AGivenRootCubeIsUsedAndMustHoldTheMesh) {
    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh.ok()) << mesh.message();
    auto oracle = DistanceOracle::create(*mesh, SignMethod::winding_number);
    ASSERT_TRUE(oracle.ok()) << oracle.message();
    BuildParams params;
    params.max_level = 5;
    auto own = build_adf(**oracle, params);
    ASSERT_TRUE(own) << own.message();
    root_cube(mesh->bbox_min, mesh->bbox_max, params.root_min, params.root_size);
    auto given = build_adf(**oracle, params);
    ASSERT_TRUE(given) << given.message();
    EXPECT_EQ(given->root_min, own->root_min);
    EXPECT_EQ(given->root_size, own->root_size);
    EXPECT_EQ(given->nodes, own->nodes);
    EXPECT_EQ(given->leaf_corners, own->leaf_corners);
    EXPECT_EQ(given->corner_values, own->corner_values);

    const double side = own->root_size;
    params.root_size = 1.5 * side;
    params.root_min = own->root_min - glm::dvec3(0.25 * side);
    auto larger = build_adf(**oracle, params);
    ASSERT_TRUE(larger) << larger.message();
    EXPECT_EQ(larger->root_min, params.root_min);
    EXPECT_EQ(larger->root_size, params.root_size);
    EXPECT_EQ(larger->bbox_min, own->bbox_min);
    EXPECT_TRUE(validate(*larger));
    // The surface is still where the mesh is: its vertices read about 0 (error bound plus the
    // reconstruction's slack of a coarse level).
    for (std::size_t v = 0; v < mesh->positions.size(); v += 97) {
        const double d = sample(*larger, mesh->positions[v]);  // world units
        EXPECT_LE(std::abs(d), 0.02 * side) << v;
    }

    params.root_min = own->root_min + glm::dvec3(0.1 * side, 0.0, 0.0);  // the bbox sticks out
    params.root_size = side;
    auto shifted = build_adf(**oracle, params);
    ASSERT_FALSE(shifted);
    EXPECT_EQ(shifted.error().kind, ErrorKind::invalid_argument);
    EXPECT_NE(shifted.message().find("root cube"), std::string::npos) << shifted.message();
    for (double bad : {-1.0, double(NAN), double(INFINITY)}) {
        params.root_min = own->root_min;
        params.root_size = bad;
        auto refused = build_adf(**oracle, params);
        ASSERT_FALSE(refused) << bad;
        EXPECT_NE(refused.message().find("root cube"), std::string::npos) << refused.message();
    }
}
