// What the vkadf commands share about scenes (vkadf/scene.h): building a glTF scene's meshes one
// by one, the JSON that describes a scene, and the instances the tracer takes.
#pragma once

#include <string>
#include <vector>

#include "cli.h"
#include "vkadf/scene.h"
#include "vkadf/scene_build.h"
#include "vkadf/tracer.h"

namespace vkadf::cli {

// A glTF file's scene and its build plan for the build options given.
struct PlannedScene {
    MeshScene gltf;
    SceneBuildPlan plan;
};
Result<PlannedScene> plan_gltf_scene(const std::string& path, const BuildParams& params);

// Plan entry `index` built alone (its mesh, an oracle of its own, the builder), with progress on
// stderr when asked.
struct BuiltMesh {
    Adf adf;
    BuildStats stats;
    double oracle_seconds = 0.0;
};
Result<BuiltMesh> build_plan_mesh(const PlannedScene& scene, std::size_t index, SignMethod sign, bool progress);

// Every plan mesh, in plan order. The meshes are scheduled so that many small ones do not each
// leave cores idle in their short coarse levels: a mesh of more than an eighth of a core's share
// of the scene's triangles is built alone (the builder parallel inside), largest first; the rest
// are spread over the cores one mesh per core, largest first. Each ADF is the same, byte for byte, as the one built
// alone (the builder's output does not depend on how its loops were run). With progress, the
// meshes built alone report their levels; the others a line each as they finish.
Result<std::vector<BuiltMesh>> build_plan_meshes(const PlannedScene& scene, SignMethod sign, bool progress);

// "instances": N, "adfs": M, "per_adf": [adf_json of each, with what placed it], the bounds.
Json scene_json(const AdfScene& scene);
void print_scene_summary(const AdfScene& scene);
std::vector<TraceInstance> trace_instances(const AdfScene& scene);

}  // namespace vkadf::cli
