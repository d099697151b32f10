// The GPU against the C++ reference, on lavapipe, with the validation layer (synchronization
// validation on) watching: the shader's reconstruction equals the reference at random points
// in real cells, and a traced bunny matches exact ray casting of the mesh.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include "format/octree.h"
#include "gpu/context_internal.h"
#include "gpu/probe.h"
#include "shaders/layout.h"
#include "support.h"
#include "vkadf/adf.h"
#include "vkadf/build.h"
#include "vkadf/exact_render.h"
#include "vkadf/offscreen.h"
#include "vkadf/tracer.h"

using namespace vkadf;

namespace {

Adf build_mesh_adf(const std::string& name, Mode mode, int level, double error,
                   std::unique_ptr<DistanceOracle>* keep = nullptr, Gradients gradients = Gradients::oct16) {
    BuildParams params;
    params.mode = mode;
    params.max_level = level;
    params.max_error = error;
    params.gradients = gradients;
    return test::build_mesh_adf(test::mesh_path(name), params, keep);
}

double angle_degrees(glm::vec3 a, glm::vec3 b) {
    return std::atan2(double(glm::length(glm::cross(a, b))), double(glm::dot(a, b))) * 180.0 / M_PI;
}

double percentile(std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size())));
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    return v[k];
}

// A frame against exact ray casting: compare_frames' scores, and the median normal angle (the
// mean is mostly the few pixels at creases, where every scheme is off alike; the median is
// the smooth parts, where a trilinear reconstruction's facets show).
struct Scores {
    FrameComparison c;
    double normal_median = 0.0;
};

Scores score(const Frame& frame, const Frame& exact, double diag) {
    Scores s;
    auto c = compare_frames(frame, exact, diag);
    EXPECT_TRUE(c.ok()) << c.message();
    if (c) s.c = c.value();
    std::vector<double> angles;
    for (std::size_t p = 0; p < frame.depth.size(); ++p)
        if (std::isfinite(frame.depth[p]) && std::isfinite(exact.depth[p]))
            angles.push_back(angle_degrees(frame.normal[p], exact.normal[p]));
    s.normal_median = percentile(angles, 0.5);
    return s;
}

// The tracer adds no error of its own, pixel by pixel: at every pixel it hits, its normal
// against the C++ reference gradient (sample()) at the same hit point, from its depth.
struct NormalAgreement {
    std::size_t pixels = 0;
    double mean = 0.0, p99 = 0.0, p999 = 0.0, max = 0.0;  // degrees
    std::size_t over_one = 0;                             // pixels off by more than 1 degree
};

NormalAgreement normals_against_reference(const Adf& adf, const Frame& frame, const Camera& camera) {
    const RayFrame rays = ray_frame(camera, frame.width, frame.height);
    std::vector<double> angles;
    for (int j = 0; j < frame.height; ++j)
        for (int i = 0; i < frame.width; ++i) {
            const std::size_t p = std::size_t(j) * frame.width + i;
            if (!std::isfinite(frame.depth[p])) continue;
            const glm::vec3 hit = rays.origin + frame.depth[p] * ray_direction(rays, i, j, frame.width, frame.height);
            glm::vec3 g;
            sample(adf, hit, &g);
            angles.push_back(angle_degrees(glm::normalize(g), frame.normal[p]));
        }
    NormalAgreement a;
    a.pixels = angles.size();
    for (double x : angles) a.mean += x / double(angles.size());
    a.p99 = percentile(angles, 0.99);
    a.p999 = percentile(angles, 0.999);
    for (double x : angles) a.over_one += x > 1.0;
    a.max = percentile(angles, 1.0);
    return a;
}

// Renders `adf` offscreen from orbit:30,20,1.6 and exact ray casting of `mesh` from there.
Result<std::pair<Frame, Frame>> render_with_exact(Context& context, OffscreenRenderer& renderer, const Adf& adf,
                                                  const Mesh& mesh, int size) {
    const Camera camera = orbit_camera(*parse_orbit("orbit:30,20,1.6"), adf.bbox_min, adf.bbox_max);
    auto gpu = upload_adf(context, adf);
    if (!gpu) return gpu.error();
    GpuAdf gpu_adf = gpu.value();
    auto frame = renderer.render(gpu_adf, camera, TraceOptions{});
    destroy_gpu_adf(context, gpu_adf);
    if (!frame) return frame.error();
    auto caster = ExactRayCaster::create(mesh);
    if (!caster) return caster.error();
    auto exact = render_exact(*caster.value(), camera, size, size);
    if (!exact) return exact.error();
    return std::make_pair(std::move(frame.value()), std::move(exact.value()));
}

