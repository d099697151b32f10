// The one definition of everything the CPU and the GPU must agree on: node encoding,
// the octree and corner hash as the GPU holds them, push constants of the tracer, the query and the probe.
// Included by C++ (engine/src/...) and by GLSL (shaders/*.comp). Keep it plain: only
// constants and structs built from 4-component vectors and scalars, so that std430 /
// push-constant layout and C++ layout match without padding rules.
#ifndef VKADF_LAYOUT_H
#define VKADF_LAYOUT_H

#ifdef __cplusplus
#include <bit>
#include <cstdint>
#include <glm/glm.hpp>
namespace vkadf::layout {
using uint = std::uint32_t;
using vec4 = glm::vec4;
using vec3 = glm::vec3;
using uvec4 = glm::uvec4;
using uvec3 = glm::uvec3;
using glm::abs;
using glm::max;
using vec2 = glm::vec2;
using glm::dot;
using glm::min;
#define VKADF_CONST inline constexpr uint
#define VKADF_CONSTF inline constexpr float
#define VKADF_FN inline
inline uint bitCount(uint x) { return uint(std::popcount(x)); }  // GLSL's name
#else
#define VKADF_CONST const uint
#define VKADF_CONSTF const float
#define VKADF_FN
#endif
// Every packed word below is read and written through the functions next to it (PNanoVDB's
// way), never by a mask at the call site.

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
// A node word is  type << FILE_NODE_TYPE_SHIFT | payload; the types are the file's own
// numbering (FILE_NODE_*), not the GPU's child kinds (KIND_*, below).
VKADF_CONST FILE_NODE_TYPE_SHIFT = 30u;
VKADF_CONST FILE_NODE_PAYLOAD_MASK = 0x3FFFFFFFu;
VKADF_CONST FILE_NODE_INTERNAL = 0u;  // payload: index of the first child node
VKADF_CONST FILE_NODE_SURFACE = 1u;   // payload: leaf index; the surface may cross this cell
VKADF_CONST FILE_NODE_EMPTY = 2u;     // payload: leaf index; the exact surface is provably
                                      // not in this cell (|d(centre)| > half diagonal)
VKADF_CONST MAX_LEVEL = 12u;          // deepest level a file may hold (root is level 0)
VKADF_FN uint file_node(uint type, uint payload) { return (type << FILE_NODE_TYPE_SHIFT) | payload; }
VKADF_FN uint file_node_type(uint word) { return word >> FILE_NODE_TYPE_SHIFT; }
VKADF_FN uint file_node_payload(uint word) { return word & FILE_NODE_PAYLOAD_MASK; }

// Each leaf has CORNERS_PER_LEAF uint32 indices of corner samples (corner c = i + 2j + 4k).
// That is the octree of .adf files and of the C++ reference; the GPU holds it as below.
VKADF_CONST CORNERS_PER_LEAF = 8u;

// ---- The octree on the GPU ------------------------------------------------------------------
// The node buffer is an AdfHeader, the entry grid, then the internal nodes only, as uvec2,
// breadth-first. Leaves take no memory of their own: each internal node holds the kinds of its
// 8 children, and a surface leaf's corner samples are found from the leaf's position (the
// corner hash below).
//     node.x: kind of child c in bits 2c..2c+1 (KIND_*)
//     node.y: index of its first internal child; its internal children are consecutive, in
//             child order, so child c is node.y + (internal children before c).
// The entry grid spares every descent its first ENTRY_LEVEL steps: one uint per cell of level
// ENTRY_LEVEL (x fastest, then y, then z), kind | level << 2 | node << 6, describing the node
// that holds the cell: the internal node of the cell itself (level ENTRY_LEVEL), or the leaf
// that covers it, of that level or coarser (node: the leaf's parent, whose corner brick it reads on the
// image path; 0 for a root leaf).
VKADF_CONST ENTRY_LEVEL = 4u;
VKADF_CONST ENTRY_SIDE = 1u << ENTRY_LEVEL;
VKADF_CONST ENTRY_CELLS = ENTRY_SIDE * ENTRY_SIDE * ENTRY_SIDE;
VKADF_CONST ENTRY_NODE_SHIFT = 6u;
VKADF_CONST KIND_EMPTY = 0u;     // leaf the exact surface provably misses: crossed whole
VKADF_CONST KIND_SURFACE = 1u;   // leaf with corner samples
VKADF_CONST KIND_INTERNAL = 2u;
// A surface leaf (corner samples stored) whose reconstruction stays above the build's max error
// throughout the cell (cell_lower_bound in vkadf/reconstruct.h, from the corners as the GPU
// decodes them): farther from the surface than the ADF's own error bound, it holds no hit of a
// primary ray while the hit epsilon is at most that bound, so the tracer crosses it whole,
// without loading its corners (a larger epsilon traces it as a surface leaf). Everything that
// reads distances (probe, shadows, occlusion) uses its corners as a surface leaf's.
VKADF_CONST KIND_CLEAR = 3u;
VKADF_CONST KIND_INTERNAL_BITS = 0xAAAAu;  // the high bit of every child's kind
VKADF_CONST ENTRY_LEVEL_SHIFT = 2u;
VKADF_FN uint entry_word(uint kind, uint level, uint node) { return kind | (level << ENTRY_LEVEL_SHIFT) | (node << ENTRY_NODE_SHIFT); }
VKADF_FN uint entry_kind(uint entry) { return entry & 3u; }
VKADF_FN uint entry_level(uint entry) { return (entry >> ENTRY_LEVEL_SHIFT) & 15u; }
VKADF_FN uint entry_node(uint entry) { return entry >> ENTRY_NODE_SHIFT; }
// Of an internal node's child-kind word (node.x), child c's kind.
VKADF_FN uint child_kind(uint kinds, uint c) { return (kinds >> (2u * c)) & 3u; }
VKADF_FN uint child_kinds_with(uint kinds, uint c, uint kind) { return kinds | (kind << (2u * c)); }

struct AdfHeader {
    uvec4 tree;  // x: kind of the root, y: number of internal nodes, z: max level, w: mode
    uvec4 hash;  // x: bucket count, y: slot count, z: gradient format (GRADIENTS_*),
                 // w: the build's max error (relative to the root side) as float bits
};

// Shaders read the node buffer as a texel buffer of uvec2 (R32G32_UINT): the header is texels
// 0-3, entry i is component i % 2 of texel ENTRY_TEXELS + i / 2, and internal node n is texel
// NODE_TEXELS + n.
VKADF_CONST HEADER_TEXELS = 4u;
VKADF_CONST ENTRY_TEXELS = HEADER_TEXELS;
VKADF_CONST NODE_TEXELS = ENTRY_TEXELS + ENTRY_CELLS / 2u;

// ---- Corner samples: a perfect hash of corner positions -------------------------------------
// A corner is named by its position p on the grid of level MAX_LEVEL (0 <= p <= 2^MAX_LEVEL on
// each axis): a leaf of level L at integer cell position o has corner c = i + 2j + 4k at
// p = (o + (i, j, k)) << (MAX_LEVEL - L). Its slot in the corner buffer is
//     bucket = reduce_range(corner_hash(p, 0), bucket count)
//     seed   = bits 16 (bucket & 1) .. +15 of word bucket / 2 of the bucket buffer
//     slot   = reduce_range(corner_hash(p, seed + 1), slot count)
// The encoder (engine/src/format/gpu_layout.cpp) picks each bucket's seed so that no two
// corners share a slot (hash and displace). The corners of every leaf are stored: primary rays
// load only surface leaves', occlusion, shadows and queries any leaf's. A slot holds, per mode
// and gradient format:
//     trilinear:        fp16 f; two slots per uint (slot s in half s & 1)
//     pseudo-tricubic, trilinear-normals:
//         oct16:        one uint: fp16 f | octahedral unit gradient << 16 (two signed bytes,
//                       u then v, decoded by decode_octahedral)
//         fp16:         two uints: fp16 pairs (f, fx), (fy, fz)
//     tricubic:         as pseudo-tricubic, then two uints of fp16 pairs (fxy, fxz), (fyz, fxyz)
// oct16 gradients are unit vectors (the field is a distance). The builder tests its error with
// the values decoded exactly as here.
VKADF_CONST GRADIENTS_OCT16 = 0u;
VKADF_CONST GRADIENTS_FP16 = 1u;
VKADF_CONSTF OCT_STEPS = 127.0f;  // codes -127..127 per axis: 0 is exact, so are axis normals
VKADF_CONST MAX_CORNERS = 1u << 28;  // corner samples one ADF may hold (a file, the GPU)

// Half-uints (16 bits) per corner slot, from the table above: the one size both sides use.
VKADF_FN uint slot_halves(uint mode, uint gradients) {
    if (mode == MODE_TRILINEAR) return 1u;
    uint value_and_gradient = gradients == GRADIENTS_FP16 ? 4u : 2u;
    return mode == MODE_TRICUBIC ? value_and_gradient + 4u : value_and_gradient;
}

// Uints per texel of the corner buffer's view: 2 (R32G32_UINT) where a slot is exactly two uints
// (fp16 gradients, pseudo-tricubic or trilinear-normals), so that a corner is one texel fetch
// (lavapipe: one gather instead of two); 1 (R32_UINT) otherwise, with slots found by uint.
VKADF_FN uint corner_texel_uints(uint mode, uint gradients) {
    return mode != MODE_TRILINEAR && mode != MODE_TRICUBIC && gradients == GRADIENTS_FP16 ? 2u : 1u;
}

// Of a node's 8 child kinds (node.x), one bit (the high bit of the kind) per child that is
// KIND_INTERNAL (binary 10; KIND_CLEAR is 11): counted below child c, they say which of the
// node's internal children child c is.
VKADF_FN uint internal_child_bits(uint kinds) { return kinds & ~(kinds << 1u) & KIND_INTERNAL_BITS; }
// The node index of child c of the internal node (kinds, first internal child), c internal.
VKADF_FN uint internal_child(uint kinds, uint first, uint c) {
    return first + bitCount(internal_child_bits(kinds) & ((1u << (2u * c)) - 1u));
}

// A bucket's 16-bit seed, from the bucket buffer's word bucket / 2.
VKADF_FN uint bucket_seed(uint word, uint bucket) { return (word >> (16u * (bucket & 1u))) & 0xFFFFu; }
// Trilinear slots are fp16 halves: slot s is in word s / 2, at this shift.
VKADF_FN uint trilinear_slot_word(uint slot) { return slot >> 1u; }
VKADF_FN uint trilinear_slot_shift(uint slot) { return 16u * (slot & 1u); }

// lowbias32 (Chris Wellons' hash-prospector): a bijection on 32 bits with low bias.
VKADF_FN uint hash_mix(uint x) {
    x ^= x >> 16u;
    x *= 0x7feb352du;
    x ^= x >> 15u;
    x *= 0x846ca68bu;
    x ^= x >> 16u;
    return x;
}

// Hash of a corner position (each coordinate < 2^13) with a salt: one mix of the low 32 bits
// of the position, then the high 7 bits added outside the mix. For a fixed salt two corners
// can only share a hash by chance (the mix is a bijection), so a bucket whose keys collide
// under one seed is separated by another.
VKADF_FN uint corner_hash(uint x, uint y, uint z, uint salt) {
    uint a = x | (y << 13u) | (z << 26u);
    return hash_mix(a ^ (salt * 0x9E3779B9u)) ^ ((z >> 6u) * 0x85EBCA6Bu);
}

// floor(h * n / 2^32): a value in 0..n-1 without a division (Lemire's range reduction).
VKADF_FN uint reduce_range(uint h, uint n) {
#ifdef __cplusplus
    return uint((std::uint64_t(h) * n) >> 32);
#else
    uint high, low;
    umulExtended(h, n, high, low);
    return high;
#endif
}

// The octahedral coordinates in [-1, 1]^2 of a slot word (bytes 2 and 3: signed, -127..127).
// Shifts and one multiply, the same in C++ and GLSL (a division might round differently).
VKADF_FN vec2 octahedral_coordinates(uint word) {
    return vec2(float(int(word << 8u) >> 24), float(int(word) >> 24)) * (1.0f / OCT_STEPS);
}

// The unit vector of octahedral coordinates e in [-1, 1]^2.
VKADF_FN vec3 decode_octahedral(vec2 e) {
    vec3 n = vec3(e.x, e.y, 1.0f - abs(e.x) - abs(e.y));
    float t = max(-n.z, 0.0f);
    n.x += n.x >= 0.0f ? -t : t;
    n.y += n.y >= 0.0f ? -t : t;
    // 1 / |n| without a square root or a division, which lavapipe pays for 8 times per cell
    // load: |n|^2 lies in [1/3, 1], where a quadratic (interpolating at the Chebyshev nodes) and
    // one Newton step give it to 3.3e-4. The C++ side decodes with this same code.
    float q = dot(n, n);
    float r = 2.4551976f + q * (-2.6462173f + q * 1.2008073f);
    r = r * (1.5f - 0.5f * q * r * r);
    return n * r;
}

// ---- Corner samples: bricks in a 3D image (the other corner path) ---------------------------
// A GpuAdf holds its corners either in the hash above (CORNERS_HASH: smallest, and fastest on
// CPU devices) or in bricks of a 3D image (CORNERS_IMAGE: 8 independent texel fetches from one
// small block, which GPUs cache well). Every internal node n of the GPU octree owns brick n: the
// BRICK_SIDE^3 corners of its 8 children (a corner shared by two children is one texel), whatever
// the children's kinds; so a leaf's brick is its parent's node index, found by the descent
// itself, and its corner c = i + 2j + 4k is brick texel (cell & 1) + (i, j, k). A leaf of the
// entry grid (level <= ENTRY_LEVEL) has its parent's node index in its entry word's node field;
// a root leaf (no internal node) has brick 0 to itself. Bricks of a scene's ADFs are numbered
// one after the other: the instance record's corner base is the ADF's first brick.
// Brick b lies at brick position (b & (2^rx - 1), (b >> rx) & (2^ry - 1), b >> (rx + ry)) of the
// image, rx and ry the image's brick rows as powers of two (the image's size says them), one
// texel per corner holding the words of the corner's hash slot, bit for bit (so both paths
// decode, and reconstruct, alike), in the unsigned format brick_format() names:
//     trilinear:                        R16_UINT, the fp16 f
//     oct16 gradients (not tricubic):   R32_UINT, the slot's uint
//     fp16 gradients (not tricubic):    R32G32_UINT, the slot's two uints
//     tricubic:                         R32G32B32A32_UINT, the slot's 3 (oct16) or 4 uints
VKADF_CONST CORNERS_HASH = 0u;
VKADF_CONST CORNERS_IMAGE = 1u;
VKADF_CONST BRICK_SIDE = 3u;
// Halves per corner of a brick: its texel's (a tricubic oct16 slot's 6 padded to 8).
VKADF_FN uint brick_corner_halves(uint mode, uint gradients) {
    return mode == MODE_TRICUBIC ? 8u : slot_halves(mode, gradients);
}
// The texel of corner `at` (0..2 each) of brick b.
VKADF_FN uvec3 brick_corner(uint b, uint row_shift_x, uint row_shift_y, uvec3 at) {
    uvec3 brick = uvec3(b & ((1u << row_shift_x) - 1u), (b >> row_shift_x) & ((1u << row_shift_y) - 1u),
                        b >> (row_shift_x + row_shift_y));
    return brick * BRICK_SIDE + at;
}

// ---- Descriptor bindings (set 0) --------------------------------------------------------------
// The ADF is three uniform texel buffers, not storage buffers: lavapipe loads a storage buffer
// lane by lane in a branchy loop, but fetches texels as one straight-line gather, which took a
// quarter off the pseudo-tricubic frame. Texel buffers also allow 4x the elements there.
VKADF_CONST BINDING_NODES = 0u;    // uniform texel buffer R32G32_UINT: header, entries, nodes
VKADF_CONST BINDING_BUCKETS = 1u;  // uniform texel buffer R32_UINT: two 16-bit corner-hash seeds each
VKADF_CONST BINDING_CORNERS = 2u;  // uniform texel buffer R32_UINT or R32G32_UINT (corner_texel_uints): the corner slots
VKADF_CONST BINDING_COLOUR = 3u;   // trace: storage image rgba8, the shaded colour
VKADF_CONST BINDING_DEPTH = 4u;    // trace: storage image r32f, t along the unit ray (world)
VKADF_CONST BINDING_NORMAL = 5u;   // trace: storage image rgba32f, unit normal (world), w = hit
VKADF_CONST BINDING_STATS = 6u;    // trace: storage image r32ui, steps | cells << 16
VKADF_CONST BINDING_HW_DEPTH = 7u; // trace: storage image r32f, clip z / clip w of the hit
VKADF_CONST BINDING_TILES = 8u;    // trace: uniform texel buffer R32_UINT, the tile list (below)
VKADF_CONST BINDING_INSTANCES = 9u;    // trace: uniform texel buffer R32G32B32A32_UINT, instance records (below)
VKADF_CONST BINDING_BVH = 10u;         // trace: uniform texel buffer R32G32B32A32_UINT, the instances' BVH (below)
VKADF_CONST BINDING_INSTANCE_ID = 11u; // trace: storage image r32ui, instance of the hit (below)
VKADF_CONST BINDING_CORNER_IMAGE = 12u; // trace and probe: sampled 3D image, the corner bricks
                                        // (CORNERS_IMAGE; a 1x1x1 stand-in for the hash path)
VKADF_CONST BINDING_FRAME = 13u;       // trace: uniform buffer TraceFrame (replayable frames; below)
// The GPU tile culling of replayable frames (cull_tiles.comp) binds the trace set too: it reads
// the BVH (10) and writes the tile list, the two VkDispatchIndirectCommand and TraceFrame's
// tiles.x through these storage views of the binding's own buffers.
VKADF_CONST BINDING_CULL_TILES = 14u;     // cull: storage buffer uint[], the tile list
VKADF_CONST BINDING_CULL_INDIRECT = 15u;  // cull: storage buffer uint[], the indirect commands
VKADF_CONST BINDING_CULL_FRAME = 16u;     // cull: storage buffer TraceFrame
VKADF_CONST BINDING_PROBE_POINTS = 3u;   // probe: storage buffer vec4 (world xyz)
VKADF_CONST BINDING_PROBE_RESULTS = 4u;  // probe: storage buffer vec4 (distance, gradient)
VKADF_CONST BINDING_PROBE_CELLS = 5u;    // probe: storage buffer uvec4 (leaf level, cell position)
// The query (vkadf/query.h) binds the ADF (0-2), the instances and their BVH (9, 10) and these:
VKADF_CONST BINDING_QUERY_POINTS = 3u;   // query: storage buffer vec4 (world xyz; w unused)
VKADF_CONST BINDING_QUERY_RESULTS = 4u;  // query: storage buffer vec4 (world distance, world gradient)
// Where the host made its points buffer for a texel view too (QueryBuffers::points_texel_view),
// the points come instead through this view of it, R32G32B32A32_UINT (the floats' bits): lavapipe
// loads a storage buffer lane by lane and component by component, an eighth of a one-instance
// query's work, and fetches texels as one gather. (An image store of the results cost more than
// the storage buffer's stores, so the results stay in binding 4.)
VKADF_CONST BINDING_QUERY_POINT_TEXELS = 5u;  // query: uniform texel buffer, the points

// Specialization constants of every pipeline: the reconstruction mode (MODE_*), the gradient
// format (GRADIENTS_*), the corner path (CORNERS_*) and, for the tracer, whether the shading effects (soft shadows, ambient
// occlusion) are compiled in and whether it traces at all (misses only: the tiles whose rays
// cannot reach a cell that can hold the surface). Pipeline i of a shader has mode i % MODE_COUNT, gradient
// format (i / MODE_COUNT) % 2, effects (i / (2 MODE_COUNT)) % 2, misses-only
// (i / (4 MODE_COUNT)) % 2, corner path (i / (8 MODE_COUNT)) % 2 and frame source i / (16 MODE_COUNT).
// Both are variants of their own because lavapipe runs every instruction
// that is compiled in, under a mask, even where no lane needs it: an if skips nothing, and a
// loop runs its body at least once (7 ms of a 512² frame for the effects; a tile of misses
// costs the tracer's whole code once).
VKADF_CONST SPEC_MODE = 0u;
VKADF_CONST SPEC_GRADIENTS = 1u;
VKADF_CONST SPEC_EFFECTS = 2u;
VKADF_CONST SPEC_MISSES_ONLY = 3u;
// Not a variant: one value per device, whether halves are decoded exactly (numerics.glsl).
VKADF_CONST SPEC_EXACT_HALVES = 4u;
VKADF_CONST SPEC_CORNERS = 5u;
// The tracer of replayable frames: its camera and tile counts come from the binding's frame
// buffer (TraceFrame, below), not from push constants.
VKADF_CONST SPEC_FRAME_FROM_BUFFER = 6u;
VKADF_CONST PIPELINE_VARIANTS = 32u * MODE_COUNT;

// ---- Tracer ---------------------------------------------------------------------------------
VKADF_CONST VIEW_SHADED = 0u;
VKADF_CONST VIEW_NORMALS = 1u;
VKADF_CONST VIEW_LEVEL_HEATMAP = 2u;
VKADF_CONST VIEW_STEPS_HEATMAP = 3u;
// The shading's factors themselves, as grey (not sRGB-encoded): 1 = open / lit, 0 = enclosed /
// in shadow; misses 0 with alpha 0. They need the effects variant.
VKADF_CONST VIEW_OCCLUSION = 4u;
VKADF_CONST VIEW_SHADOW = 5u;

// Sharpness k of the soft shadows (Quilez's min of k f / t): the tracer's, and the host-geometry
// pass's default; larger is harder, towards the hard-shadow limit.
VKADF_CONSTF SOFT_SHADOW_SHARPNESS = 16.0f;
// Ambient occlusion (scene.glsl, occlusion_estimate): the axes fixed in the world along which it
// reads one distance each, and how far out the tracer reads, in root units of the hit instance
// (the host-geometry pass's default radius, in world units, is this times the largest
// instance's scale).
VKADF_CONST OCCLUSION_AXES = 8u;
VKADF_CONSTF OCCLUSION_RADIUS = 0.05f;

VKADF_CONST TRACE_WORKGROUP_X = 8u;  // lavapipe runs narrower groups ~100x slower
VKADF_CONST TRACE_WORKGROUP_Y = 8u;
VKADF_CONST PROBE_WORKGROUP = 64u;
VKADF_CONST QUERY_WORKGROUP = 64u;

// Output flags of the tracer: which optional images are written.
VKADF_CONST OUTPUT_DEPTH = 1u;
VKADF_CONST OUTPUT_NORMAL = 2u;
VKADF_CONST OUTPUT_STATS = 4u;
VKADF_CONST OUTPUT_HW_DEPTH = 8u;
// Shading flags, in the same byte as the output flags.
VKADF_CONST SHADE_SOFT_SHADOWS = 16u;       // shadows of the key light traced through the ADF
VKADF_CONST SHADE_AMBIENT_OCCLUSION = 32u;  // occlusion from distances around the normal
VKADF_CONST TRACE_CROSS_CLEAR = 64u;        // primary rays cross clear leaves whole (KIND_CLEAR)
VKADF_CONST OUTPUT_INSTANCE = 512u;         // write the instance target
VKADF_CONST OUTPUT_LINEAR_COLOUR = 128u;    // colour values linear, not sRGB-encoded
VKADF_CONST OUTPUT_TRANSPARENT_MISSES = 256u;  // colour alpha 0 where the ray misses

// Push constants of trace.comp (at most 128 bytes, the guaranteed minimum): the camera in world
// space, for the BVH of instance bounds. The ray of pixel (i, j) of a W x H image is
//     x = 2 (i + 0.5) / W - 1,   y = 1 - 2 (j + 0.5) / H,
//     direction = normalize(forward + x right + y up)      (docs/conventions.md)
// and each instance record carries the same camera in the root units of its ADF, where its
// rays are traced.
struct TraceParams {
    vec4 eye;       // xyz: ray origin (world); w: hit epsilon (root units)
    vec4 forward;   // xyz: direction through the image centre (not normalized); w: step scale
    vec4 right;     // xyz: d direction / d x; w: the instance count, as uint bits
    vec4 up;        // xyz: d direction / d y; w: the dispatch's first entry in the tile list,
                    // as uint bits: workgroup g renders the tile of entry w + g.x
    uvec4 size;     // x: width, y: height, z: steps_and_view(),
                    // w: output and shading flags (OUTPUT_*, SHADE_*, TRACE_*)
};

// A replayable frame's parameters (Tracer::write_frame), in the binding's host-visible uniform
// buffer: the push constants of an ordinary frame, and where the tile list's parts start.
struct TraceFrame {
    TraceParams params;  // up.w: 0 (the traced tiles start the list)
    uvec4 tiles;         // x: traced tiles (the misses start there), y: all tiles; z: culled on
                         // the GPU: TRACE_FRAME_CULL to cull, 0 to trace every tile (x is then
                         // written by cull_tiles.comp)
};
VKADF_CONST TRACE_FRAME_CULL = 1u;
// cull_tiles.comp: one workgroup, which counts the traced tiles and the misses in shared memory.
VKADF_CONST CULL_WORKGROUP = 256u;
// Uints from one VkDispatchIndirectCommand of the binding's indirect buffer to the next.
VKADF_CONST INDIRECT_STRIDE_UINTS = 4u;

// Push constants of probe.comp: reconstruct at a list of world points.
struct ProbeParams {
    vec4 root;       // xyz: root min; w: root side
    uvec4 count;     // x: number of points, y: the dispatch's first point (probe.cpp splits
                     // the points into dispatches of at most maxComputeWorkGroupCount[0] groups)
};

// ---- The host-geometry pass (host_light.comp) -------------------------------------------------
// Soft shadows and ambient occlusion from the instances onto the host's own raster geometry:
// one invocation per pixel of the host's depth buffer, which it turns back into a world point;
// the instance records and BVH are the ones Tracer::record wrote for the frame (bindings 9, 10).
VKADF_CONST BINDING_HOST_DEPTH = 3u;   // host light: combined image sampler, the host's depth (clip z / w)
VKADF_CONST BINDING_HOST_NORMAL = 4u;  // host light: combined image sampler, unit world normals in xyz
VKADF_CONST BINDING_HOST_LIGHT = 5u;   // host light: storage image rgba8: r shadow, g occlusion, a 1
VKADF_CONST HOST_LIGHT_WORKGROUP_X = 8u;
VKADF_CONST HOST_LIGHT_WORKGROUP_Y = 8u;
VKADF_CONST HOST_LIGHT_SHADOWS = 1u;    // HostLightParams::size.w: write soft shadows (else 1)
VKADF_CONST HOST_LIGHT_OCCLUSION = 2u;  // ambient occlusion (else 1)
VKADF_CONST HOST_LIGHT_NORMALS = 4u;    // normals from the normal image (else from the depth)
struct HostLightParams {
    vec4 inverse_view_projection[4];  // columns: clip (x, y, depth, 1) -> world, Vulkan NDC
    vec4 light;                       // xyz: unit direction towards the light (world); w: sharpness k
    vec4 extent;                      // x: occlusion radius, y: shadow ray offset (world units)
    uvec4 size;                       // x: width, y: height, z: instance count, w: HOST_LIGHT_* flags
};

// Push constants of query.comp: the points of a batch query against the instances.
struct QueryParams {
    uvec4 count;  // x: number of points, y: the dispatch's first point (record() splits the points
                  // into dispatches of at most maxComputeWorkGroupCount[0] groups), z: the
                  // instances in the BVH (scene_instances), w: unused
};

// The tile list: one uint per tile of TRACE_WORKGROUP_X x TRACE_WORKGROUP_Y pixels, x | y << 16
// (tile coordinates). record() writes it each frame, the tiles to trace first and the tiles
// of misses after them, and dispatches exactly as many workgroups as each part has entries,
// so that two dispatches cover any set of tiles whatever its shape.
VKADF_CONST TILE_Y_SHIFT = 16u;
// The tile test (frame_plan.cpp's TileProjection on the CPU, cull_tiles.comp on the GPU): a box
// reaches the tiles of the pixels between its corners' projections through the pinhole, less
// TILE_MARGIN_BEFORE and plus TILE_MARGIN_AFTER pixels (pixel i covers x in
// [2 i / W - 1, 2 (i + 1) / W - 1], its centre at i + 0.5), rounded out to whole tiles; none
// when every corner is behind the eye plane (s <= TILE_IN_FRONT along forward), all when only
// some are. The GPU computes in float and widens its rectangle by its rounding error.
VKADF_CONSTF TILE_MARGIN_BEFORE = 1.5f;
VKADF_CONSTF TILE_MARGIN_AFTER = 0.5f;
VKADF_CONSTF TILE_IN_FRONT = 1e-9f;
VKADF_FN uint tile_code(uint x, uint y) { return x | (y << TILE_Y_SHIFT); }
VKADF_FN uint tile_x(uint code) { return code & ((1u << TILE_Y_SHIFT) - 1u); }
VKADF_FN uint tile_y(uint code) { return code >> TILE_Y_SHIFT; }

// Per-pixel statistics written with OUTPUT_STATS (r32ui): steps | cells << 16.
VKADF_CONST STATS_CELLS_SHIFT = 16u;
VKADF_FN uint stats_word(uint steps, uint cells) { return min(steps, 0xFFFFu) | (min(cells, 0xFFFFu) << STATS_CELLS_SHIFT); }
VKADF_FN uint stats_steps(uint word) { return word & ((1u << STATS_CELLS_SHIFT) - 1u); }
VKADF_FN uint stats_cells(uint word) { return word >> STATS_CELLS_SHIFT; }
// TraceParams::size.z: max steps | view << 16.
VKADF_FN uint steps_and_view(uint max_steps, uint view) { return max_steps | (view << 16u); }
VKADF_FN uint max_steps_of(uint steps_and_view) { return steps_and_view & 0xFFFFu; }
VKADF_FN uint view_of(uint steps_and_view) { return steps_and_view >> 16u; }

// ---- Scenes: several ADFs, many instances -----------------------------------------------------
// A GpuAdf holds one or more ADFs of one mode and gradient format, one after the other in each
// of the three buffers: ADF a's node texels, bucket words and corner slots start at its bases,
// and every index inside it is relative to them, so each ADF is encoded as it would be alone.
// An instance places one ADF in the world by an affine map. record() writes one InstanceRecord
// per instance (INSTANCE_TEXELS uvec4 texels) and a BVH over the instances' world bounds; the
// tracer walks the BVH with the world ray and traces each instance the ray enters, in that
// ADF's root units, keeping the nearest hit.
VKADF_CONST INSTANCE_TEXELS = 16u;
VKADF_CONST MAX_INSTANCES = (1u << 24) - 1u;  // instance indices fit the instance target's 24 bits
// InstanceRecord texels (floats as uint bits where marked f):
//  0 eye       f xyz: the ray origin in the ADF's root units; w: flags (INSTANCE_*)
//  1 forward   f xyz: the camera's forward vector in root units; w f: world units per root unit
//                 along a ray (similarity transforms; 0 for the others, which take it per ray)
//  2 right     f xyz; w: node base (texel of the ADF's header in the node buffer)
//  3 up        f xyz; w: bucket base (first bucket word)
//  4 rotation  f (x, y, z, w) unit quaternion ADF -> world (similarity transforms)
//  5 normal_x  f xyz: row 0 of the normal matrix (inverse transpose, other transforms); w: corner base
//                 (hash path: first corner texel; image path: first brick)
//  6 normal_y  f xyz: row 1; w: the ADF's max level
//  7 normal_z  f xyz: row 2; w: the id written to the instance target
//  8 depth_z   f clip z of a hit point p (root units) = dot(depth_z, vec4(p, 1))
//  9 depth_w   f clip w likewise: hardware depth = clip z / clip w
// 10 colour    f rgb: multiplies the shaded colour; a f: the least world units per root unit
//                 over all directions (the root-to-world map's smallest singular value), so
//                 that a distance in root units times it bounds the world distance from below
// 11..13 world_to_root  f rows 0..2 of the world-to-root affine map (xyz linear, w translation):
//                 what effects and queries from a world point need (shadows, occlusion between
//                 instances)
// 14 occupied_min f xyz: the ADF's box of occupied cells (GpuAdfInfo), root units: every hit lies
// 15 occupied_max f xyz  inside it, and it is tighter than the world box a rotation makes of it
VKADF_CONST INSTANCE_SIMILARITY = 1u;  // a rotation, translation and uniform scale: shaded in root units

// The BVH: BVH_NODE_TEXELS uvec4 texels per node, depth first, node 0 the root:
//  0: f xyz bounds min (world); w: the right child's index (internal) or the instance (leaf)
//  1: f xyz bounds max; w: BVH_LEAF for a leaf, else 0 (the left child is the next node)
// Its depth is at most BVH_MAX_DEPTH levels of nodes (the builder keeps to it), so the walk's stack fits.
VKADF_CONST BVH_NODE_TEXELS = 2u;
VKADF_CONST BVH_LEAF = 1u;
VKADF_CONST BVH_MAX_DEPTH = 32u;

// The instance target (r32ui): the hit instance's id | min(instances entered, 255) << 24; a
// miss has id INSTANCE_MISS.
VKADF_CONST INSTANCE_ID_MASK = (1u << 24) - 1u;
VKADF_CONST INSTANCE_MISS = INSTANCE_ID_MASK;
VKADF_CONST INSTANCE_VISITS_SHIFT = 24u;
VKADF_FN uint instance_target_word(uint id, uint visits) { return id | (min(visits, 255u) << INSTANCE_VISITS_SHIFT); }
VKADF_FN uint instance_target_id(uint word) { return word & INSTANCE_ID_MASK; }
VKADF_FN uint instance_target_visits(uint word) { return word >> INSTANCE_VISITS_SHIFT; }

#ifdef __cplusplus
static_assert(sizeof(TraceParams) <= 128, "push constants must stay within 128 bytes");
static_assert(sizeof(HostLightParams) <= 128, "push constants must stay within 128 bytes");
}  // namespace vkadf::layout
#endif
#endif
