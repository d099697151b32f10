// Stage 3 of the pipeline: the top-down, error-bounded ADF builder, which samples a distance
// oracle (vkadf/distance.h) into an Adf (vkadf/adf.h).
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "vkadf/adf.h"
#include "vkadf/distance.h"
#include "vkadf/result.h"

namespace vkadf {

struct LevelStats {
    std::size_t cells = 0;   // cells at this level
    std::size_t leaves = 0;  // of them leaves
    std::size_t tested = 0;  // cells whose error was tested
};

struct BuildStats {
    std::vector<LevelStats> levels;  // index = level
    std::size_t cells = 0;           // all octree cells
    std::size_t leaves = 0;
    std::size_t surface_leaves = 0;
    std::size_t corners = 0;  // unique corner samples
    std::size_t distance_queries = 0;
    std::size_t bytes = 0;  // gpu_bytes()
    double seconds = 0.0;
    SignMethod sign = SignMethod::automatic;  // the oracle's method
    std::string sign_reason;                  // why (DistanceOracle::sign_reason)
    // Winding-number signs: how many of the distance queries took their sign from a
    // neighbour instead of evaluating it (the builder's sign carrying).
    std::size_t signs_carried = 0;
};

struct BuildProgress {
    int level = 0;
    std::size_t cells_at_level = 0;
    std::size_t cells_so_far = 0;
    double seconds = 0.0;
};

struct BuildParams {
    Mode mode = Mode::pseudo_tricubic;
    Gradients gradients = Gradients::oct16;
    int max_level = 8;        // kMinLevel..kMaxLevel
    double max_error = 1e-3;  // relative to the root side; > 0
    bool surface = true;      // false: a full ADF, every cell error-bounded
    // true: 117 test points per cell (the 5x5x5 grid) against 0.75 x max_error, so that the
    // error between test points stays within max_error too. false: the chapter's scheme,
    // Frisken's 19 points plus 8 interior ones against max_error (the cell counts to compare).
    bool strict = false;
    // The builder estimates its memory before each level and stops with an error past this.
    std::size_t max_memory_bytes = 0;                    // 0: half of physical memory
    std::function<void(const BuildProgress&)> progress;  // called after each level
    // The root cube, mesh space. root_size 0 (the default): root_cube() of the mesh's bbox.
    // Another cube must contain the bbox; plan_scene_build() (vkadf/scene_build.h) gives each
    // mesh of a scene the one whose finest cell is exactly the merged build's.
    glm::dvec3 root_min{0.0};
    double root_size = 0.0;
};
Result<void> validate(const BuildParams& params);

// The root cube: centred on the bbox, side 1.02 x its largest edge.
void root_cube(glm::vec3 bbox_min, glm::vec3 bbox_max, glm::dvec3& root_min, double& root_size);

// Top-down, error-bounded build (see engine/src/builder/builder.cpp for the scheme).
Result<Adf> build_adf(const DistanceOracle& oracle, const BuildParams& params, BuildStats* stats = nullptr);

}  // namespace vkadf
