// Ambient occlusion and soft shadows read the distance field away from the surface, where
// primary rays never look: in empty leaves too. The occlusion must be continuous across cell
// faces and follow the exact distances, and the views that show the factors must show what the
// shading multiplies in.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <span>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "format/octree.h"
#include "shaders/layout.h"
#include "gpu/probe.h"
#include "support.h"
#include "vkadf/analytic.h"
#include "vkadf/camera.h"
#include "vkadf/image.h"
#include "vkadf/offscreen.h"
#include "vkadf/tracer.h"

using namespace vkadf;
namespace layout = vkadf::layout;

namespace {

constexpr int kSize = 128;

// The shader's occlusion estimate (scene.glsl: occlusion_estimate) from any distance function in
// root units, for an instance whose root units are the world's turned by nothing (a single ADF):
// along each of the axes fixed in the world, the way that leaves the surface at cosine c, blocked
// by as much as the distance OCCLUSION_RADIUS out falls short of half the plane's, up to c.
glm::dvec3 occlusion_axis(unsigned k) {
    const double z = 1.0 - (double(k) + 0.5) / double(layout::OCCLUSION_AXES);
    const double r = std::sqrt(std::max(1.0 - z * z, 0.0)), phi = 2.39996323 * double(k);
    return {r * std::cos(phi), r * std::sin(phi), z};
}
template <class Distance>
double occlusion_estimate(const glm::dvec3& p, const glm::dvec3& n, Distance distance) {
    const double radius = layout::OCCLUSION_RADIUS;
    double blocked = 0.0, cosines = 0.0;
    for (unsigned k = 0; k < layout::OCCLUSION_AXES; ++k) {
        glm::dvec3 w = occlusion_axis(k);
        double c = glm::dot(n, w);
        if (c < 0.0) w = -w, c = -c;
        if (!(c > 0.0)) continue;
        const double reach = 0.5 * c * radius;
        blocked += c * (1.0 - std::clamp(distance(p + radius * w), 0.0, reach) / reach);
        cosines += c;
    }
    return std::clamp(1.0 - blocked / cosines, 0.0, 1.0);
}

// The estimate the shaders used before (5 distances along the normal from 0.004 root units, at a
// gain of 50): it followed the bunny's small relief, so its image jumped between neighbours.
template <class Distance>
double along_normal_estimate(const glm::dvec3& p, const glm::dvec3& n, Distance distance) {
    double occlusion = 0.0, weight = 1.0;
    for (int i = 0; i < 5; ++i) {
        const double h = 0.004 + 0.05 * double(i) / 4.0;
        occlusion += (h - distance(p + h * n)) * weight;
        weight *= 0.85;
    }
    return std::clamp(1.0 - 2.5 * occlusion / 0.05, 0.0, 1.0);
}

double percentile_of(std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}

// The sphere the effects tests light, as a level-6 ADF; the scene tests place it over a ground
// of the same sphere, 5 times as large (flattened by `flat`), 0.005 under its bottom.
const glm::dvec3 kSphereCentre(0.2, -0.1, 0.3);
constexpr double kSphereRadius = 0.7;

Result<Adf> sphere_adf() {
    auto oracle = make_sphere_oracle(kSphereCentre, kSphereRadius);
    if (!oracle) return oracle.error();
    BuildParams params;
    params.max_level = 6;
    return build_adf(*oracle.value(), params);
}

glm::dmat4 ground_under_sphere(double flat) {
    glm::dmat4 ground =
        glm::translate(glm::dmat4(1.0), glm::dvec3(0.0, -kSphereRadius - 0.005 - flat * kSphereRadius, 0.0));
    ground = glm::scale(ground, glm::dvec3(5.0, flat, 5.0));
    return glm::translate(ground, -kSphereCentre);
}

glm::dmat4 sphere_at_origin() { return glm::translate(glm::dmat4(1.0), -kSphereCentre); }

// The view of the sphere and its ground in the scene tests.
Camera scene_camera() {
    Camera camera;
    camera.eye = glm::vec3(0.6f, 1.2f, 4.0f);
    camera.target = glm::vec3(0.0f, -0.7f, 0.0f);
    return camera;
}

}  // namespace

