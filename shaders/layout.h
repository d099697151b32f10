// The one definition of everything the CPU and the GPU must agree on: node encoding,
// corner-sample layout in the 3D image, push constants of the tracer and the probe.
// Included by C++ (engine/src/...) and by GLSL (shaders/*.comp). Keep it plain: only
// constants and structs built from 4-component vectors and scalars, so that std430 /
// push-constant layout and C++ layout match without padding rules.
#ifndef VKADF_LAYOUT_H
#define VKADF_LAYOUT_H

#ifdef __cplusplus
#include <cstdint>
#include <glm/glm.hpp>
namespace vkadf::layout {
using uint = std::uint32_t;
using vec4 = glm::vec4;
using uvec4 = glm::uvec4;
#define VKADF_CONST inline constexpr uint
#define VKADF_CONSTF inline constexpr float
#else
#define VKADF_CONST const uint
#define VKADF_CONSTF const float
#endif

// ---- Reconstruction schemes (the `mode` of an ADF) ----------------------------------------
VKADF_CONST MODE_TRILINEAR = 0u;        // 1 value per corner: f
VKADF_CONST MODE_PSEUDO_TRICUBIC = 1u;  // 4 values per corner: f, fx, fy, fz
VKADF_CONST MODE_TRICUBIC = 2u;         // 8 values: f, fx, fy, fz, fxy, fxz, fyz, fxyz
VKADF_CONST MODE_TRILINEAR_NORMALS = 3u;  // trilinear f; normals interpolated from stored fx, fy, fz
VKADF_CONST MODE_COUNT = 4u;

// ---- Octree ---------------------------------------------------------------------------------
// The octree is one array of uint32 node words in breadth-first order; node 0 is the root.
// The 8 children of an internal node are contiguous, child c = i + 2j + 4k (i along x), and
// always stored after their parent (the loader checks this, which rules out cycles).
// A node word is  type << NODE_TYPE_SHIFT | payload.
VKADF_CONST NODE_TYPE_SHIFT = 30u;
VKADF_CONST NODE_PAYLOAD_MASK = 0x3FFFFFFFu;
VKADF_CONST NODE_INTERNAL = 0u;      // payload: index of the first child node
VKADF_CONST NODE_LEAF_SURFACE = 1u;  // payload: leaf index; the surface may cross this cell
VKADF_CONST NODE_LEAF_EMPTY = 2u;    // payload: leaf index; the exact surface is provably
                                     // not in this cell (|d(centre)| > half diagonal)
VKADF_CONST MAX_LEVEL = 12u;         // deepest level a file may hold (root is level 0)

// Each leaf has CORNERS_PER_LEAF uint32 indices of corner samples (corner c = i + 2j + 4k).
VKADF_CONST CORNERS_PER_LEAF = 8u;

// ---- Corner samples in the 3D image ---------------------------------------------------------
// Corner sample s occupies TEXELS_PER_CORNER[mode] consecutive texels starting at texel
// t = s * texels_per_corner; texel t lives at
//     (t % IMAGE_WIDTH, (t / IMAGE_WIDTH) % IMAGE_HEIGHT, t / (IMAGE_WIDTH * IMAGE_HEIGHT)).
// trilinear: R16F (f); pseudo-tricubic and trilinear-normals: RGBA16F (f, fx, fy, fz); tricubic: 2 RGBA16F texels
// (f, fx, fy, fz) then (fxy, fxz, fyz, fxyz). Gradients are world-space derivatives.
VKADF_CONST IMAGE_WIDTH = 256u;
VKADF_CONST IMAGE_HEIGHT = 256u;
VKADF_CONST IMAGE_MAX_DEPTH = 4096u;

// ---- Descriptor bindings (set 0) --------------------------------------------------------------
VKADF_CONST BINDING_NODES = 0u;    // storage buffer: uint node words
VKADF_CONST BINDING_LEAVES = 1u;   // storage buffer: uint corner indices, 8 per leaf
VKADF_CONST BINDING_CORNERS = 2u;  // combined image sampler (3D, nearest): corner texels
VKADF_CONST BINDING_COLOUR = 3u;   // trace: storage image rgba8, the shaded colour
VKADF_CONST BINDING_DEPTH = 4u;    // trace: storage image r32f, t along the unit ray (world)
VKADF_CONST BINDING_NORMAL = 5u;   // trace: storage image rgba32f, unit normal (world), w = hit
VKADF_CONST BINDING_STATS = 6u;    // trace: storage image r32ui, steps | cells << 16
VKADF_CONST BINDING_HW_DEPTH = 7u; // trace: storage image r32f, clip z / clip w of the hit
VKADF_CONST BINDING_PROBE_POINTS = 3u;   // probe: storage buffer vec4 (world xyz)
VKADF_CONST BINDING_PROBE_RESULTS = 4u;  // probe: storage buffer vec4 (distance, gradient)
VKADF_CONST BINDING_PROBE_NODES = 5u;    // probe: storage buffer uint (leaf node index)

// Specialization constant 0 of every pipeline: the reconstruction mode (MODE_*).
VKADF_CONST SPEC_MODE = 0u;

// ---- Tracer ---------------------------------------------------------------------------------
VKADF_CONST VIEW_SHADED = 0u;
VKADF_CONST VIEW_NORMALS = 1u;
VKADF_CONST VIEW_LEVEL_HEATMAP = 2u;
VKADF_CONST VIEW_STEPS_HEATMAP = 3u;

VKADF_CONST TRACE_WORKGROUP_X = 8u;  // lavapipe runs narrower groups ~100x slower
VKADF_CONST TRACE_WORKGROUP_Y = 8u;
VKADF_CONST PROBE_WORKGROUP = 64u;

// Output flags of the tracer: which optional images are written.
VKADF_CONST OUTPUT_DEPTH = 1u;
VKADF_CONST OUTPUT_NORMAL = 2u;
VKADF_CONST OUTPUT_STATS = 4u;
VKADF_CONST OUTPUT_HW_DEPTH = 8u;
// Shading flags, in the same byte as the output flags.
VKADF_CONST SHADE_SOFT_SHADOWS = 16u;       // shadows of the key light traced through the ADF
VKADF_CONST SHADE_AMBIENT_OCCLUSION = 32u;  // occlusion from distances along the normal

// Push constants of trace.comp (exactly 128 bytes, the guaranteed minimum). The tracer works
// in root units of the ADF's own space: the host side folds the camera, the model transform
// and the root cube into these vectors. The ray of pixel (i, j) of a W x H image is
//     x = 2 (i + 0.5) / W - 1,   y = 1 - 2 (j + 0.5) / H,
//     direction = normalize(forward + x right + y up)      (bench/CONVENTIONS.md)
struct TraceParams {
    vec4 eye;       // xyz: ray origin (root units); w: hit epsilon (root units)
    vec4 forward;   // xyz: direction through the image centre (not normalized); w: step scale
    vec4 right;     // xyz: d direction / d x; w: world units per root unit along the ray
    vec4 up;        // xyz: d direction / d y; w: 0
    vec4 depth_z;   // clip z of a hit point p (root units) = dot(depth_z, vec4(p, 1))
    vec4 depth_w;   // clip w likewise: hardware depth = clip z / clip w (OUTPUT_HW_DEPTH)
    vec4 rotation;  // unit quaternion (x, y, z, w): ADF space -> world, for normals
    uvec4 size;     // x: width, y: height, z: max steps | view << 16, w: outputs and shading flags | max level << 8
};

// Push constants of probe.comp: reconstruct at a list of world points.
struct ProbeParams {
    vec4 root;       // xyz: root min; w: root side
    uvec4 count;     // x: number of points
};

// Per-pixel statistics written with OUTPUT_STATS (r32ui): steps | cells << 16.
VKADF_CONST STATS_CELLS_SHIFT = 16u;

#ifdef __cplusplus
static_assert(sizeof(TraceParams) == 128, "push constants must stay within 128 bytes");
}  // namespace vkadf::layout
#endif
#endif