Result<FrameComparison> render_against_exact(Context& context, OffscreenRenderer& renderer, const Adf& adf,
                                             const Mesh& mesh, int size) {
    auto frames = render_with_exact(context, renderer, adf, mesh, size);
    if (!frames) return frames.error();
    return compare_frames(frames->first, frames->second, glm::length(adf.bbox_max - adf.bbox_min));
}

// Random points strictly inside random leaves of one file node type (away from faces, where the float
// arithmetic of a descent could legitimately pick the neighbour).
std::vector<glm::vec3> points_in_leaves(const Adf& adf, std::size_t count, std::uint32_t type) {
    std::mt19937 rng(42);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<glm::vec3> points;
    while (points.size() < count) {
        const glm::vec3 local(u(rng), u(rng), u(rng));
        const LeafLookup cell = find_leaf(adf, local);
        if (glm::any(glm::lessThan(cell.uvw, glm::vec3(0.02f))) ||
            glm::any(glm::greaterThan(cell.uvw, glm::vec3(0.98f))))
            continue;
        if (cell.type != type) continue;
        points.push_back(glm::vec3(adf.root_min) + local * float(adf.root_size));
    }
    return points;
}

}  // namespace

TEST(Gpu, ShaderReconstructionEqualsTheReferenceForEveryScheme) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    // Bounds at 1.3x what was measured (in the comments; the value relative to the cell side,
    // the gradient's difference as a vector of the world gradient's length, ~1). The trilinear
    // value is the same float operations on both sides: exact.
    struct Variant {
        Mode mode;
        Gradients gradients;
        double value_bound, gradient_bound;
    };
    // Empty leaves: 9.4e-7 and 1.5e-6 at most over the schemes, measured.
    constexpr double kEmptyValueBound = 1.22e-6, kEmptyGradientBound = 2.0e-6;
    for (Variant variant : {Variant{Mode::trilinear, Gradients::oct16, 0.0, 0.0},              // 0, 0
                            Variant{Mode::pseudo_tricubic, Gradients::oct16, 5.0e-7, 1.1e-6},  // 3.8e-7, 8.4e-7
                            Variant{Mode::tricubic, Gradients::oct16, 5.0e-7, 6.7e-7},         // 3.8e-7, 5.1e-7
                            Variant{Mode::trilinear_normals, Gradients::oct16, 0.0, 1.7e-7},   // 0, 1.3e-7
                            Variant{Mode::pseudo_tricubic, Gradients::fp16, 6.1e-7, 8.6e-7},   // 4.7e-7, 6.6e-7
                            Variant{Mode::tricubic, Gradients::fp16, 5.0e-7, 8.6e-7}}) {       // 3.8e-7, 6.6e-7
        const Mode mode = variant.mode;
        const Adf adf = build_mesh_adf("bunny", mode, 7, 1e-3, nullptr, variant.gradients);
        std::vector<glm::vec3> points = points_in_leaves(adf, 12000, layout::FILE_NODE_SURFACE);
        for (const glm::vec3& p : points_in_leaves(adf, 6000, layout::FILE_NODE_EMPTY)) points.push_back(p);
        auto gpu = upload_adf(*context, adf);
        ASSERT_TRUE(gpu.ok()) << gpu.message();
        GpuAdf gpu_adf = gpu.value();
        auto probed = probe_field(*context, gpu_adf, points);
        destroy_gpu_adf(*context, gpu_adf);
        ASSERT_TRUE(probed.ok()) << probed.message();
        // Surface leaves and empty ones apart: the empty leaves are the coarse cells far from the
        // surface that only occlusion, shadows and queries read.
        double worst_value = 0.0, worst_gradient = 0.0, worst_value_empty = 0.0, worst_gradient_empty = 0.0;
        std::size_t other_leaf = 0, empty = 0;
        for (std::size_t i = 0; i < points.size(); ++i) {
            const glm::vec3 local = (points[i] - glm::vec3(adf.root_min)) / float(adf.root_size);
            const LeafLookup cell = find_leaf(adf, local);
            other_leaf += glm::uvec4(std::uint32_t(cell.level), cell.cell) != probed->leaf_cells[i];
            glm::vec3 g;
            const float value = sample(adf, points[i], &g);
            const double h = cell.size * adf.root_size;  // world cell side
            const double value_error = std::fabs(value - probed->values[i].x) / h;
            const double gradient_error =
                glm::length(g - glm::vec3(probed->values[i].y, probed->values[i].z, probed->values[i].w));
            const bool in_empty = cell.type == layout::FILE_NODE_EMPTY;
            empty += in_empty;
            double& v = in_empty ? worst_value_empty : worst_value;
            double& d = in_empty ? worst_gradient_empty : worst_gradient;
            v = std::max(v, value_error);
            d = std::max(d, gradient_error);
        }
        std::printf(
            "%s (%s gradients): %zu points, max |GPU - C++| %.2g of the cell size, gradient %.2g; in the %zu "
            "in empty leaves %.2g, %.2g\n",
            to_string(mode), to_string(variant.gradients), points.size() - empty, worst_value, worst_gradient, empty,
            worst_value_empty, worst_gradient_empty);
        EXPECT_EQ(empty, 6000u);
        EXPECT_LE(worst_value_empty, kEmptyValueBound) << to_string(mode) << " " << to_string(variant.gradients);
        EXPECT_LE(worst_gradient_empty, kEmptyGradientBound) << to_string(mode) << " " << to_string(variant.gradients);
        EXPECT_EQ(other_leaf, 0u) << to_string(mode);
        EXPECT_LE(worst_value, variant.value_bound) << to_string(mode) << " " << to_string(variant.gradients);
        EXPECT_LE(worst_gradient, variant.gradient_bound) << to_string(mode) << " " << to_string(variant.gradients);
    }
    test::expect_validation_clean(*context);
}

