// The distance oracle and the exact ray caster: agreement with the exact reference distances of
// the shared meshes, signs, gradients, the fast winding number against the brute-force sum, and
// hand-made cases with known answers.
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <ostream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <sched.h>

#include <gtest/gtest.h>

#include "distance/closest_point.h"
#include "distance/oracle_internal.h"
#include "distance/winding_number.h"
#include "support.h"
#include "util/parallel.h"
#include "vkadf/distance.h"

namespace vkadf {
namespace {

struct Sample {
    glm::dvec3 p;
    double d;
};

// NAME.samples.bin: uint64 count, then float32 x, y, z, d records (../shared/bench/CONVENTIONS.md).
std::vector<Sample> read_samples(const std::string& name) {
    std::ifstream file(test::shared_dir() + "/reference/" + name + ".samples.bin", std::ios::binary);
    std::uint64_t count = 0;
    if (!file.read(reinterpret_cast<char*>(&count), sizeof count)) return {};
    std::vector<float> raw(4 * count);
    if (!file.read(reinterpret_cast<char*>(raw.data()), raw.size() * sizeof(float))) return {};
    std::vector<Sample> samples(count);
    for (std::size_t i = 0; i < count; ++i)
        samples[i] = {glm::dvec3(raw[4 * i], raw[4 * i + 1], raw[4 * i + 2]), raw[4 * i + 3]};
    return samples;
}

double diagonal(const Mesh& mesh) { return glm::length(glm::dvec3(mesh.bbox_max - mesh.bbox_min)); }

double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::unique_ptr<DistanceOracle> make_oracle(const std::string& name, SignMethod sign = SignMethod::automatic) {
    auto mesh = load_gltf(test::mesh_path(name));
    if (!mesh) {
        ADD_FAILURE() << mesh.message();
        return nullptr;
    }
    auto oracle = DistanceOracle::create(*mesh, sign);
    if (!oracle) {
        ADD_FAILURE() << oracle.message();
        return nullptr;
    }
    return std::move(oracle.value());
}

// ---------------------------------------------------------------------------------------------
// Agreement with the reference at all of its 100,000 points: |d| to 1.3x the largest difference
// measured (~2e-8 of the diagonal: the reference is float32), the sign everywhere on closed
// meshes and, on open ones, everywhere but at most 0.01% of the points (measured: none; the
// reference's sign is a coin toss where the winding number is ~0.5).

struct ReferenceCase {
    const char* name;
    bool closed;
    double bound;  // of the diagonal
};

// The case's name where GoogleTest prints the parameter (ctest's test names, failures) instead
// of the struct's bytes.
void PrintTo(const ReferenceCase& c, std::ostream* os) { *os << c.name; }

class Reference : public ::testing::TestWithParam<ReferenceCase> {};

TEST_P(Reference, AgreesWithExactDistances) {
    VKADF_REQUIRE_SHARED();
    const ReferenceCase& c = GetParam();
    auto oracle = make_oracle(c.name);
    ASSERT_TRUE(oracle);
    // The duck passes through itself (20 triangle pairs, checked exactly), so its automatic
    // sign is the winding number.
    const bool clean = c.closed && std::string(c.name) != "duck";
    EXPECT_EQ(oracle->sign_method(), clean ? SignMethod::pseudonormal : SignMethod::winding_number);
    const std::vector<Sample> all = read_samples(c.name);
    ASSERT_EQ(all.size(), 100000u);
    std::vector<glm::dvec3> points;
    std::vector<double> reference;
    for (const Sample& sample : all) {
        points.push_back(sample.p);
        reference.push_back(sample.d);
    }
    std::vector<DistanceSample> out(points.size());
    const auto start = std::chrono::steady_clock::now();
    oracle->query_many(points, out);
    const double elapsed = seconds_since(start);

    const double diag = diagonal(oracle->mesh());
    double worst = 0.0;
    std::size_t sign_errors = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
        const double error = std::abs(std::abs(out[i].distance) - std::abs(reference[i]));
        worst = std::max(worst, error);
        // A sign is only meaningful away from the surface (the reference is float32).
        const bool far = std::abs(reference[i]) > 1e-6 * diag;
        if (far && (out[i].distance < 0.0) != (reference[i] < 0.0)) ++sign_errors;
        ASSERT_TRUE(std::isfinite(out[i].distance)) << i;
        ASSERT_NEAR(glm::length(out[i].gradient), 1.0, 1e-9) << i;
    }
    const double fraction = double(sign_errors) / double(points.size());
    std::printf(
        "[ reference ] %-16s %6zu points  max ||d|-|d_ref||/diag %.2e  sign disagreements %zu (%.3f%%)  "
        "%.0f queries/s (%s, %u threads)\n",
        c.name, points.size(), worst / diag, sign_errors, 100.0 * fraction, points.size() / elapsed,
        to_string(oracle->sign_method()), hardware_threads());
    EXPECT_LE(worst, c.bound * diag);
    if (c.closed)
        EXPECT_EQ(sign_errors, 0u);
    else
        EXPECT_LE(fraction, 1e-4);  // reference/README.md: ~0.1-0.2% of points have w ~ 0.5
}

INSTANTIATE_TEST_SUITE_P(SharedMeshes, Reference,
                         // Measured max ||d| - |d_ref|| / diag in the comments.
                         ::testing::Values(ReferenceCase{"bunny", true, 1.96e-8},              // 1.51e-8
                                           ReferenceCase{"fandisk", true, 2.67e-8},            // 2.05e-8
                                           ReferenceCase{"turbine", true, 1.35e-8},            // 1.04e-8
                                           ReferenceCase{"duck", true, 1.52e-8},               // 1.17e-8
                                           ReferenceCase{"knot", true, 1.33e-8},               // 1.02e-8
                                           ReferenceCase{"teapot", false, 1.51e-8},            // 1.16e-8
                                           ReferenceCase{"suzanne", false, 2.12e-8},           // 1.63e-8
                                           ReferenceCase{"2CylinderEngine", false, 2.61e-8}),  // 2.01e-8
                         [](const auto& info) { return std::string(info.param.name); });

// Speed, the figure the ADF builder cares about: on all 100k samples with VKADF_BENCH=1, on 20k
// otherwise (to keep the suite fast): unsigned distance alone, the winding number alone, and
// the oracle with both.
TEST(DistanceSpeed, ReferenceSets) {
    VKADF_REQUIRE_SHARED();
    const char* bench = std::getenv("VKADF_BENCH");
    const std::size_t stride = bench && std::string(bench) == "1" ? 1 : 5;
    for (const char* name : {"bunny", "2CylinderEngine"}) {
        const std::vector<Sample> all = read_samples(name);
        ASSERT_EQ(all.size(), 100000u);
        std::vector<glm::dvec3> points;
        for (std::size_t i = 0; i < all.size(); i += stride) points.push_back(all[i].p);
        const double n = double(points.size());
        std::vector<DistanceSample> out(points.size());
        auto oracle = make_oracle(name, SignMethod::winding_number);
        ASSERT_TRUE(oracle);
        auto start = std::chrono::steady_clock::now();
        oracle->query_many(points, out);
        const double with_winding = seconds_since(start);

        const WindingNumber winding(oracle->mesh());
        std::vector<double> w(points.size());
        start = std::chrono::steady_clock::now();
        parallel_for(points.size(), 256, [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) w[i] = winding(points[i]);
        });
        const double winding_only = seconds_since(start);

        auto unsigned_oracle = create_distance_oracle(oracle->mesh(), SignMethod::winding_number, true);
        ASSERT_TRUE(unsigned_oracle) << unsigned_oracle.message();
        std::vector<DistanceSample> plain(points.size());
        start = std::chrono::steady_clock::now();
        (*unsigned_oracle)->query_many(points, plain);
        const double distance_only = seconds_since(start);
        for (std::size_t i = 0; i < points.size(); ++i) ASSERT_EQ(plain[i].distance, std::abs(out[i].distance));
        std::printf(
            "[ speed     ] %-16s %zu points, %u threads: distance only %.0f q/s, winding number alone "
            "%.0f q/s, distance + winding number %.0f q/s\n",
            name, points.size(), hardware_threads(), n / distance_only, n / winding_only, n / with_winding);
        EXPECT_GT(n / with_winding, 5e3);  // a floor far below what it does (~25k on the engine, 2 threads)
    }
}

