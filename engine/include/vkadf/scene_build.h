// A glTF scene as a scene of ADFs: one ADF per glTF mesh, built in the mesh's own space, placed
// by the instances the node hierarchy gives (vkadf/mesh.h: load_gltf_scene). Each mesh's level
// and error bound are chosen so that its finest cell and its error, in world units, are those
// a merged build of the whole scene with the same parameters would have (docs/scaling.md).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "vkadf/build.h"
#include "vkadf/mesh.h"
#include "vkadf/result.h"
#include "vkadf/scene.h"

namespace vkadf {

// One ADF of the scene: which mesh, and how to build it.
struct SceneMeshPlan {
    std::uint32_t mesh = 0;     // index into MeshScene::meshes
    int gltf_mesh = -1;         // the glTF file's mesh index
    std::string name;           // the glTF mesh's name, may be empty
    BuildParams params;         // the merged build's, with max_level and max_error for this mesh
    int level_offset = 0;       // params.max_level minus the merged build's, before clamping
    double world_scale = 1.0;   // the largest stretch of its instances (world units per mesh unit)
    std::size_t instances = 0;  // how many instances place it
    std::size_t triangles = 0;
    // Its root cube, mesh space (params.root_min, params.root_size too): root_cube() of its
    // bbox, grown about its centre until its finest cell is the merged build's in world units.
    glm::dvec3 root_min{0.0};
    double root_size = 1.0;
};

struct SceneBuildPlan {
    std::vector<SceneMeshPlan> meshes;     // the scene's ADFs, in the order of MeshScene::meshes
    std::vector<SceneInstance> instances;  // ADF indices into `meshes`; id = index
    glm::vec3 bbox_min{0.0f};              // world: exactly the merged (flattened) mesh's bbox
    glm::vec3 bbox_max{0.0f};
    double merged_root_size = 1.0;  // the side of the merged build's root cube
    double finest_cell = 1.0;       // merged_root_size / 2^max_level: every mesh's, placed by its largest stretch
    // Meshes without triangles and instances with singular transforms (a glTF idiom for hiding
    // a node) are left out, each with a line here; so are levels clamped to kMaxLevel.
    std::vector<std::string> warnings;
};

// The plan for `merged` (the parameters a merged build would take). Fails on invalid parameters
// and when no mesh with triangles has an instance the tracer can place.
Result<SceneBuildPlan> plan_scene_build(const MeshScene& scene, const BuildParams& merged);

// The mesh of plan entry `entry` in its own space, checked as flatten() checks a merged mesh.
Result<Mesh> scene_mesh(const MeshScene& scene, const SceneMeshPlan& entry);

// The scene of the plan's instances over `adfs`, one per plan mesh in order. Each ADF must be the
// one its plan entry describes (the same root cube: the same mesh), so that parts built apart
// (`vkadf build --mesh N`) cannot be joined in the wrong order or from another file.
Result<AdfScene> assemble_scene(const SceneBuildPlan& plan, std::vector<Adf> adfs);

// What parts built apart (`vkadf build --mesh N`, one per plan mesh, in order) say about the
// build that made them. Parts of one build share mode and gradients, imply one merged
// --max-level (each part's level is the merged one plus its plan entry's level_offset, or
// clamped) and one world error bound (max_error x world_scale x root_size, or clamped at 0.5).
struct ScenePartsCheck {
    std::vector<std::string> kind_problems;       // mode or gradients differ: no scene can hold them
    std::vector<std::string> parameter_problems;  // level or error bound differ from part 0's build
    // The merged --max-level most parts imply: one level, or a range where every such part's
    // level is clamped (to 1 or 12) and so does not tell.
    int merged_level_min = 0, merged_level_max = 0;
    double world_error = 0.0;  // the world error bound most parts share
};
// `adfs` must be one per plan mesh (assemble_scene() checks that and their root cubes).
ScenePartsCheck check_scene_parts(const SceneBuildPlan& plan, const std::vector<Adf>& adfs);

}  // namespace vkadf