// The acceptance render of the core pipeline: bunny, pseudo-tricubic, level 8, error 1e-3,
// orbit:30,20,1.6, 512x512, against exact ray casting. The bounds are 1.3x what is measured,
// and they tell the schemes apart: the same cells and corners reconstructed trilinearly (what
// the tracer would show if its pseudo-tricubic value fell back to trilinear) fail every one of
// them, and the trilinear ADF of the same max error, with 2.3x the cells, fails some. The
// tracer's normals equal the C++ reference gradient at its own hit points, pixel by pixel.
TEST(Gpu, BunnyRenderMatchesExactRayCasting) {
    std::unique_ptr<DistanceOracle> oracle;
    const Adf adf = build_mesh_adf("bunny", Mode::pseudo_tricubic, 8, 1e-3, &oracle);
    Adf as_trilinear = adf;  // the same corners (f and gradient): trilinear distance, smooth normals
    as_trilinear.mode = Mode::trilinear_normals;
    const Adf trilinear = build_mesh_adf("bunny", Mode::trilinear, 8, 1e-3);
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    const int size = 512;
    const Camera camera = orbit_camera(*parse_orbit("orbit:30,20,1.6"), adf.bbox_min, adf.bbox_max);
    const double diag = glm::length(adf.bbox_max - adf.bbox_min);
    Frame rendered;
    Scores scores[3];  // pseudo-tricubic, the same ADF as trilinear, the trilinear ADF
    {
        test::Offscreen rig = test::offscreen(*context, size, size);
        ASSERT_TRUE(rig.renderer);
        const Adf* adfs[3] = {&adf, &as_trilinear, &trilinear};
        for (int k = 0; k < 3; ++k) {
            auto frames = render_with_exact(*context, *rig.renderer, *adfs[k], oracle->mesh(), size);
            ASSERT_TRUE(frames.ok()) << frames.message();
            scores[k] = score(frames->first, frames->second, diag);
            if (k == 0) rendered = std::move(frames->first);
        }
    }
    const char* names[3] = {"pseudo-tricubic", "its cells trilinear", "trilinear ADF"};
    for (int k = 0; k < 3; ++k)
        std::printf(
            "bunny %-19s vs exact: hit/miss %.3g, depth median %.3g p99 %.3g, normal mean %.3g median %.3g "
            "p99 %.3g deg\n",
            names[k], scores[k].c.hit_miss_disagreement, scores[k].c.depth_error_median, scores[k].c.depth_error_p99,
            scores[k].c.normal_angle_mean, scores[k].normal_median, scores[k].c.normal_angle_p99);
    // Measured: pseudo-tricubic / its cells trilinear / the trilinear ADF.
    struct Bound {
        const char* what;
        double (*get)(const Scores&);
        double bound;
    };
    const Bound bounds[] = {
        {"hit/miss", [](const Scores& x) { return x.c.hit_miss_disagreement; }, 5.6e-4},  // 4.31e-4 / 1.17e-3 / 5.76e-4
        {"depth median", [](const Scores& x) { return x.c.depth_error_median; },
         1.31e-4},                                                                     // 1.01e-4 / 3.27e-4 / 1.37e-4
        {"depth p99", [](const Scores& x) { return x.c.depth_error_p99; }, 1.63e-3},   // 1.25e-3 / 3.70e-3 / 1.31e-3
        {"normal mean", [](const Scores& x) { return x.c.normal_angle_mean; }, 4.16},  // 3.20 / 4.59 / 3.31 deg
        {"normal median", [](const Scores& x) { return x.normal_median; }, 3.0},       // 2.31 / 3.36 / 2.38 deg
    };
    std::size_t trilinear_fails = 0;
    for (const Bound& b : bounds) {
        EXPECT_LT(b.get(scores[0]), b.bound) << b.what;
        EXPECT_GE(b.get(scores[1]), b.bound) << b.what << ": trilinear reconstruction passes the bound";
        trilinear_fails += b.get(scores[2]) >= b.bound;
    }
    EXPECT_GE(trilinear_fails, 2u) << "the trilinear ADF passes the pseudo-tricubic bounds";

    // Pixel by pixel. Measured: 48,666 pixels hit; mean 0.0099 deg, p99 0.0010 deg; 101 pixels
    // above 1 deg (up to 30 deg), where the C++ descent of the tracer's hit point (from its
    // float depth) lands in the neighbouring leaf across a face, whose gradient differs.
    const NormalAgreement a = normals_against_reference(adf, rendered, camera);
    std::printf(
        "rendered normal vs the C++ gradient at the same hit: %zu pixels, mean %.4f p99 %.4f p999 %.3f max %.3g "
        "deg, %zu above 1 deg\n",
        a.pixels, a.mean, a.p99, a.p999, a.max, a.over_one);
    EXPECT_GT(a.pixels, 47000u);
    EXPECT_LT(a.mean, 0.013);
    EXPECT_LT(a.p99, 0.0013);
    EXPECT_LE(a.over_one, 110u);
}