// ---------------------------------------------------------------------------------------------
// Signs and gradients.

TEST(Distance, PseudonormalAndWindingNumberAgreeOnClosedMesh) {
    auto pseudo = make_oracle("bunny", SignMethod::pseudonormal);
    auto winding = make_oracle("bunny", SignMethod::winding_number);
    ASSERT_TRUE(pseudo && winding);
    EXPECT_EQ(winding->sign_method(), SignMethod::winding_number);
    const Mesh& mesh = pseudo->mesh();
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const glm::dvec3 lo = glm::dvec3(mesh.bbox_min) - 0.1 * glm::dvec3(mesh.bbox_max - mesh.bbox_min);
    const glm::dvec3 size = 1.2 * glm::dvec3(mesh.bbox_max - mesh.bbox_min);
    for (int i = 0; i < 3000; ++i) {
        const glm::dvec3 p = lo + glm::dvec3(u(rng), u(rng), u(rng)) * size;
        const DistanceSample a = pseudo->query(p), b = winding->query(p);
        EXPECT_EQ(a.distance, b.distance) << "at " << p.x << "," << p.y << "," << p.z;
    }
}

TEST(Distance, GradientMatchesFiniteDifferences) {
    VKADF_REQUIRE_SHARED();
    for (const char* name : {"bunny", "teapot"}) {
        SCOPED_TRACE(name);
        auto oracle = make_oracle(name);
        ASSERT_TRUE(oracle);
        const Mesh& mesh = oracle->mesh();
        const double diag = diagonal(mesh);
        const double h = 1e-6 * diag;
        std::mt19937 rng(11);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        int tested = 0, mismatched = 0;
        for (int i = 0; i < 2000; ++i) {
            const glm::dvec3 p = glm::dvec3(mesh.bbox_min) +
                                 glm::dvec3(u(rng), u(rng), u(rng)) * glm::dvec3(mesh.bbox_max - mesh.bbox_min);
            const DistanceSample s = oracle->query(p);
            EXPECT_NEAR(glm::length(s.gradient), 1.0, 1e-12);
            EXPECT_NEAR(glm::length(p - s.closest), std::abs(s.distance), 1e-9 * diag);
            if (std::abs(s.distance) < 1e-3 * diag) continue;  // away from the surface only
            glm::dvec3 fd;
            for (int k = 0; k < 3; ++k) {
                glm::dvec3 e(0.0);
                e[k] = h;
                fd[k] = (oracle->query(p + e).distance - oracle->query(p - e).distance) / (2 * h);
            }
            ++tested;
            // Central differences fail only where the step straddles the medial axis (a kink).
            if (glm::length(fd - s.gradient) > 1e-4) ++mismatched;
        }
        // Measured: 1,984 (bunny) and 1,986 (teapot) points tested, none mismatched.
        EXPECT_GT(tested, 1920);
        EXPECT_EQ(mismatched, 0) << mismatched << " of " << tested;
    }
}

