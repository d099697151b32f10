// The ADF as the shaders see it: bindings, octree descent and cell loading (layout.h: "The
// octree on the GPU" and "Corner samples"). Mirrors engine/src/format/gpu_layout.cpp, whose
// C++ descent and corner lookup the tests hold against the reference octree.
#ifndef VKADF_ADF_GLSL
#define VKADF_ADF_GLSL

#include "layout.h"
#include "numerics.glsl"

layout(constant_id = 0) const uint MODE = MODE_PSEUDO_TRICUBIC;
layout(constant_id = 1) const uint GRADIENTS = GRADIENTS_OCT16;
layout(constant_id = 5) const uint CORNERS = CORNERS_HASH;  // SPEC_CORNERS: hash or image bricks


layout(set = 0, binding = BINDING_NODES) uniform usamplerBuffer node_texels;
layout(set = 0, binding = BINDING_BUCKETS) uniform usamplerBuffer bucket_texels;
layout(set = 0, binding = BINDING_CORNERS) uniform usamplerBuffer corner_texels;
layout(set = 0, binding = BINDING_CORNER_IMAGE) uniform utexture3D corner_image;  // CORNERS_IMAGE

// Where the ADF being read starts in each buffer (layout.h, "Scenes"; corner_base: its first
// brick on the image path): the tracer sets them for each instance it traces; 0 for one ADF.
uint node_base = 0u, bucket_base = 0u, corner_base = 0u;

// The buffers as layout.h describes them (texel indices are in range: see find_leaf()).
uvec4 header_hash() { return uvec4(texelFetch(node_texels, int(node_base + 2u)).xy, texelFetch(node_texels, int(node_base + 3u)).xy); }
uint entry_at(uint i) {
    uvec2 pair = texelFetch(node_texels, int(node_base + ENTRY_TEXELS + (i >> 1u))).xy;
    return (i & 1u) != 0u ? pair.y : pair.x;
}
uvec2 node_at(uint n) { return texelFetch(node_texels, int(node_base + NODE_TEXELS + n)).xy; }
uint bucket_word(uint i) { return texelFetch(bucket_texels, int(bucket_base + i)).x; }
uint corner_word(uint i) { return texelFetch(corner_texels, int(corner_base + i)).x; }

struct Leaf {
    uint type;       // KIND_SURFACE, KIND_CLEAR or KIND_EMPTY
    uint level;
    float size;      // cell side, root units
    float scale;     // 1 / size (a power of two)
    uvec3 cell;      // the cell's integer position at its level
    vec3 origin;     // the same as floats: cell_min * scale
    uint brick;      // its parent's node index: the brick of its corners (CORNERS_IMAGE)
};

// Local coordinates in the cell of a point in root units (as LeafLookup::uvw in C++).
vec3 cell_uvw(Leaf leaf, vec3 local) {
    return clamp(local * leaf.scale - leaf.origin, vec3(0.0), vec3(1.0));
}

// The point's cell on the finest grid (root units in, clamped to the root cube).
uvec3 finest_grid_cell(vec3 local) {
    local = clamp(local, vec3(0.0), vec3(1.0));
    const uint full = 1u << MAX_LEVEL;
    return min(uvec3(local * float(full)), uvec3(full - 1u));
}

// The cell at `level` that find_leaf() descends through for the point.
uvec3 leaf_grid_cell(vec3 local, uint level) { return finest_grid_cell(local) >> (MAX_LEVEL - level); }