// Each scheme and gradient format goes through its own code in the tracer (its per-cell form,
// its hit normal, the corner fetch of its slots): each renders the bunny like exact ray casting,
// within 1.3x of what it measured, and its normals equal the C++ reference's pixel by pixel.
TEST(Gpu, EverySchemeAndGradientFormatRendersLikeExactRayCasting) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    const int size = 128;
    test::Offscreen rig = test::offscreen(*context, size, size);
    ASSERT_TRUE(rig.renderer);
    struct Variant {
        Mode mode;
        Gradients gradients;
        // Bounds: hit/miss (fraction of the 16,384 pixels), depth p99 (of the diagonal), normal
        // mean (degrees) against exact ray casting; the normals' p99 against the C++ gradient.
        double hit_miss, depth_p99, normal_mean, reference_p99;
    };
    // Measured at level 7: hit/miss, depth p99, normal mean, p99 against the C++ gradient
    // (over ~3,040 hit pixels, of which 3-8 are above 1 degree: hits across a leaf face).
    for (Variant variant :
         {Variant{Mode::trilinear, Gradients::oct16, 8.0e-4, 1.68e-3, 4.51, 6.6e-4},  // 6.1e-4 1.29e-3 3.47 5.1e-4
          Variant{Mode::trilinear_normals, Gradients::oct16, 8.0e-4, 1.68e-3, 4.59,
                  1.13e-3},  // 6.1e-4 1.29e-3 3.53 8.7e-4
          Variant{Mode::pseudo_tricubic, Gradients::oct16, 4.8e-4, 1.57e-3, 4.04,
                  1.23e-3},  // 3.7e-4 1.21e-3 3.11 9.4e-4
          Variant{Mode::pseudo_tricubic, Gradients::fp16, 4.8e-4, 1.53e-3, 4.08,
                  1.09e-3},                                                             // 3.7e-4 1.18e-3 3.14 8.4e-4
          Variant{Mode::tricubic, Gradients::oct16, 4.8e-4, 1.52e-3, 3.90, 1.22e-3},    // 3.7e-4 1.17e-3 3.00 9.4e-4
          Variant{Mode::tricubic, Gradients::fp16, 4.8e-4, 1.51e-3, 3.94, 1.09e-3}}) {  // 3.7e-4 1.16e-3 3.03 8.4e-4
        std::unique_ptr<DistanceOracle> oracle;
        const Adf adf = build_mesh_adf("bunny", variant.mode, 7, 1e-3, &oracle, variant.gradients);
        auto frames = render_with_exact(*context, *rig.renderer, adf, oracle->mesh(), size);
        ASSERT_TRUE(frames.ok()) << to_string(variant.mode) << ": " << frames.message();
        auto c = compare_frames(frames->first, frames->second, glm::length(adf.bbox_max - adf.bbox_min));
        ASSERT_TRUE(c.ok()) << c.message();
        const Camera camera = orbit_camera(*parse_orbit("orbit:30,20,1.6"), adf.bbox_min, adf.bbox_max);
        const NormalAgreement a = normals_against_reference(adf, frames->first, camera);
        std::printf(
            "%-18s %s: hit/miss %.3g, depth p99 %.3g, normal mean %.2f deg; against the C++ gradient: %zu "
            "pixels, mean %.3g p99 %.3g deg, %zu above 1 deg\n",
            to_string(variant.mode), to_string(variant.gradients), c->hit_miss_disagreement, c->depth_error_p99,
            c->normal_angle_mean, a.pixels, a.mean, a.p99, a.over_one);
        const std::string what = std::string(to_string(variant.mode)) + " " + to_string(variant.gradients);
        EXPECT_LT(c->hit_miss_disagreement, variant.hit_miss) << what;
        EXPECT_LT(c->depth_error_p99, variant.depth_p99) << what;
        EXPECT_LT(c->normal_angle_mean, variant.normal_mean) << what;
        EXPECT_LT(a.p99, variant.reference_p99) << what;
    }
    rig.renderer.reset();
    rig.tracer.reset();
}