// The occlusion view against the same estimate from exact distances, pixel for pixel, and
// against the estimate the GPU used to make (half an empty leaf's side wherever a sample fell in
// one): that one jumped at the faces of empty leaves, the light squares on the bunny.
TEST(Effects, OcclusionFollowsTheExactDistancesAcrossEmptyLeaves) {
    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh.ok());
    auto oracle = DistanceOracle::create(mesh.value());
    ASSERT_TRUE(oracle.ok());
    BuildParams params;
    params.max_level = 7;
    auto built = build_adf(*oracle.value(), params);
    ASSERT_TRUE(built.ok());
    const Adf& adf = built.value();
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto gpu = upload_adf(*context, adf);
    ASSERT_TRUE(gpu.ok()) << gpu.message();
    GpuAdf gpu_adf = gpu.value();
    {
        test::Offscreen rig = test::offscreen(*context, kSize, kSize);
        ASSERT_TRUE(rig.renderer);
        const Camera camera = orbit_camera(Orbit{}, adf.bbox_min, adf.bbox_max);
        TraceOptions options;
        options.view = View::occlusion;
        auto frame = rig.renderer->render(gpu_adf, camera, options);
        ASSERT_TRUE(frame.ok()) << frame.message();

        const RayFrame rays = ray_frame(camera, kSize, kSize);
        const glm::dvec3 root_min(adf.root_min);
        const double root = adf.root_size;
        auto exact = [&](const glm::dvec3& local) {
            return oracle.value()->query(root_min + local * root).distance / root;
        };
        auto clamped_value = [&](const glm::dvec3& local) {
            return double(sample(adf, glm::vec3(root_min + glm::clamp(local, 0.0, 1.0) * root))) / root;
        };
        auto adf_value = [&](const glm::dvec3& local) {
            return clamped_value(local) + glm::length(local - glm::clamp(local, 0.0, 1.0));
        };
        // Before: half an empty leaf's side there, and the boundary's value outside the root.
        auto old_gpu = [&](const glm::dvec3& local) {
            const LeafLookup leaf = find_leaf(adf, glm::vec3(glm::clamp(local, 0.0, 1.0)));
            return leaf.type == layout::FILE_NODE_EMPTY ? 0.5 * double(leaf.size) : clamped_value(local);
        };
        std::vector<double> to_exact, to_reference, old_to_exact;
        std::vector<float> shown_image(std::size_t(kSize) * kSize, 0.0f), exact_image = shown_image,
                                                                          along_normal_image = shown_image;
        std::size_t misses_black = 0, misses = 0;
        for (int j = 0; j < kSize; ++j)
            for (int i = 0; i < kSize; ++i) {
                const std::size_t px = std::size_t(j) * kSize + i;
                const double shown = frame->colour[4 * px] / 255.0;
                if (!std::isfinite(frame->depth[px])) {
                    ++misses;
                    misses_black += frame->colour[4 * px] == 0 && frame->colour[4 * px + 3] == 0;
                    continue;
                }
                const glm::dvec3 hit = glm::dvec3(rays.origin) +
                                       double(frame->depth[px]) * glm::dvec3(ray_direction(rays, i, j, kSize, kSize));
                const glm::dvec3 local = (hit - root_min) / root;
                const glm::dvec3 n = glm::normalize(glm::dvec3(frame->normal[px]));
                shown_image[px] = float(shown);
                exact_image[px] = float(occlusion_estimate(local, n, exact));
                along_normal_image[px] = float(along_normal_estimate(local, n, exact));
                to_exact.push_back(std::abs(shown - exact_image[px]));
                to_reference.push_back(std::abs(shown - occlusion_estimate(local, n, adf_value)));
                old_to_exact.push_back(
                    std::abs(occlusion_estimate(local, n, old_gpu) - occlusion_estimate(local, n, exact)));
            }
        ASSERT_GT(to_exact.size(), 3000u);
        EXPECT_EQ(misses_black, misses) << "misses are 0 with alpha 0 in the factor views";
        const double ref_p99 = percentile_of(to_reference, 0.99);
        const double exact_median = percentile_of(to_exact, 0.5), exact_p99 = percentile_of(to_exact, 0.99);
        const double old_median = percentile_of(old_to_exact, 0.5), old_p99 = percentile_of(old_to_exact, 0.99);
        std::printf(
            "occlusion, bunny level 7, %zu pixels: |GPU - C++ reference| p99 %.4f; |GPU - exact| median %.4f, "
            "p99 %.4f; the empty-leaf estimate's |old - exact| median %.4f, p99 %.4f\n",
            to_exact.size(), ref_p99, exact_median, exact_p99, old_median, old_p99);
        // Bounds at about 1.3x what was measured (0.0019; 0.0000 and 0.0060; the old reading 0.12, 0.30). Only a
        // distance below half the plane's counts, so the reconstruction's error rarely shows at all.
        EXPECT_LT(ref_p99, 0.0025);  // 8-bit output, the hit point recomputed from the depth
        EXPECT_LT(exact_median, 0.002);
        EXPECT_LT(exact_p99, 0.0085);
        EXPECT_GT(old_p99, 2.5 * exact_p99) << "the test must tell the old estimate apart";

        // Continuous over smooth surface (the goal of issue 18: < 0.5% of the pairs at 512x512, where
        // neighbours lie 4 times nearer than here): the GPU's image as continuous as the same
        // estimate from exact distances, and far more than the estimate along the normal.
        auto gpu_jumps = compare_occlusion(frame.value(), shown_image, exact_image, camera.fov_degrees);
        auto exact_jumps = compare_occlusion(frame.value(), exact_image, {}, camera.fov_degrees);
        auto along_jumps = compare_occlusion(frame.value(), along_normal_image, {}, camera.fov_degrees);
        ASSERT_TRUE(gpu_jumps.ok() && exact_jumps.ok() && along_jumps.ok());
        std::printf(
            "depth-continuous neighbours differing by > 0.1 of %zu pairs: GPU %.3f%%, exact distances %.3f%%, "
            "along the normal from exact distances %.3f%%\n",
            gpu_jumps->smooth_pairs, 100.0 * gpu_jumps->jump_fraction, 100.0 * exact_jumps->jump_fraction,
            100.0 * along_jumps->jump_fraction);
        // Measured 1.98%, 2.10% and 12.3%.
        EXPECT_GT(gpu_jumps->smooth_pairs, 5000u);
        EXPECT_LT(gpu_jumps->jump_fraction, exact_jumps->jump_fraction + 0.002);
        EXPECT_LT(gpu_jumps->jump_fraction, 0.026);
        EXPECT_GT(along_jumps->jump_fraction, 2.0 * exact_jumps->jump_fraction)
            << "the test must tell the old estimate apart";
    }
    destroy_gpu_adf(*context, gpu_adf);
    test::expect_validation_clean(*context);
}

