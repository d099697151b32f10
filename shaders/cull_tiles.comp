#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
// Tile culling of a replayable frame on the GPU, recorded before the trace dispatches: from the
// frame's world camera and the instances' BVH (what write_frame() wrote), each 8x8 tile is traced
// or written as misses by the CPU's test (layout.h, "The tile list": a box reaches the tiles its
// corners project to), here on each BVH node's world box. It writes the tile list (traced tiles
// from the front, misses from the back), the two indirect dispatches and TraceFrame's tiles.x.
// Computed in float, every rectangle is widened by a bound on its rounding error, and a camera
// or a corner too close to the bound's edge traces every tile: the tiles it traces include the
// CPU's, so the image is the same (a traced tile whose rays all miss writes what a miss writes).
#include "layout.h"

// One workgroup: the counts stay in shared memory and the indirect commands are written once
// every tile is placed, without atomics on the indirect buffer that the frame would have to clear.
layout(local_size_x = CULL_WORKGROUP) in;

layout(set = 0, binding = BINDING_BVH) uniform usamplerBuffer bvh_texels;
layout(set = 0, binding = BINDING_CULL_FRAME, std430) buffer FrameBuffer { TraceFrame frame; };
layout(set = 0, binding = BINDING_CULL_TILES, std430) writeonly buffer TileList { uint tile_codes[]; };
layout(set = 0, binding = BINDING_CULL_INDIRECT, std430) writeonly buffer Indirect { uint indirect[]; };

shared uint traced_count;
shared uint miss_count;

// 2^-23, the float's relative spacing; the bounds below are generous multiples of it.
const float kEpsilon = 1.1920929e-7;
const float kSlack = 1.0 / 16.0;  // pixels

// The world camera as the test needs it: a point p lies at eye + s (forward + x right + y up)
// with (s, s x, s y) = M^-1 (p - eye), M = (forward, right, up); M^-1 is the adjugate's rows
// over det M.
struct Projection {
    vec3 eye;
    vec3 row_s, row_x, row_y;  // rows of det(M) M^-1
    float det;
    float error_per_length;    // |error of (s, s x, s y)| <= this * |p - eye|_1
    bool usable;
    uvec2 tiles;
    float width, height;
};

Projection make_projection(TraceParams params) {
    Projection p;
    vec3 f = params.forward.xyz, r = params.right.xyz, u = params.up.xyz;
    p.eye = params.eye.xyz;
    p.row_s = cross(r, u);
    p.row_x = cross(u, f);
    p.row_y = cross(f, r);
    p.det = dot(f, p.row_s);
    float lf = length(f), lr = length(r), lu = length(u);
    float product = lf * lr * lu;
    // How far M is from orthogonal columns (1 for the usual cameras): the float inverse's
    // relative error grows with it; past 1e4 the GPU traces every tile rather than bound it.
    float skew = product / abs(p.det);
    // Each adjugate entry is at most a product of two column lengths, so each entry of M^-1 is
    // at most product / (|det| min length); its float error, and that of the product with
    // p - eye, is a few epsilon of that times the skew (the rounding of det).
    float largest_entry = product / (abs(p.det) * min(lf, min(lr, lu)));
    p.error_per_length = 128.0 * kEpsilon * skew * largest_entry;
    // The CPU traces every tile where |det| < 1e-12 (TileProjection); so must this, through
    // det's own rounding.
    p.usable = abs(p.det) > 1e-12 + 16.0 * kEpsilon * product && skew <= 1e4 && !isinf(p.error_per_length) &&
               !isnan(p.error_per_length);
    p.width = float(params.size.x);
    p.height = float(params.size.y);
    p.tiles = uvec2((params.size.x + TRACE_WORKGROUP_X - 1u) / TRACE_WORKGROUP_X,
                    (params.size.y + TRACE_WORKGROUP_Y - 1u) / TRACE_WORKGROUP_Y);
    return p;
}

// A lower and an upper bound of n / d for n in [n - e, n + e], d in [d - e, d + e], d - e > 0.
vec2 ratio_bounds(float n, float d, float e) {
    float lo = n - e, hi = n + e;
    lo = lo / (lo >= 0.0 ? d + e : d - e);
    hi = hi / (hi >= 0.0 ? d - e : d + e);
    // The divisions' own rounding (Vulkan allows 2.5 ulp).
    return vec2(lo - 8.0 * kEpsilon * abs(lo), hi + 8.0 * kEpsilon * abs(hi));
}

// The first tile and one past the last covering pixels [lo, hi], as the CPU rounds them.
uint first_tile(float pixel, uint side, uint tiles) {
    return uint(clamp(floor(max(pixel, 0.0) / float(side)), 0.0, float(tiles - 1u)));
}