// Every shared mesh builds and renders, and shows up where the exact render does.
TEST(Gpu, EverySharedMeshBuildsAndRenders) {
    VKADF_REQUIRE_SHARED();
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    const int size = 96;
    test::Offscreen rig = test::offscreen(*context, size, size);
    ASSERT_TRUE(rig.renderer);
    struct Case {
        const char* name;
        // Bounds at 1.3x the measured hit/miss (of the 9,216 pixels), depth p99 (of the
        // diagonal) and normal mean (degrees); pixels hit in both a few % below the measured.
        double hit_miss, depth_p99, normal_mean;
        std::size_t both_hit;
    };
    // Measured (level 6, 2e-3): hit/miss, depth p99, normal mean, pixels hit in both.
    for (const Case& m : {Case{"bunny", 1.28e-3, 3.0e-3, 6.1, 1658},                 // 9.77e-4 2.30e-3 4.69 1710
                          Case{"teapot", 1.42e-3, 1.30e-2, 6.96, 1154},              // 1.09e-3 9.96e-3 5.35 1190
                          Case{"fandisk", 1.28e-3, 4.24e-3, 4.6, 1572},              // 9.77e-4 3.26e-3 3.54 1621
                          Case{"turbine", 1.28e-3, 5.49e-3, 5.4, 1238},              // 9.77e-4 4.22e-3 4.15 1277
                          Case{"duck", 9.9e-4, 3.84e-3, 5.46, 1876},                 // 7.60e-4 2.95e-3 4.20 1935
                          Case{"suzanne", 1.55e-3, 6.42e-3, 7.77, 1313},             // 1.19e-3 4.94e-3 5.98 1354
                          Case{"knot", 1.42e-3, 5.34e-3, 7.36, 1754},                // 1.09e-3 4.11e-3 5.66 1809
                          Case{"2CylinderEngine", 1.98e-3, 5.43e-2, 29.0, 1524}}) {  // 1.52e-3 4.18e-2 22.3 1572
        std::unique_ptr<DistanceOracle> oracle;
        const Adf adf = build_mesh_adf(m.name, Mode::pseudo_tricubic, 6, 2e-3, &oracle);
        auto c = render_against_exact(*context, *rig.renderer, adf, oracle->mesh(), size);
        ASSERT_TRUE(c.ok()) << m.name << ": " << c.message();
        std::printf("%-16s %7zu cells: %zu pixels hit in both, hit/miss %.3g, depth p99 %.3g, normal mean %.2f deg\n",
                    m.name, adf.nodes.size(), c->both_hit, c->hit_miss_disagreement, c->depth_error_p99,
                    c->normal_angle_mean);
        EXPECT_GT(c->both_hit, m.both_hit) << m.name;
        EXPECT_LT(c->hit_miss_disagreement, m.hit_miss) << m.name;
        EXPECT_LT(c->depth_error_p99, m.depth_p99) << m.name;
        EXPECT_LT(c->normal_angle_mean, m.normal_mean) << m.name;
    }
    rig.renderer.reset();
    rig.tracer.reset();
}