TEST(Distance, WindingNumberFastMatchesExact) {
    VKADF_REQUIRE_SHARED();
    for (const char* name : {"bunny", "teapot", "suzanne"}) {
        SCOPED_TRACE(name);
        auto mesh = load_gltf(test::mesh_path(name));
        ASSERT_TRUE(mesh) << mesh.message();
        const WindingNumber winding(*mesh);
        std::mt19937 rng(5);
        std::uniform_real_distribution<double> u(-0.1, 1.1);
        double worst = 0.0;
        for (int i = 0; i < 1000; ++i) {
            const glm::dvec3 p = glm::dvec3(mesh->bbox_min) +
                                 glm::dvec3(u(rng), u(rng), u(rng)) * glm::dvec3(mesh->bbox_max - mesh->bbox_min);
            worst = std::max(worst, std::abs(winding(p) - winding.exact(p)));
        }
        std::printf("[ winding   ] %-8s max |w_fast - w_exact| = %.2e over 1000 points\n", name, worst);
        // Order-2 expansion (three terms) with beta = 2: ~1e-3 mean; worst measured 4.70e-3
        // (bunny), 4.06e-3 (teapot), 3.83e-3 (suzanne). Signs only depend on it where w is
        // that close to 0.5 (see the Reference tests).
        EXPECT_LT(worst, 6.1e-3);
    }
}