// In the open, 1: on a convex surface every direction's distance is at least the plane's, twice
// what counts as blocked, so the reconstruction's error does not darken it.
TEST(Effects, OcclusionIsOneOnAConvexSurface) {
    auto built = sphere_adf();
    ASSERT_TRUE(built.ok()) << built.message();
    const Adf& adf = built.value();
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto gpu = upload_adf(*context, adf);
    ASSERT_TRUE(gpu.ok()) << gpu.message();
    GpuAdf gpu_adf = gpu.value();
    {
        test::Offscreen rig = test::offscreen(*context, kSize, kSize);
        ASSERT_TRUE(rig.renderer);
        TraceOptions options;
        options.view = View::occlusion;
        auto frame = rig.renderer->render(gpu_adf, orbit_camera(Orbit{}, adf.bbox_min, adf.bbox_max), options);
        ASSERT_TRUE(frame.ok()) << frame.message();
        std::size_t hit = 0, open = 0;
        for (std::size_t px = 0; px < frame->depth.size(); ++px) {
            if (!std::isfinite(frame->depth[px])) continue;
            ++hit;
            open += frame->colour[4 * px] == 255;
        }
        std::printf("occlusion on a sphere: %zu of %zu hit pixels 1\n", open, hit);
        EXPECT_GT(hit, 3000u);
        EXPECT_EQ(open, hit);
    }
    destroy_gpu_adf(*context, gpu_adf);
    test::expect_validation_clean(*context);
}