// `local`: the point in root units. The same integer walk as find_leaf() in C++; the loop is
// bounded by MAX_LEVEL whatever the data. Every child index is in range: the encoder builds
// the nodes from a validated octree and checks them before upload.
Leaf find_leaf(vec3 local) {
    uvec3 q = finest_grid_cell(local);
    uvec3 e = q >> (MAX_LEVEL - ENTRY_LEVEL);
    uint entry = entry_at(e.x + ENTRY_SIDE * (e.y + ENTRY_SIDE * e.z));
    uint kind = entry_kind(entry);
    uint level = entry_level(entry);
    uint node = entry_node(entry);
    uint parent = node;  // a leaf entry names its parent
    for (; level < MAX_LEVEL && kind == KIND_INTERNAL; ++level) {
        parent = node;
        uint shift = MAX_LEVEL - 1u - level;
        uint child = ((q.x >> shift) & 1u) | (((q.y >> shift) & 1u) << 1) | (((q.z >> shift) & 1u) << 2);
        uvec2 n = node_at(node);
        kind = child_kind(n.x, child);
        node = internal_child(n.x, n.y, child);
    }
    float scale = float(1u << level);
    Leaf r;
    r.type = kind;
    r.level = level;
    r.size = 1.0 / scale;
    r.scale = scale;
    r.cell = q >> (MAX_LEVEL - level);
    r.origin = vec3(r.cell);
    r.brick = parent;
    return r;
}

// The slot of the corner at grid position p (layout.h: "Corner samples"); counts: the
// header's bucket and slot counts.
uint corner_slot(uvec3 p, uvec2 counts) {
    uint bucket = reduce_range(corner_hash(p.x, p.y, p.z, 0u), counts.x);
    uint seed = bucket_seed(bucket_word(bucket >> 1u), bucket);
    return reduce_range(corner_hash(p.x, p.y, p.z, seed + 1u), counts.y);
}

// Corner c = i + 2j + 4k: v = (f, fx, fy, fz), m = (fxy, fxz, fyz, fxyz) (tricubic only).
struct Cell {
    vec4 v[8];
    vec4 m[8];
};

vec4 corner_value(uint slot) {
    if (MODE == MODE_TRILINEAR)
        return vec4(unpack_halves(corner_word(trilinear_slot_word(slot)) >> trilinear_slot_shift(slot)).x, 0.0, 0.0, 0.0);
    if (corner_texel_uints(MODE, GRADIENTS) == 2u) {
        uvec2 words = texelFetch(corner_texels, int(corner_base + slot)).xy;  // the slot is the texel
        return vec4(unpack_halves(words.x), unpack_halves(words.y));
    }
    uint at = slot_halves(MODE, GRADIENTS) / 2u * slot;
    uint word = corner_word(at);
    if (GRADIENTS == GRADIENTS_FP16) return vec4(unpack_halves(word), unpack_halves(corner_word(at + 1u)));
    return vec4(unpack_halves(word).x, decode_octahedral(octahedral_coordinates(word)));
}

vec4 corner_partials(uint slot) {
    // The partials follow the value and gradient, which take what a pseudo-tricubic slot does.
    uint at = slot_halves(MODE, GRADIENTS) / 2u * slot + slot_halves(MODE_PSEUDO_TRICUBIC, GRADIENTS) / 2u;
    return vec4(unpack_halves(corner_word(at)), unpack_halves(corner_word(at + 1u)));
}

// A corner's (f, fx, fy, fz) and tricubic partials from the words of its slot (layout.h), as a
// brick texel holds them: the same decoding as corner_value(), so both paths agree bit for bit.
vec4 slot_value(uvec4 w) {
    if (MODE == MODE_TRILINEAR) return vec4(unpack_halves(w.x).x, 0.0, 0.0, 0.0);
    if (GRADIENTS == GRADIENTS_FP16) return vec4(unpack_halves(w.x), unpack_halves(w.y));
    return vec4(unpack_halves(w.x).x, decode_octahedral(octahedral_coordinates(w.x)));
}
vec4 slot_partials(uvec4 w) {
    return GRADIENTS == GRADIENTS_FP16 ? vec4(unpack_halves(w.z), unpack_halves(w.w))
                                       : vec4(unpack_halves(w.y), unpack_halves(w.z));
}
uvec4 brick_texel(uvec3 at) { return texelFetch(corner_image, ivec3(at), 0); }