TEST(Distance, WindingNumberLeafProductMatchesPerTriangleSum) {
    // With beta so large that no cluster is accepted, the hierarchical value is the sum of the
    // leaves, each of one atan2 of a product of complex numbers, with the wraps of its argument
    // counted (leaf_sum); it must equal the per-triangle atan2 sum (exact()) to rounding, near
    // the surface (where single terms approach +-1/2 and products wrap) and away from it, and
    // in any units (the products are scaled by a power of two of the mesh's size).
    VKADF_REQUIRE_SHARED();
    for (const char* name : {"bunny", "2CylinderEngine"}) {
        for (double units : {1.0, 1e-6, 1e6}) {
            SCOPED_TRACE(std::string(name) + " x " + std::to_string(units));
            auto mesh = load_gltf(test::mesh_path(name));
            ASSERT_TRUE(mesh) << mesh.message();
            for (glm::vec3& p : mesh->positions) p *= float(units);
            mesh->bbox_min *= float(units);
            mesh->bbox_max *= float(units);
            const WindingNumber all_exact(*mesh, 1e30);
            std::mt19937 rng(3);
            std::uniform_real_distribution<double> u(0.0, 1.0);
            std::uniform_int_distribution<std::size_t> pick(0, mesh->triangles.size() - 1);
            const glm::dvec3 lo(mesh->bbox_min), extent = glm::dvec3(mesh->bbox_max) - lo;
            const double size = glm::length(extent);
            double worst = 0.0;
            for (int i = 0; i < 60; ++i) {
                glm::dvec3 p = lo + glm::dvec3(u(rng), u(rng), u(rng)) * extent;
                if (i % 2) {  // on a triangle's centroid, pushed off by 1e-6 .. 1e-2 of the size
                    const glm::uvec3 t = mesh->triangles[pick(rng)];
                    p = (glm::dvec3(mesh->positions[t.x]) + glm::dvec3(mesh->positions[t.y]) +
                         glm::dvec3(mesh->positions[t.z])) /
                            3.0 +
                        glm::dvec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5) * size *
                            std::pow(10.0, -2.0 - 4.0 * u(rng));
                }
                worst = std::max(worst, std::abs(all_exact(p) - all_exact.exact(p)));
            }
            EXPECT_LT(worst, 4.5e-14);  // measured 7.0e-15 (bunny), 3.5e-14 (2CylinderEngine), any units
        }
    }
}

TEST(Distance, CoarseWindingNumberStaysWithinTheSignMargin) {
    // WindingNumber::inside() trusts a coarse pass (clusters accepted at 1 radius, not 2) where
    // it lies more than 0.25 from 1/2. Its error against the exact sum, measured here on open,
    // messy and closed meshes, at random points of the bbox and just off the surface, where it
    // is largest, must stay well inside that margin.
    VKADF_REQUIRE_SHARED();
    for (const char* name : {"bunny", "teapot", "suzanne", "2CylinderEngine"}) {
        SCOPED_TRACE(name);
        auto mesh = load_gltf(test::mesh_path(name));
        ASSERT_TRUE(mesh) << mesh.message();
        const WindingNumber coarse(*mesh, 1.0), accurate(*mesh);
        std::mt19937 rng(9);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        std::uniform_int_distribution<std::size_t> pick(0, mesh->triangles.size() - 1);
        const double size = glm::length(glm::dvec3(mesh->bbox_max - mesh->bbox_min));
        double worst = 0.0;
        std::size_t disagree = 0, accurate_disagree = 0;
        for (int i = 0; i < 600; ++i) {
            glm::dvec3 p;
            if (i % 2 == 0) {
                p = glm::dvec3(mesh->bbox_min) +
                    glm::dvec3(u(rng), u(rng), u(rng)) * 1.2 * glm::dvec3(mesh->bbox_max - mesh->bbox_min) -
                    0.1 * glm::dvec3(mesh->bbox_max - mesh->bbox_min);
            } else {  // a point of a random triangle, pushed off it by up to 1% of the size
                const glm::uvec3 t = mesh->triangles[pick(rng)];
                double a = u(rng), b = u(rng);
                if (a + b > 1.0) a = 1.0 - a, b = 1.0 - b;
                const glm::dvec3 v0(mesh->positions[t.x]), v1(mesh->positions[t.y]), v2(mesh->positions[t.z]);
                const glm::dvec3 n = glm::cross(v1 - v0, v2 - v0);
                const double length = glm::length(n);
                p = v0 + a * (v1 - v0) + b * (v2 - v0) +
                    (length > 0.0 ? n / length : glm::dvec3(0.0)) * (u(rng) - 0.5) * 0.02 * size;
            }
            const double exact = coarse.exact(p);
            worst = std::max(worst, std::abs(coarse(p) - exact));
            disagree += accurate.inside(p) != (exact >= 0.5);
            accurate_disagree += (accurate(p) >= 0.5) != (exact >= 0.5);
        }
        std::printf(
            "[ winding   ] %-16s coarse (beta 1) max |w - w_exact| = %.3f over 600 points; inside() "
            "against the exact sign: %zu disagreements (the accurate pass alone: %zu)\n",
            name, worst, disagree, accurate_disagree);
        EXPECT_LT(worst, 0.3);
        // Where the accurate pass alone already disagrees, w is within its error of 1/2 (a
        // point on a double-covered or open part, where either sign is a distance of ~0);
        // the coarse pass must add no disagreement of its own.
        EXPECT_LE(disagree, accurate_disagree);
    }
}