// The occlusion metrics (vkadf/image.h, compare_occlusion) on a frame made by hand: two flat
// blocks at depths far apart (an edge between them), one pixel missed, and a step of 0.5 in the
// occlusion of the right block. Only the step's pairs on the same block are jumps.
TEST(Effects, OcclusionMetricsCountJumpsOnSmoothSurfaceOnly) {
    Frame frame;
    frame.width = frame.height = 8;
    std::vector<float> occlusion(64, 1.0f), reference(64, 1.0f);
    for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i) {
            frame.depth.push_back(i < 4 ? 10.0f : 20.0f);
            if (i >= 4 && j < 4) occlusion[std::size_t(j) * 8 + i] = 0.5f;
        }
    frame.depth[0] = std::numeric_limits<float>::infinity();
    auto c = compare_occlusion(frame, occlusion, reference, 40.0);
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_EQ(c->hit, 63u);
    // Per block 4 x 3 horizontal and 7 x 4 vertical pairs; the missed pixel takes 2 of them.
    EXPECT_EQ(c->smooth_pairs, 2u * (24u + 28u) - 2u);
    EXPECT_DOUBLE_EQ(c->jump_fraction, 4.0 / 102.0);
    EXPECT_NEAR(c->mean_difference, 16.0 * 0.5 / 63.0, 1e-9);
    auto without = compare_occlusion(frame, occlusion, {}, 40.0);
    ASSERT_TRUE(without.ok());
    EXPECT_TRUE(std::isnan(without->mean_difference));
    EXPECT_FALSE(compare_occlusion(frame, std::vector<float>(10), reference, 40.0).ok()) << "sizes must agree";
    EXPECT_FALSE(compare_occlusion(frame, occlusion, reference, 180.0).ok());
}