// The tiles [x0, x1) x [y0, y1) whose rays can reach the box [lo, hi] (a superset of the CPU's).
uvec4 reaching(Projection p, vec3 lo, vec3 hi) {
    uvec4 all_tiles = uvec4(0u, 0u, p.tiles);
    if (!p.usable) return all_tiles;
    float x_min = 1e38, x_max = -1e38, y_min = 1e38, y_max = -1e38;
    uint behind = 0u;
    for (uint c = 0u; c < 8u; ++c) {
        vec3 corner = vec3((c & 1u) != 0u ? hi.x : lo.x, (c & 2u) != 0u ? hi.y : lo.y, (c & 4u) != 0u ? hi.z : lo.z);
        vec3 d = corner - p.eye;
        vec3 v = vec3(dot(p.row_s, d), dot(p.row_x, d), dot(p.row_y, d)) / p.det;
        float e = p.error_per_length * (abs(d.x) + abs(d.y) + abs(d.z));
        if (any(isnan(v)) || any(isinf(v)) || isinf(e)) return all_tiles;
        if (v.x + e <= TILE_IN_FRONT) {  // behind for the CPU too
            ++behind;
            continue;
        }
        if (!(v.x - e > TILE_IN_FRONT)) return all_tiles;  // in front or behind: the CPU may see either
        vec2 x = ratio_bounds(v.y, v.x, e), y = ratio_bounds(v.z, v.x, e);
        x_min = min(x_min, x.x), x_max = max(x_max, x.y);
        y_min = min(y_min, y.x), y_max = max(y_max, y.y);
    }
    if (behind == 8u) return uvec4(0u);
    if (behind > 0u) return all_tiles;
    float i0 = (x_min + 1.0) * 0.5 * p.width - TILE_MARGIN_BEFORE, i1 = (x_max + 1.0) * 0.5 * p.width + TILE_MARGIN_AFTER;
    float j0 = (1.0 - y_max) * 0.5 * p.height - TILE_MARGIN_BEFORE, j1 = (1.0 - y_min) * 0.5 * p.height + TILE_MARGIN_AFTER;
    // The pixel arithmetic's rounding: a few epsilon of the magnitudes involved; and kSlack,
    // for the CPU's projections of single cells through each instance's camera in root units
    // (float, rounded from this one), which this box of them must still cover.
    i0 -= 8.0 * kEpsilon * (abs(i0) + p.width + 2.0) + kSlack;
    i1 += 8.0 * kEpsilon * (abs(i1) + p.width + 2.0) + kSlack;
    j0 -= 8.0 * kEpsilon * (abs(j0) + p.height + 2.0) + kSlack;
    j1 += 8.0 * kEpsilon * (abs(j1) + p.height + 2.0) + kSlack;
    if (!(i1 >= 0.0 && j1 >= 0.0 && i0 <= p.width && j0 <= p.height)) return uvec4(0u);
    return uvec4(first_tile(i0, TRACE_WORKGROUP_X, p.tiles.x), first_tile(j0, TRACE_WORKGROUP_Y, p.tiles.y),
                 first_tile(i1, TRACE_WORKGROUP_X, p.tiles.x) + 1u, first_tile(j1, TRACE_WORKGROUP_Y, p.tiles.y) + 1u);
}

bool covers(uvec4 rect, uvec2 tile) { return all(greaterThanEqual(tile, rect.xy)) && all(lessThan(tile, rect.zw)); }

// Whether a leaf of the BVH (2 instances - 1 nodes) reaches the tile. A node's box holds its
// children's, so a tile its rectangle misses is missed by every leaf below it (projection and
// rounding are monotonic). Each node is visited once at most; the bound only keeps the loop finite.
bool reached(Projection p, uvec2 tile, uint instances) {
    uint stack[BVH_MAX_DEPTH];
    uint top = 0u, node = 0u;
    for (uint visits = 0u; visits < 2u * instances; ++visits) {
        uvec4 a = texelFetch(bvh_texels, int(BVH_NODE_TEXELS * node));
        uvec4 b = texelFetch(bvh_texels, int(BVH_NODE_TEXELS * node + 1u));
        if (covers(reaching(p, uintBitsToFloat(a.xyz), uintBitsToFloat(b.xyz)), tile)) {
            if (b.w == BVH_LEAF) return true;
            if (top == BVH_MAX_DEPTH) return true;  // never for the builder's BVH; stay safe
            stack[top++] = a.w;
            ++node;
            continue;
        }
        if (top == 0u) return false;
        node = stack[--top];
    }
    return true;  // never for the builder's BVH; stay safe
}

void main() {
    TraceParams params = frame.params;
    Projection p = make_projection(params);
    uint instances = floatBitsToUint(params.right.w);  // in the BVH: the ones that can be hit
    bool cull = frame.tiles.z == TRACE_FRAME_CULL;
    uint count = p.tiles.x * p.tiles.y;
    if (gl_LocalInvocationIndex == 0u) {
        traced_count = 0u;
        miss_count = 0u;
    }
    barrier();
    for (uint t = gl_LocalInvocationIndex; t < count; t += CULL_WORKGROUP) {
        uvec2 tile = uvec2(t % p.tiles.x, t / p.tiles.x);
        bool traced = !cull || (instances > 0u && reached(p, tile, instances));
        uint code = tile_code(tile.x, tile.y);
        if (traced)
            tile_codes[atomicAdd(traced_count, 1u)] = code;
        else
            tile_codes[count - 1u - atomicAdd(miss_count, 1u)] = code;
    }
    barrier();
    if (gl_LocalInvocationIndex == 0u) {
        indirect[0] = traced_count;
        indirect[1] = 1u;
        indirect[2] = 1u;
        indirect[INDIRECT_STRIDE_UINTS] = miss_count;
        indirect[INDIRECT_STRIDE_UINTS + 1u] = 1u;
        indirect[INDIRECT_STRIDE_UINTS + 2u] = 1u;
        frame.tiles.x = traced_count;
    }
}