TEST(Distance, BatchedWindingNumberMatchesOneByOneBitForBit) {
    // evaluate_many() and inside_many() walk the tree once for a batch of points; each point
    // must still get the bits of operator() and inside(), and query_many() those of query().
    // Points: compact clusters (as the builder's Morton-ordered runs, which share most nodes),
    // scattered ones (which share few), points just off the surface (where the accurate pass
    // runs) and mesh vertices (in the plane of their triangles: leaf_sum's det-0 case).
    VKADF_REQUIRE_SHARED();
    for (const char* name : {"2CylinderEngine", "teapot"}) {
        SCOPED_TRACE(name);
        auto oracle = make_oracle(name, SignMethod::winding_number);
        ASSERT_TRUE(oracle);
        const Mesh& mesh = oracle->mesh();
        const WindingNumber winding(mesh);
        std::mt19937 rng(17);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        std::uniform_int_distribution<std::size_t> pick_vertex(0, mesh.positions.size() - 1);
        const glm::dvec3 lo(mesh.bbox_min), extent = glm::dvec3(mesh.bbox_max) - lo;
        const double size = glm::length(extent);
        std::vector<glm::dvec3> points;
        for (int cluster = 0; cluster < 40; ++cluster) {
            const glm::dvec3 centre = glm::dvec3(mesh.positions[pick_vertex(rng)]);
            const double side = size * std::pow(10.0, -1.0 - 3.0 * u(rng));
            for (int i = 0; i < 70; ++i) points.push_back(centre + (glm::dvec3(u(rng), u(rng), u(rng)) - 0.5) * side);
        }
        for (int i = 0; i < 500; ++i) points.push_back(lo + glm::dvec3(u(rng), u(rng), u(rng)) * extent);
        for (int i = 0; i < 300; ++i) points.push_back(glm::dvec3(mesh.positions[pick_vertex(rng)]));

        std::vector<double> w(points.size());
        std::vector<std::uint8_t> inside(points.size());
        winding.evaluate_many(points, w);
        winding.inside_many(points, inside);
        std::size_t unsure = 0;
        for (std::size_t i = 0; i < points.size(); ++i) {
            ASSERT_EQ(std::bit_cast<std::uint64_t>(w[i]), std::bit_cast<std::uint64_t>(winding(points[i])))
                << "point " << i << ": " << w[i] << " against " << winding(points[i]);
            ASSERT_EQ(bool(inside[i]), winding.inside(points[i])) << "point " << i;
            unsure += std::abs(winding(points[i]) - 0.5) < 0.45;
        }
        EXPECT_GT(unsure, 50u);  // the accurate pass ran for some

        std::vector<DistanceSample> many(points.size());
        oracle->query_many(points, many);
        for (std::size_t i = 0; i < points.size(); ++i) {
            const DistanceSample one = oracle->query(points[i]);
            ASSERT_EQ(std::bit_cast<std::uint64_t>(many[i].distance), std::bit_cast<std::uint64_t>(one.distance)) << i;
            for (int k = 0; k < 3; ++k)
                ASSERT_EQ(std::bit_cast<std::uint64_t>(many[i].gradient[k]),
                          std::bit_cast<std::uint64_t>(one.gradient[k]))
                    << i;
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Hand-made cases with known answers.

Mesh unit_cube() {  // [0,1]^3, outward winding
    Mesh m;
    for (int i = 0; i < 8; ++i) m.positions.push_back(glm::vec3(i & 1, (i >> 1) & 1, (i >> 2) & 1));
    const unsigned quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[1], q[2]});
        m.triangles.push_back({q[0], q[2], q[3]});
    }
    m.bbox_min = glm::vec3(0.0f);
    m.bbox_max = glm::vec3(1.0f);
    m.source = "cube";
    return m;
}

TEST(Distance, UnitCubeKnownAnswers) {
    for (SignMethod method : {SignMethod::pseudonormal, SignMethod::winding_number}) {
        SCOPED_TRACE(to_string(method));
        auto oracle = DistanceOracle::create(unit_cube(), method);
        ASSERT_TRUE(oracle) << oracle.message();
        EXPECT_EQ((*oracle)->sign_method(), method);
        struct Case {
            glm::dvec3 p;
            double d;
            glm::dvec3 gradient;
        } cases[] = {
            {{0.5, 0.5, 0.5}, -0.5, {0, 0, 0}},  // centre: gradient not unique, not checked
            {{0.5, 0.5, 0.9}, -0.1, {0, 0, 1}},
            {{0.5, 0.5, 1.3}, 0.3, {0, 0, 1}},
            {{1.3, 0.5, 1.4}, 0.5, {0.6, 0, 0.8}},              // edge region
            {{-1, -2, -2}, 3, {-1 / 3.0, -2 / 3.0, -2 / 3.0}},  // vertex region
            {{0.5, 1.0, 0.5}, 0.0, {0, 1, 0}},                  // on a face: the pseudonormal
        };
        for (const Case& c : cases) {
            const DistanceSample s = (*oracle)->query(c.p);
            EXPECT_NEAR(s.distance, c.d, 1e-12);
            if (c.gradient != glm::dvec3(0.0)) {
                EXPECT_NEAR(glm::length(s.gradient - c.gradient), 0.0, 1e-12);
            }
        }
    }
}