// The GPU's distances either side of faces between an empty and a surface leaf: as close as the
// reconstruction's own error allows, where the empty leaf used to read half its side.
TEST(Effects, DistancesAreContinuousAcrossFacesOfEmptyLeaves) {
    auto mesh = load_gltf(test::sample_mesh());
    ASSERT_TRUE(mesh.ok());
    auto oracle = DistanceOracle::create(mesh.value());
    ASSERT_TRUE(oracle.ok());
    BuildParams params;
    params.max_level = 7;
    auto built = build_adf(*oracle.value(), params);
    ASSERT_TRUE(built.ok());
    const Adf& adf = built.value();
    // Pairs of points a hair either side of a face of an empty leaf whose neighbour is a surface leaf.
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<glm::vec3> points;
    const float hair = 1e-5f;
    while (points.size() < 2 * 4000) {
        const glm::vec3 local(u(rng), u(rng), u(rng));
        const LeafLookup leaf = find_leaf(adf, local);
        if (leaf.type != layout::FILE_NODE_EMPTY) continue;
        const int axis = int(u(rng) * 3.0f) % 3;
        glm::vec3 inside = local, outside = local;
        const bool upper = u(rng) < 0.5f;
        inside[axis] = leaf.cell_min[axis] + (upper ? leaf.size - hair : hair);
        outside[axis] = leaf.cell_min[axis] + (upper ? leaf.size + hair : -hair);
        if (outside[axis] <= 0.0f || outside[axis] >= 1.0f) continue;
        if (find_leaf(adf, outside).type != layout::FILE_NODE_SURFACE) continue;
        points.push_back(glm::vec3(adf.root_min) + inside * float(adf.root_size));
        points.push_back(glm::vec3(adf.root_min) + outside * float(adf.root_size));
    }
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto gpu = upload_adf(*context, adf);
    ASSERT_TRUE(gpu.ok()) << gpu.message();
    GpuAdf gpu_adf = gpu.value();
    auto probed = probe_field(*context, gpu_adf, points);
    destroy_gpu_adf(*context, gpu_adf);
    ASSERT_TRUE(probed.ok()) << probed.message();
    std::vector<double> jumps, old_jumps;
    for (std::size_t k = 0; k < points.size(); k += 2) {
        const double a = probed->values[k].x, b = probed->values[k + 1].x;
        ASSERT_TRUE(std::isfinite(a) && std::isfinite(b));
        const double side = find_leaf(adf, (points[k] - glm::vec3(adf.root_min)) / float(adf.root_size)).size;
        jumps.push_back(std::abs(a - b) / adf.root_size);
        old_jumps.push_back(std::abs(0.5 * side - b / adf.root_size));
    }
    const double p99 = percentile_of(jumps, 0.99), worst = percentile_of(jumps, 1.0);
    const double old_median = percentile_of(old_jumps, 0.5);
    std::printf(
        "across %zu faces of empty leaves: jump p99 %.3g, max %.3g of the root (max error %.3g); half the "
        "empty leaf's side against its neighbour: median %.3g\n",
        jumps.size(), p99, worst, adf.max_error, old_median);
    // What is left is the crack between a coarse leaf's face and its finer neighbours' (the
    // chapter's T-junctions): measured p99 2.6, max 7.1 times the max error.
    EXPECT_LT(p99, 3.4 * adf.max_error);
    EXPECT_LT(worst, 9.3 * adf.max_error);
    EXPECT_GT(old_median, 5.0 * p99) << "the test must tell the old half-side reading apart";
    test::expect_validation_clean(*context);
}

// Between instances: a sphere floating just above a large one (a similarity), or a wide, flat
// ellipsoid (a non-uniformly scaled sphere, traced in its own root units). The sphere's shadow falls on the ground where exact
// shadow rays toward the key light hit the exact sphere, and only there; the other instance can
// only darken, never lighten, and the ground alone is not shadowed at all.
class InstancesShadowAndOccludeEachOther : public testing::TestWithParam<double> {};