// Crossing the clear leaves whole (TraceOptions::cross_clear_leaves, layout.h KIND_CLEAR)
// changes no hit: the same pixels hit, at the same depth up to the secant step's rounding, in
// fewer steps. With a hit epsilon above the max error the clear leaves are traced as surface
// leaves whatever the option says: the frames are then identical bit for bit.
TEST(Gpu, CrossingClearLeavesChangesNoHit) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    const int size = 160;
    test::Offscreen rig = test::offscreen(*context, size, size);
    ASSERT_TRUE(rig.renderer);
    for (Mode mode : {Mode::trilinear, Mode::pseudo_tricubic, Mode::tricubic}) {
        BuildParams params;
        params.mode = mode;
        params.max_level = 7;
        const Adf adf = test::build_mesh_adf(test::sample_mesh(), params);
        ASSERT_GT(gpu_footprint(adf).clear_leaves, 0u);
        auto gpu = upload_adf(*context, adf);
        ASSERT_TRUE(gpu.ok()) << gpu.message();
        GpuAdf gpu_adf = gpu.value();
        const double diag = glm::length(adf.bbox_max - adf.bbox_min);
        std::uint64_t steps[2] = {0, 0};
        for (float epsilon : {2e-5f, 2e-3f}) {
            Frame frames[2];
            for (int cross = 0; cross < 2; ++cross) {
                TraceOptions options;
                options.hit_epsilon = epsilon;
                options.stats = true;
                options.cross_clear_leaves = cross == 1;
                Camera camera = orbit_camera(*parse_orbit("orbit:30,20,1.6"), adf.bbox_min, adf.bbox_max);
                auto frame = rig.renderer->render(gpu_adf, camera, options);
                ASSERT_TRUE(frame.ok()) << frame.message();
                frames[cross] = std::move(frame.value());
                if (epsilon < 1e-4f)
                    for (std::uint32_t s : frames[cross].stats) steps[cross] += layout::stats_steps(s);
            }
            if (epsilon > adf.max_error) {
                EXPECT_EQ(frames[0].depth, frames[1].depth) << to_string(mode) << ": clear leaves traced either way";
                continue;
            }
            auto c = compare_frames(frames[1], frames[0], diag);
            ASSERT_TRUE(c.ok()) << c.message();
            std::printf(
                "%s: crossing clear leaves, hit/miss %.3g, depth p99 %.3g of the diagonal, normals %.3g deg; "
                "%llu steps against %llu\n",
                to_string(mode), c->hit_miss_disagreement, c->depth_error_p99, c->normal_angle_mean,
                (unsigned long long)steps[1], (unsigned long long)steps[0]);
            // Measured (trilinear, pseudo-tricubic, tricubic): depth p99 2.4e-7, 4.2e-7, 4.8e-7 of
            // the diagonal; normals 4.4e-5, 5.2e-4, 8.0e-4 deg; steps 4.5%, 5.7%, 6.0% fewer. The
            // saving floor is what a clear-leaf bound that marked too few leaves would miss.
            const double normal_bound = mode == Mode::trilinear         ? 5.7e-5
                                        : mode == Mode::pseudo_tricubic ? 6.8e-4
                                                                        : 1.04e-3;
            EXPECT_EQ(c->hit_miss_disagreement, 0.0) << to_string(mode);
            EXPECT_LT(c->depth_error_p99, 6.3e-7) << to_string(mode);
            EXPECT_LT(c->normal_angle_mean, normal_bound) << to_string(mode);
            EXPECT_LT(double(steps[1]), 0.965 * double(steps[0])) << to_string(mode);
        }
        destroy_gpu_adf(*context, gpu_adf);
    }
    rig.renderer.reset();
    rig.tracer.reset();
    test::expect_validation_clean(*context);
}