TEST(Distance, ExactVertexAndEdgePointsOfClosedMesh) {
    // On an edge or vertex of the cube (distance 0) the gradient is its pseudonormal.
    auto oracle = DistanceOracle::create(unit_cube(), SignMethod::pseudonormal);
    ASSERT_TRUE(oracle) << oracle.message();
    const DistanceSample edge = (*oracle)->query({1.0, 0.5, 1.0});
    EXPECT_EQ(edge.distance, 0.0);
    EXPECT_NEAR(glm::length(edge.gradient - glm::dvec3(1, 0, 1) / std::sqrt(2.0)), 0.0, 1e-12);
    const DistanceSample corner = (*oracle)->query({1.0, 1.0, 1.0});
    EXPECT_NEAR(glm::length(corner.gradient - glm::dvec3(1, 1, 1) / std::sqrt(3.0)), 0.0, 1e-12);
    // Just inside a vertex and an edge, where a face-only test gets the sign wrong half the time.
    EXPECT_LT((*oracle)->query({0.999, 0.999, 0.999}).distance, 0.0);
    EXPECT_LT((*oracle)->query({0.999, 0.5, 0.9999}).distance, 0.0);
    EXPECT_GT((*oracle)->query({1.001, 0.5, 1.0001}).distance, 0.0);
}

TEST(Distance, PseudonormalRefusesOpenMesh) {
    Mesh open = unit_cube();
    open.triangles.pop_back();
    auto refused = DistanceOracle::create(open, SignMethod::pseudonormal);
    ASSERT_FALSE(refused);
    EXPECT_NE(refused.message().find("closed"), std::string::npos) << refused.message();
    auto automatic = DistanceOracle::create(open);
    ASSERT_TRUE(automatic) << automatic.message();
    EXPECT_EQ((*automatic)->sign_method(), SignMethod::winding_number);
    EXPECT_LT((*automatic)->query({0.5, 0.5, 0.5}).distance, 0.0);  // w = 5/6 with one face missing
}

TEST(Distance, InvalidMeshesFail) {
    Mesh empty;
    EXPECT_FALSE(DistanceOracle::create(empty));
    Mesh bad = unit_cube();
    bad.triangles[3].y = 99;
    auto r = DistanceOracle::create(bad);
    ASSERT_FALSE(r);
    EXPECT_NE(r.message().find("out of range"), std::string::npos) << r.message();
    Mesh nan = unit_cube();
    nan.positions[2].x = NAN;
    auto n = ExactRayCaster::create(nan);
    ASSERT_FALSE(n);
    EXPECT_NE(n.message().find("not finite"), std::string::npos) << n.message();
}

TEST(Distance, DegenerateTrianglesGiveNoNaN) {
    Mesh m = unit_cube();
    // Repeated vertex, collinear sliver, and a zero-length edge on top of the cube.
    m.positions.push_back({0.25f, 0.25f, 1.0f});
    m.positions.push_back({0.75f, 0.75f, 1.0f});
    const unsigned a = 8, b = 9;
    m.triangles.push_back({a, a, b});
    m.triangles.push_back({0, 1, 0});  // along a cube edge
    m.triangles.push_back({a, b, 7});  // collinear: (0.25,0.25,1), (0.75,0.75,1), (1,1,1)
    EXPECT_EQ(analyze_topology(m).degenerate_triangles, 3u);
    auto oracle = DistanceOracle::create(m);
    ASSERT_TRUE(oracle) << oracle.message();
    EXPECT_EQ((*oracle)->sign_method(), SignMethod::winding_number);
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-0.5, 1.5);
    for (int i = 0; i < 2000; ++i) {
        glm::dvec3 p(u(rng), u(rng), u(rng));
        if (i % 4 == 0) p.z = 1.0;  // in the plane of the degenerate triangles
        const DistanceSample s = (*oracle)->query(p);
        ASSERT_TRUE(std::isfinite(s.distance) && std::isfinite(s.gradient.x) && std::isfinite(s.gradient.y) &&
                    std::isfinite(s.gradient.z));
        ASSERT_NEAR(glm::length(s.gradient), 1.0, 1e-9);
    }
    const double inside = (*oracle)->query({0.5, 0.5, 0.5}).distance;
    EXPECT_NEAR(inside, -0.5, 1e-12);
}