TEST_P(InstancesShadowAndOccludeEachOther, AsExactShadowRaysSay) {
    const double ground_height = GetParam();
    const double radius = kSphereRadius;
    auto built = sphere_adf();
    ASSERT_TRUE(built.ok()) << built.message();
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto gpu = upload_adf(*context, built.value());
    ASSERT_TRUE(gpu.ok()) << gpu.message();
    GpuAdf gpu_adf = gpu.value();
    {
        test::Offscreen rig = test::offscreen(*context, kSize, kSize);
        ASSERT_TRUE(rig.renderer);
        // The sphere at the origin over its ground (as large, or flattened to ground_height).
        const TraceInstance both[2] = {{0, ground_under_sphere(ground_height), 1, glm::vec3(1.0f)},
                                       {0, sphere_at_origin(), 2, glm::vec3(1.0f)}};
        const Camera camera = scene_camera();
        const TraceCamera trace = trace_camera(camera, kSize, kSize);
        TraceOptions options;
        options.instance = true;
        auto render = [&](View view, std::span<const TraceInstance> instances) {
            options.view = view;
            auto frame = rig.renderer->render(gpu_adf, trace, options, instances);
            EXPECT_TRUE(frame.ok()) << frame.message();
            return std::move(frame.value());
        };
        const Frame shadow_both = render(View::shadow, both), shadow_ground = render(View::shadow, {both, 1});
        const Frame ao_both = render(View::occlusion, both), ao_ground = render(View::occlusion, {both, 1});
        const Frame ao_ball = render(View::occlusion, {both + 1, 1});

        // The key light in the world: shading.glsl's key_light() of the camera's unit frame.
        const RayFrame rays = ray_frame(camera, kSize, kSize);
        const glm::dvec3 light =
            glm::normalize(-0.5 * glm::dvec3(rays.right) + 0.7 * glm::dvec3(rays.up) - 0.6 * glm::dvec3(rays.forward));
        std::size_t ground_pixels = 0, exact_shadowed = 0, shadowed_dark = 0, clearly_lit = 0, lit_bright = 0;
        std::size_t lighter = 0, ground_occluded = 0, ball_occluded = 0;
        for (int j = 0; j < kSize; ++j)
            for (int i = 0; i < kSize; ++i) {
                const std::size_t px = std::size_t(j) * kSize + i;
                const std::uint32_t id = layout::instance_target_id(shadow_both.instance[px]);
                const int s_both = shadow_both.colour[4 * px], a_both = ao_both.colour[4 * px];
                if (id == 2) {  // the sphere: the ground could only darken it
                    ball_occluded += a_both < ao_ball.colour[4 * px] - 25;
                    lighter += a_both > ao_ball.colour[4 * px] + 1;
                    continue;
                }
                if (id != 1) continue;
                ++ground_pixels;
                EXPECT_EQ(layout::instance_target_id(shadow_ground.instance[px]), 1u);
                EXPECT_EQ(shadow_ground.colour[4 * px], 255) << "nothing shadows the ground alone";
                lighter += s_both > shadow_ground.colour[4 * px] + 1 || a_both > ao_ground.colour[4 * px] + 1;
                ground_occluded += a_both < ao_ground.colour[4 * px] - 25;
                // The exact shadow ray from the ground point, against the exact sphere.
                const glm::dvec3 p = glm::dvec3(rays.origin) + double(shadow_both.depth[px]) *
                                                                   glm::dvec3(ray_direction(rays, i, j, kSize, kSize));
                const double along = std::max(glm::dot(-p, light), 0.0);
                const double miss_by = glm::length(p + along * light) - radius;  // < 0: blocked
                if (miss_by < 0.0) {
                    ++exact_shadowed;
                    shadowed_dark += s_both < 128;
                } else if (miss_by > 0.15 * along) {
                    ++clearly_lit;
                    lit_bright += s_both >= 128;
                }
            }
        std::printf(
            "ground: %zu pixels, %zu in the exact shadow (%zu of them below 0.5), %zu clearly lit (%zu of them "
            "at least 0.5); occluded by the other instance: %zu ground, %zu sphere pixels; lighter: %zu\n",
            ground_pixels, exact_shadowed, shadowed_dark, clearly_lit, lit_bright, ground_occluded, ball_occluded,
            lighter);
        EXPECT_GT(exact_shadowed, 300u);
        EXPECT_GE(double(shadowed_dark), 0.95 * double(exact_shadowed));
        EXPECT_GT(clearly_lit, 1000u);
        EXPECT_GE(double(lit_bright), 0.99 * double(clearly_lit));
        EXPECT_EQ(lighter, 0u) << "another instance can only take light away";
        // Occlusion reads OCCLUSION_RADIUS root units out, times the least scale of the instance: a
        // sphere flattened to 0.15 of its height has the reach of a small one, and the curved gap
        // under the ball widens past it within a pixel or two of the contact the ball hides. The
        // ball's own reach is 0.05 of its root side (1.02 x 1.4), 0.071, and the camera sees none
        // of it nearer the ground than 0.1 (its lowest pixels at y = -0.60, the ground's top at
        // -0.705): as rays of that length say, the ground darkens none of it.
        if (ground_height == 5.0) EXPECT_GT(ground_occluded, 700u);  // measured 894
        EXPECT_EQ(ball_occluded, 0u);
    }
    destroy_gpu_adf(*context, gpu_adf);
    test::expect_validation_clean(*context);
}