// fp16 corner values below 6.1e-5 are denormals, which a device without
// shaderDenormPreserveFloat16 may flush when unpackHalf2x16 converts them: such devices decode
// halves with integer operations instead (shaders/numerics.glsl, SPEC_EXACT_HALVES). Both
// decodings, forced here, give the same bits on lavapipe (whose conversion keeps denormals),
// and so does a probe split into dispatches of a few workgroups (maxComputeWorkGroupCount).
TEST(Gpu, HalvesDecodeExactlyWithoutFp16DenormalsAndProbesSplit) {
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto& internals = context->internals();
    const bool device_default = internals.exact_halves;
    for (auto [mode, gradients] :
         {std::pair{Mode::trilinear, Gradients::oct16}, std::pair{Mode::tricubic, Gradients::fp16}}) {
        const Adf adf = build_mesh_adf("bunny", mode, 7, 1e-3, nullptr, gradients);
        std::size_t denormals = 0;  // the stored values that are fp16 denormals (in root units)
        for (float v : adf.corner_values) denormals += v != 0.0f && std::fabs(v / float(adf.root_size)) < 6.1035e-5f;
        const std::vector<glm::vec3> points = points_in_leaves(adf, 4000, layout::FILE_NODE_SURFACE);
        auto gpu = upload_adf(*context, adf);
        ASSERT_TRUE(gpu.ok()) << gpu.message();
        GpuAdf gpu_adf = gpu.value();
        std::vector<ProbeResults> runs;
        for (int run = 0; run < 3; ++run) {
            internals.exact_halves = run != 0;
            VkPhysicalDeviceLimits& limits = Context::Internals::limits(*context);
            const std::uint32_t groups = limits.maxComputeWorkGroupCount[0];
            if (run == 2) limits.maxComputeWorkGroupCount[0] = 5;
            auto probed = probe_field(*context, gpu_adf, points);
            limits.maxComputeWorkGroupCount[0] = groups;
            ASSERT_TRUE(probed.ok()) << probed.message();
            runs.push_back(std::move(probed.value()));
        }
        destroy_gpu_adf(*context, gpu_adf);
        std::printf("%s (%s gradients): %zu stored values are fp16 denormals; %zu points probed three ways\n",
                    to_string(mode), to_string(gradients), denormals, points.size());
        EXPECT_GT(denormals, 0u);
        for (int run = 1; run < 3; ++run) {
            EXPECT_EQ(std::memcmp(runs[run].values.data(), runs[0].values.data(), points.size() * sizeof(glm::vec4)), 0)
                << to_string(mode) << " run " << run;
            EXPECT_EQ(runs[run].leaf_cells, runs[0].leaf_cells);
        }
    }
    internals.exact_halves = device_default;
    test::expect_validation_clean(*context);
}