TEST(ClosestPoint, FeaturesOfATriangle) {
    const glm::dvec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
    auto r = closest_point_on_triangle({0.2, 0.2, 1}, a, b, c);
    EXPECT_EQ(r.feature, Feature::face);
    EXPECT_NEAR(r.distance2, 1.0, 1e-15);
    r = closest_point_on_triangle({0.5, -1, 0}, a, b, c);
    EXPECT_EQ(r.feature, Feature::edge);
    EXPECT_EQ(r.index, 0);
    r = closest_point_on_triangle({1, 1, 0}, a, b, c);
    EXPECT_EQ(r.feature, Feature::edge);
    EXPECT_EQ(r.index, 1);
    EXPECT_NEAR(glm::length(r.point - glm::dvec3(0.5, 0.5, 0)), 0.0, 1e-15);
    r = closest_point_on_triangle({-1, 0.5, 0}, a, b, c);
    EXPECT_EQ(r.feature, Feature::edge);
    EXPECT_EQ(r.index, 2);
    r = closest_point_on_triangle({2, -1, 3}, a, b, c);
    EXPECT_EQ(r.feature, Feature::vertex);
    EXPECT_EQ(r.index, 1);
    // Degenerate: a point and a segment.
    r = closest_point_on_triangle({0, 0, 1}, a, a, a);
    EXPECT_EQ(r.distance2, 1.0);
    r = closest_point_on_triangle({0.5, 1, 0}, a, b, b);
    EXPECT_NEAR(r.distance2, 1.0, 1e-15);
    EXPECT_FALSE(std::isnan(r.point.x));
}