// The leaf's 8 corners from its brick: 8 independent fetches, no chains.
Cell load_brick_cell(Leaf leaf) {
    Cell cell;
    uvec3 size = uvec3(textureSize(corner_image, 0));
    // The image is 2^rx x 2^ry bricks across (upload.cpp): its rows are powers of two.
    uint rx = uint(findLSB(size.x / BRICK_SIDE)), ry = uint(findLSB(size.y / BRICK_SIDE));
    uvec3 a = brick_corner(corner_base + leaf.brick, rx, ry, leaf.cell & 1u);
    uvec4 w0 = brick_texel(a), w1 = brick_texel(a + uvec3(1u, 0u, 0u));
    uvec4 w2 = brick_texel(a + uvec3(0u, 1u, 0u)), w3 = brick_texel(a + uvec3(1u, 1u, 0u));
    uvec4 w4 = brick_texel(a + uvec3(0u, 0u, 1u)), w5 = brick_texel(a + uvec3(1u, 0u, 1u));
    uvec4 w6 = brick_texel(a + uvec3(0u, 1u, 1u)), w7 = brick_texel(a + uvec3(1u, 1u, 1u));
    cell.v[0] = slot_value(w0);
    cell.v[1] = slot_value(w1);
    cell.v[2] = slot_value(w2);
    cell.v[3] = slot_value(w3);
    cell.v[4] = slot_value(w4);
    cell.v[5] = slot_value(w5);
    cell.v[6] = slot_value(w6);
    cell.v[7] = slot_value(w7);
    if (MODE == MODE_TRICUBIC) {
        cell.m[0] = slot_partials(w0);
        cell.m[1] = slot_partials(w1);
        cell.m[2] = slot_partials(w2);
        cell.m[3] = slot_partials(w3);
        cell.m[4] = slot_partials(w4);
        cell.m[5] = slot_partials(w5);
        cell.m[6] = slot_partials(w6);
        cell.m[7] = slot_partials(w7);
    } else {
        cell.m[0] = cell.m[1] = cell.m[2] = cell.m[3] = cell.m[4] = cell.m[5] = cell.m[6] = cell.m[7] = vec4(0.0);
    }
    return cell;
}

// The leaf's 8 corners, each found by its position. Written out corner by corner (no loop):
// see the note on reconstruct().
Cell load_cell(Leaf leaf) {
    if (CORNERS == CORNERS_IMAGE) return load_brick_cell(leaf);
    Cell cell;
    uint shift = MAX_LEVEL - leaf.level;
    uvec3 p0 = leaf.cell << shift, p1 = (leaf.cell + 1u) << shift;
    uvec2 counts = header_hash().xy;  // buckets, slots
    uint s0 = corner_slot(uvec3(p0.x, p0.y, p0.z), counts);
    uint s1 = corner_slot(uvec3(p1.x, p0.y, p0.z), counts);
    uint s2 = corner_slot(uvec3(p0.x, p1.y, p0.z), counts);
    uint s3 = corner_slot(uvec3(p1.x, p1.y, p0.z), counts);
    uint s4 = corner_slot(uvec3(p0.x, p0.y, p1.z), counts);
    uint s5 = corner_slot(uvec3(p1.x, p0.y, p1.z), counts);
    uint s6 = corner_slot(uvec3(p0.x, p1.y, p1.z), counts);
    uint s7 = corner_slot(uvec3(p1.x, p1.y, p1.z), counts);
    cell.v[0] = corner_value(s0);
    cell.v[1] = corner_value(s1);
    cell.v[2] = corner_value(s2);
    cell.v[3] = corner_value(s3);
    cell.v[4] = corner_value(s4);
    cell.v[5] = corner_value(s5);
    cell.v[6] = corner_value(s6);
    cell.v[7] = corner_value(s7);
    if (MODE == MODE_TRICUBIC) {
        cell.m[0] = corner_partials(s0);
        cell.m[1] = corner_partials(s1);
        cell.m[2] = corner_partials(s2);
        cell.m[3] = corner_partials(s3);
        cell.m[4] = corner_partials(s4);
        cell.m[5] = corner_partials(s5);
        cell.m[6] = corner_partials(s6);
        cell.m[7] = corner_partials(s7);
    } else {
        cell.m[0] = cell.m[1] = cell.m[2] = cell.m[3] = cell.m[4] = cell.m[5] = cell.m[6] = cell.m[7] = vec4(0.0);
    }
    return cell;
}

#endif