INSTANTIATE_TEST_SUITE_P(Effects, InstancesShadowAndOccludeEachOther, testing::Values(5.0, 0.15),
                         [](const testing::TestParamInfo<double>& info) {
                             return info.param == 5.0 ? std::string("OnASphere") : std::string("OnAFlatEllipsoid");
                         });

// A point with more instances near it than occlusion_estimate()'s one walk used to gather (8):
// twelve coincident copies of a sphere over a ground must occlude as one copy does, the ground
// byte for byte (its reads meet twelve equal distances where they met one), the sphere within
// rounding (there its own field is read in root units, the copies' through the world).
TEST(Effects, OcclusionOfCoincidentCopiesIsThatOfOne) {
    auto built = sphere_adf();
    ASSERT_TRUE(built.ok()) << built.message();
    auto context = test::validated_context();
    ASSERT_TRUE(context);
    auto gpu = upload_adf(*context, built.value());
    ASSERT_TRUE(gpu.ok()) << gpu.message();
    GpuAdf gpu_adf = gpu.value();
    {
        test::Offscreen rig = test::offscreen(*context, kSize, kSize);
        ASSERT_TRUE(rig.renderer);
        constexpr std::size_t kCopies = 12;
        std::vector<TraceInstance> copies = {{0, ground_under_sphere(5.0), 1, glm::vec3(1.0f)}};
        for (std::size_t k = 0; k < kCopies; ++k) copies.push_back({0, sphere_at_origin(), 2, glm::vec3(1.0f)});
        const TraceCamera trace = trace_camera(scene_camera(), kSize, kSize);
        TraceOptions options;
        options.instance = true;
        options.view = View::occlusion;
        auto render = [&](std::span<const TraceInstance> instances) {
            auto frame = rig.renderer->render(gpu_adf, trace, options, instances);
            EXPECT_TRUE(frame.ok()) << frame.message();
            return std::move(frame.value());
        };
        const Frame one = render({copies.data(), 2}), many = render(copies);
        std::size_t ground_pixels = 0, ground_differ = 0, ground_occluded = 0, ball_pixels = 0, ball_off = 0;
        std::size_t hit_differ = 0;
        for (std::size_t px = 0; px < std::size_t(kSize) * kSize; ++px) {
            // Rays that pass the sphere's box meet all twelve copies, whose steps count against one
            // budget: a few of them run out before they reach the ground (trace_scene).
            const std::uint32_t id = layout::instance_target_id(one.instance[px]);
            if (layout::instance_target_id(many.instance[px]) != id) {
                ++hit_differ;
                continue;
            }
            const int a = one.colour[4 * px], b = many.colour[4 * px];
            if (id == 1) {
                ++ground_pixels;
                ground_differ += a != b;
                ground_occluded += a < 230;
            } else if (id == 2) {
                ++ball_pixels;
                ball_off += std::abs(a - b) > 2;
            }
        }
        std::printf(
            "ground: %zu pixels, %zu occluded by the sphere, %zu differ; sphere: %zu pixels, %zu off by more "
            "than 2/255; another instance hit: %zu\n",
            ground_pixels, ground_occluded, ground_differ, ball_pixels, ball_off, hit_differ);
        EXPECT_GT(ground_occluded, 300u) << "the test must reach points with all the copies near";
        EXPECT_EQ(ground_differ, 0u);
        EXPECT_GT(ball_pixels, 1000u);
        EXPECT_EQ(ball_off, 0u);
        EXPECT_LT(hit_differ, ground_pixels / 50);
    }
    destroy_gpu_adf(*context, gpu_adf);
    test::expect_validation_clean(*context);
}