TEST(ClosestPoint, TriangleWindingNumber) {
    // A triangle seen from its normal side straight on covers less than a hemisphere, > 0
    // from the back (inside), and 0 in its plane or when degenerate.
    const glm::dvec3 a(-1, -1, 0), b(1, -1, 0), c(0, 1, 0);
    EXPECT_GT(triangle_winding_number({0, 0, -1}, a, b, c), 0.0);
    EXPECT_LT(triangle_winding_number({0, 0, 1}, a, b, c), 0.0);
    EXPECT_NEAR(triangle_winding_number({0, 0, -1e-9}, a, b, c), 0.5, 1e-8);  // hemisphere
    EXPECT_EQ(triangle_winding_number({5, 0, 0}, a, b, c), 0.0);
    EXPECT_EQ(triangle_winding_number({0, 0, 1}, a, a, b), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Exact ray caster.

TEST(ExactRayCaster, UnitCubeKnownHits) {
    auto caster = ExactRayCaster::create(unit_cube());
    ASSERT_TRUE(caster) << caster.message();
    // From +z towards -z, direction not normalized: t is along the unit direction.
    ExactHit hit = (*caster)->intersect({0.3f, 0.6f, 5.0f}, {0.0f, 0.0f, -2.0f});
    EXPECT_NEAR(hit.t, 4.0f, 1e-6f);
    EXPECT_NEAR(glm::length(hit.normal - glm::vec3(0, 0, 1)), 0.0f, 1e-6f);
    EXPECT_LT(hit.triangle, 12u);
    // Diagonal ray onto the x = 0 face.
    hit = (*caster)->intersect({-1.0f, 0.5f, -0.5f}, {1.0f, 0.0f, 1.0f});
    EXPECT_NEAR(hit.t, std::sqrt(2.0f), 1e-6f);
    EXPECT_NEAR(glm::length(hit.normal - glm::vec3(-1, 0, 0)), 0.0f, 1e-6f);
    // From inside: the back side counts, and the normal is still the outward one.
    hit = (*caster)->intersect({0.5f, 0.5f, 0.5f}, {0.0f, 1.0f, 0.0f});
    EXPECT_NEAR(hit.t, 0.5f, 1e-6f);
    EXPECT_NEAR(glm::length(hit.normal - glm::vec3(0, 1, 0)), 0.0f, 1e-6f);
    // Misses.
    hit = (*caster)->intersect({0.5f, 0.5f, 3.0f}, {0.0f, 0.0f, 1.0f});
    EXPECT_TRUE(std::isinf(hit.t));
    EXPECT_EQ(hit.normal, glm::vec3(0.0f));
    EXPECT_EQ(hit.triangle, ~0u);
    hit = (*caster)->intersect({0.5f, 0.5f, 3.0f}, {0.0f, 0.0f, 0.0f});
    EXPECT_TRUE(std::isinf(hit.t));
}

// The pool's size follows the CPUs the process may use (taskset, a cpuset), not the machine's:
// pinned to one CPU, vkadf runs no worker thread (scripts/fuzz.sh --ci depends on it).
TEST(Parallel, HardwareThreadsAreTheAllowedCpus) {
    cpu_set_t before;
    ASSERT_EQ(sched_getaffinity(0, sizeof before, &before), 0);
    EXPECT_EQ(hardware_threads(), unsigned(CPU_COUNT(&before)));
    int first = 0;
    while (!CPU_ISSET(first, &before)) ++first;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(first, &one);
    ASSERT_EQ(sched_setaffinity(0, sizeof one, &one), 0);
    const unsigned pinned = hardware_threads();
    ASSERT_EQ(sched_setaffinity(0, sizeof before, &before), 0);
    EXPECT_EQ(pinned, 1u);
}

TEST(ExactRayCaster, ConcurrentCallsAgreeWithSerial) {
    auto caster = ExactRayCaster::create(unit_cube());
    ASSERT_TRUE(caster) << caster.message();
    const int n = 20000;
    std::vector<glm::vec3> origins(n), directions(n);
    std::mt19937 rng(2);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (int i = 0; i < n; ++i) {
        origins[i] = glm::vec3(0.5f) + 3.0f * glm::vec3(u(rng), u(rng), u(rng));
        directions[i] = glm::vec3(0.5f) + 0.4f * glm::vec3(u(rng), u(rng), u(rng)) - origins[i];
    }
    std::vector<ExactHit> serial(n), parallel(n);
    for (int i = 0; i < n; ++i) serial[i] = (*caster)->intersect(origins[i], directions[i]);
    parallel_for(n, 64, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) parallel[i] = (*caster)->intersect(origins[i], directions[i]);
    });
    int hits = 0;
    for (int i = 0; i < n; ++i) {
        ASSERT_EQ(serial[i].t, parallel[i].t);
        ASSERT_EQ(serial[i].triangle, parallel[i].triangle);
        // Every ray aims into the cube, so it hits, and the hit is on the cube's surface.
        if (std::isfinite(serial[i].t)) {
            ++hits;
            const glm::vec3 p = origins[i] + serial[i].t * glm::normalize(directions[i]);
            const float face = std::min({p.x, p.y, p.z, 1 - p.x, 1 - p.y, 1 - p.z});
            EXPECT_NEAR(face, 0.0f, 1e-5f);
        }
    }
    EXPECT_EQ(hits, n);
}

TEST(ExactRayCaster, AgreesWithOracleOnSharedMesh) {
    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh) << mesh.message();
    auto caster = ExactRayCaster::create(*mesh);
    auto oracle = DistanceOracle::create(*mesh);
    ASSERT_TRUE(caster && oracle);
    const glm::vec3 center = 0.5f * (mesh->bbox_min + mesh->bbox_max);
    const float diag = glm::length(mesh->bbox_max - mesh->bbox_min);
    std::mt19937 rng(4);
    std::normal_distribution<float> g;
    int hits = 0;
    for (int i = 0; i < 500; ++i) {
        const glm::vec3 eye = center + diag * glm::normalize(glm::vec3(g(rng), g(rng), g(rng)));
        const glm::vec3 target = center + 0.2f * diag * glm::vec3(g(rng), g(rng), g(rng));
        const ExactHit hit = (*caster)->intersect(eye, target - eye);
        if (!std::isfinite(hit.t)) continue;
        ++hits;
        const glm::vec3 p = eye + hit.t * glm::normalize(target - eye);
        // The hit lies on the surface, and a ray from outside hits a front face first.
        EXPECT_NEAR((*oracle)->query(glm::dvec3(p)).distance, 0.0, 2.2e-7 * diag);  // measured 1.69e-7
        EXPECT_LT(glm::dot(hit.normal, target - eye), 0.0f);
        // The distance from the eye is a lower bound of the hit distance.
        EXPECT_LE(std::abs((*oracle)->query(glm::dvec3(eye)).distance), hit.t * (1 + 1e-6));
    }
    EXPECT_GT(hits, 240);  // measured 247 of 500
}

}  // namespace
}  // namespace vkadf
