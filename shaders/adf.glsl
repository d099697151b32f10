// The ADF as the shaders see it: bindings, octree descent and cell loading. Mirrors
// engine/src/format/octree.cpp (find_leaf) and reconstruct.cpp (cell_samples).
#ifndef VKADF_ADF_GLSL
#define VKADF_ADF_GLSL

#include "layout.h"

layout(constant_id = 0) const uint MODE = MODE_PSEUDO_TRICUBIC;

layout(std430, set = 0, binding = BINDING_NODES) readonly buffer Nodes { uint nodes[]; };
layout(std430, set = 0, binding = BINDING_LEAVES) readonly buffer Leaves { uint leaf_corners[]; };
layout(set = 0, binding = BINDING_CORNERS) uniform sampler3D corner_image;

struct Leaf {
    uint node;
    uint type;       // NODE_LEAF_SURFACE or NODE_LEAF_EMPTY
    uint leaf;
    uint level;
    float size;      // cell side, root units
    float scale;     // 1 / size (a power of two)
    vec3 origin;     // cell_min * scale: the cell's integer position at its level
};

// Local coordinates in the cell of a point in root units (as LeafLookup::uvw in C++).
vec3 cell_uvw(Leaf leaf, vec3 local) {
    return clamp(local * leaf.scale - leaf.origin, vec3(0.0), vec3(1.0));
}

// `local`: the point in root units. The same integer walk as find_leaf() in C++; the loop is
// bounded by MAX_LEVEL whatever the data (and the loader rejects deeper trees anyway).
Leaf find_leaf(vec3 local) {
    local = clamp(local, vec3(0.0), vec3(1.0));
    const uint full = 1u << MAX_LEVEL;
    uvec3 q = min(uvec3(local * float(full)), uvec3(full - 1u));
    uint index = 0u;
    uint word = nodes[0];
    uint level = 0u;
    for (; level < MAX_LEVEL && (word >> NODE_TYPE_SHIFT) == NODE_INTERNAL; ++level) {
        uint shift = MAX_LEVEL - 1u - level;
        uint child = ((q.x >> shift) & 1u) | (((q.y >> shift) & 1u) << 1) | (((q.z >> shift) & 1u) << 2);
        index = (word & NODE_PAYLOAD_MASK) + child;
        word = nodes[index];
    }
    float scale = float(1u << level);
    Leaf r;
    r.node = index;
    r.type = word >> NODE_TYPE_SHIFT;
    r.leaf = word & NODE_PAYLOAD_MASK;
    r.level = level;
    r.size = 1.0 / scale;
    r.scale = scale;
    r.origin = vec3(q >> (MAX_LEVEL - level));
    return r;
}

ivec3 texel_coord(uint t) {
    return ivec3(t % IMAGE_WIDTH, (t / IMAGE_WIDTH) % IMAGE_HEIGHT, t / (IMAGE_WIDTH * IMAGE_HEIGHT));
}

// Corner c = i + 2j + 4k: v = (f, fx, fy, fz), m = (fxy, fxz, fyz, fxyz) (tricubic only).
struct Cell {
    vec4 v[8];
    vec4 m[8];
};

vec4 corner_texel(uint s, uint k) {
    return texelFetch(corner_image, texel_coord(MODE == MODE_TRICUBIC ? 2u * s + k : s), 0);
}

// Written out corner by corner (no loop): see the note on reconstruct().
Cell load_cell(uint leaf) {
    Cell cell;
    uint base = leaf * CORNERS_PER_LEAF;
    uvec4 s0 = uvec4(leaf_corners[base + 0u], leaf_corners[base + 1u], leaf_corners[base + 2u], leaf_corners[base + 3u]);
    uvec4 s1 = uvec4(leaf_corners[base + 4u], leaf_corners[base + 5u], leaf_corners[base + 6u], leaf_corners[base + 7u]);
    cell.v[0] = corner_texel(s0.x, 0u);
    cell.v[1] = corner_texel(s0.y, 0u);
    cell.v[2] = corner_texel(s0.z, 0u);
    cell.v[3] = corner_texel(s0.w, 0u);
    cell.v[4] = corner_texel(s1.x, 0u);
    cell.v[5] = corner_texel(s1.y, 0u);
    cell.v[6] = corner_texel(s1.z, 0u);
    cell.v[7] = corner_texel(s1.w, 0u);
    if (MODE == MODE_TRICUBIC) {
        cell.m[0] = corner_texel(s0.x, 1u);
        cell.m[1] = corner_texel(s0.y, 1u);
        cell.m[2] = corner_texel(s0.z, 1u);
        cell.m[3] = corner_texel(s0.w, 1u);
        cell.m[4] = corner_texel(s1.x, 1u);
        cell.m[5] = corner_texel(s1.y, 1u);
        cell.m[6] = corner_texel(s1.z, 1u);
        cell.m[7] = corner_texel(s1.w, 1u);
    } else {
        cell.m[0] = cell.m[1] = cell.m[2] = cell.m[3] = cell.m[4] = cell.m[5] = cell.m[6] = cell.m[7] = vec4(0.0);
    }
    return cell;
}

#endif
