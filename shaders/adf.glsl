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
    Leaf r;
    for (uint level = 0u; level <= MAX_LEVEL; ++level) {
        uint word = nodes[index];
        uint type = word >> NODE_TYPE_SHIFT;
        if (type != NODE_INTERNAL || level == MAX_LEVEL) {
            float scale = float(1u << level);
            uvec3 origin = q >> (MAX_LEVEL - level);
            r.node = index;
            r.type = type;
            r.leaf = word & NODE_PAYLOAD_MASK;
            r.level = level;
            r.size = 1.0 / scale;
            r.scale = scale;
            r.origin = vec3(origin);
            return r;
        }
        uint shift = MAX_LEVEL - 1u - level;
        uint child = ((q.x >> shift) & 1u) | (((q.y >> shift) & 1u) << 1) | (((q.z >> shift) & 1u) << 2);
        index = (word & NODE_PAYLOAD_MASK) + child;
    }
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

Cell load_cell(uint leaf) {
    Cell cell;
    for (uint c = 0u; c < 8u; ++c) {
        uint s = leaf_corners[leaf * CORNERS_PER_LEAF + c];
        if (MODE == MODE_TRICUBIC) {
            cell.v[c] = texelFetch(corner_image, texel_coord(2u * s), 0);
            cell.m[c] = texelFetch(corner_image, texel_coord(2u * s + 1u), 0);
        } else {
            cell.v[c] = texelFetch(corner_image, texel_coord(s), 0);
            cell.m[c] = vec4(0.0);
        }
    }
    return cell;
}

#endif
