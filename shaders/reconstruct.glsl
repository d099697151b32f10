// The three reconstructions as 7 one-dimensional steps; mirrors engine/src/format/reconstruct.cpp
// (read the comment there). Values are duals (value, d/du, d/dv, d/dw). MODE is a
// specialization constant, so each pipeline compiles only its own scheme.
#ifndef VKADF_RECONSTRUCT_GLSL
#define VKADF_RECONSTRUCT_GLSL

#include "adf.glsl"

// Modes whose distance is trilinear (trilinear-normals differs only in its normals).
const bool TRILINEAR_DISTANCE = MODE == MODE_TRILINEAR || MODE == MODE_TRILINEAR_NORMALS;

vec4 constant_dual(float value) { return vec4(value, 0.0, 0.0, 0.0); }

vec4 lerp_step(vec4 a, vec4 b, float s, int axis) {
    vec4 r = a + (b - a) * s;
    r[1 + axis] = b.x - a.x;
    return r;
}

vec4 hermite_step(vec4 p0, vec4 p1, vec4 m0, vec4 m1, float s, int axis) {
    float s2 = s * s, s3 = s2 * s;
    float h00 = 2.0 * s3 - 3.0 * s2 + 1.0, h10 = s3 - 2.0 * s2 + s;
    float h01 = -2.0 * s3 + 3.0 * s2, h11 = s3 - s2;
    vec4 r = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1;
    float d00 = 6.0 * s2 - 6.0 * s, d10 = 3.0 * s2 - 4.0 * s + 1.0;
    float d01 = -6.0 * s2 + 6.0 * s, d11 = 3.0 * s2 - 2.0 * s;
    r[1 + axis] = d00 * p0.x + d10 * m0.x + d01 * p1.x + d11 * m1.x;
    return r;
}

// Steps 1-4 for one x-edge between corners a = (0,j,k) and b = (1,j,k). The derivatives the
// later steps need are carried along: Gy, Gz (and Gyz for tricubic).
struct EdgeX {
    vec4 F, Gy, Gz, Gyz;
};

EdgeX x_edge(vec4 a, vec4 b, vec4 ma, vec4 mb, float u, float h) {
    EdgeX e;
    if (TRILINEAR_DISTANCE) {
        e.F = lerp_step(constant_dual(a.x), constant_dual(b.x), u, 0);
        e.Gy = e.Gz = e.Gyz = vec4(0.0);
    } else {
        e.F = hermite_step(constant_dual(a.x), constant_dual(b.x), constant_dual(h * a.y), constant_dual(h * b.y), u, 0);
        if (MODE == MODE_PSEUDO_TRICUBIC) {
            e.Gy = lerp_step(constant_dual(a.z), constant_dual(b.z), u, 0);
            e.Gz = lerp_step(constant_dual(a.w), constant_dual(b.w), u, 0);
            e.Gyz = vec4(0.0);
        } else {
            e.Gy = hermite_step(constant_dual(a.z), constant_dual(b.z), constant_dual(h * ma.x), constant_dual(h * mb.x), u, 0);
            e.Gz = hermite_step(constant_dual(a.w), constant_dual(b.w), constant_dual(h * ma.y), constant_dual(h * mb.y), u, 0);
            e.Gyz = hermite_step(constant_dual(ma.z), constant_dual(mb.z), constant_dual(h * ma.w), constant_dual(h * mb.w), u, 0);
        }
    }
    return e;
}

// Steps 5-6 for one k: the two x-edges j = 0 and j = 1. Returns F in .F and Gz in .Gz.
EdgeX y_step(EdgeX e0, EdgeX e1, float v, float h) {
    EdgeX r;
    r.Gy = r.Gyz = vec4(0.0);
    if (TRILINEAR_DISTANCE) {
        r.F = lerp_step(e0.F, e1.F, v, 1);
        r.Gz = vec4(0.0);
    } else {
        r.F = hermite_step(e0.F, e1.F, h * e0.Gy, h * e1.Gy, v, 1);
        r.Gz = MODE == MODE_PSEUDO_TRICUBIC ? lerp_step(e0.Gz, e1.Gz, v, 1)
                                            : hermite_step(e0.Gz, e1.Gz, h * e0.Gyz, h * e1.Gyz, v, 1);
    }
    return r;
}

// Returns (value, gradient) in root units; uvw in [0,1]^3, h the cell side. Written out
// without loops or dynamic indexing so that the compiler keeps everything in registers
// (lavapipe spills indexed local arrays to memory, which cost 4x in frame time).
vec4 reconstruct(Cell c, vec3 uvw, float h) {
    EdgeX x00 = x_edge(c.v[0], c.v[1], c.m[0], c.m[1], uvw.x, h);  // j = 0, k = 0
    EdgeX x10 = x_edge(c.v[2], c.v[3], c.m[2], c.m[3], uvw.x, h);  // j = 1, k = 0
    EdgeX x01 = x_edge(c.v[4], c.v[5], c.m[4], c.m[5], uvw.x, h);  // j = 0, k = 1
    EdgeX x11 = x_edge(c.v[6], c.v[7], c.m[6], c.m[7], uvw.x, h);  // j = 1, k = 1
    EdgeX y0 = y_step(x00, x10, uvw.y, h);
    EdgeX y1 = y_step(x01, x11, uvw.y, h);
    vec4 F = TRILINEAR_DISTANCE ? lerp_step(y0.F, y1.F, uvw.z, 2)
                                : hermite_step(y0.F, y1.F, h * y0.Gz, h * y1.Gz, uvw.z, 2);
    if (MODE == MODE_TRILINEAR_NORMALS) {
        // Smooth normals: the trilinear blend of the stored gradients (as in reconstruct.cpp).
        vec3 g00 = c.v[0].yzw + (c.v[1].yzw - c.v[0].yzw) * uvw.x;
        vec3 g10 = c.v[2].yzw + (c.v[3].yzw - c.v[2].yzw) * uvw.x;
        vec3 g01 = c.v[4].yzw + (c.v[5].yzw - c.v[4].yzw) * uvw.x;
        vec3 g11 = c.v[6].yzw + (c.v[7].yzw - c.v[6].yzw) * uvw.x;
        vec3 g0 = g00 + (g10 - g00) * uvw.y, g1 = g01 + (g11 - g01) * uvw.y;
        return vec4(F.x, g0 + (g1 - g0) * uvw.z);
    }
    return vec4(F.x, F.yzw / h);
}

// The value alone, for the sphere-tracing steps: the same 7 steps without the partials, the 4
// x-edges side by side in the lanes of a vec4 (edges (j,k) = 00, 10, 01, 11). Bit for bit the
// value component of reconstruct() in exact arithmetic; the probe test holds the two together.
vec4 hermite4(vec4 p0, vec4 p1, vec4 m0, vec4 m1, float s) {
    float s2 = s * s, s3 = s2 * s;
    return (2.0 * s3 - 3.0 * s2 + 1.0) * p0 + (s3 - 2.0 * s2 + s) * m0 + (-2.0 * s3 + 3.0 * s2) * p1 +
           (s3 - s2) * m1;
}

float reconstruct_value(Cell c, vec3 uvw, float h) {
    // Corners (0,j,k) and (1,j,k) of the four x-edges.
    vec4 a0 = vec4(c.v[0].x, c.v[2].x, c.v[4].x, c.v[6].x), a1 = vec4(c.v[1].x, c.v[3].x, c.v[5].x, c.v[7].x);
    if (TRILINEAR_DISTANCE) {
        vec4 F = a0 + (a1 - a0) * uvw.x;
        vec2 Fk = F.xz + (F.yw - F.xz) * uvw.y;
        return Fk.x + (Fk.y - Fk.x) * uvw.z;
    }
    vec4 gx0 = vec4(c.v[0].y, c.v[2].y, c.v[4].y, c.v[6].y), gx1 = vec4(c.v[1].y, c.v[3].y, c.v[5].y, c.v[7].y);
    vec4 gy0 = vec4(c.v[0].z, c.v[2].z, c.v[4].z, c.v[6].z), gy1 = vec4(c.v[1].z, c.v[3].z, c.v[5].z, c.v[7].z);
    vec4 gz0 = vec4(c.v[0].w, c.v[2].w, c.v[4].w, c.v[6].w), gz1 = vec4(c.v[1].w, c.v[3].w, c.v[5].w, c.v[7].w);
    vec4 F = hermite4(a0, a1, h * gx0, h * gx1, uvw.x);
    vec4 Gy, Gz;
    if (MODE == MODE_PSEUDO_TRICUBIC) {
        Gy = gy0 + (gy1 - gy0) * uvw.x;
        Gz = gz0 + (gz1 - gz0) * uvw.x;
    } else {
        vec4 fxy0 = vec4(c.m[0].x, c.m[2].x, c.m[4].x, c.m[6].x), fxy1 = vec4(c.m[1].x, c.m[3].x, c.m[5].x, c.m[7].x);
        vec4 fxz0 = vec4(c.m[0].y, c.m[2].y, c.m[4].y, c.m[6].y), fxz1 = vec4(c.m[1].y, c.m[3].y, c.m[5].y, c.m[7].y);
        vec4 fyz0 = vec4(c.m[0].z, c.m[2].z, c.m[4].z, c.m[6].z), fyz1 = vec4(c.m[1].z, c.m[3].z, c.m[5].z, c.m[7].z);
        vec4 fxyz0 = vec4(c.m[0].w, c.m[2].w, c.m[4].w, c.m[6].w), fxyz1 = vec4(c.m[1].w, c.m[3].w, c.m[5].w, c.m[7].w);
        Gy = hermite4(gy0, gy1, h * fxy0, h * fxy1, uvw.x);
        Gz = hermite4(gz0, gz1, h * fxz0, h * fxz1, uvw.x);
        vec4 Gyz = hermite4(fyz0, fyz1, h * fxyz0, h * fxyz1, uvw.x);
        // y steps for the z-derivative carry Gyz as its tangent (tricubic only).
        vec2 Gzk = hermite4(vec4(Gz.xz, 0.0, 0.0), vec4(Gz.yw, 0.0, 0.0), vec4(h * Gyz.xz, 0.0, 0.0),
                            vec4(h * Gyz.yw, 0.0, 0.0), uvw.y).xy;
        vec2 Fk = hermite4(vec4(F.xz, 0.0, 0.0), vec4(F.yw, 0.0, 0.0), vec4(h * Gy.xz, 0.0, 0.0),
                           vec4(h * Gy.yw, 0.0, 0.0), uvw.y).xy;
        return hermite4(vec4(Fk.x), vec4(Fk.y), vec4(h * Gzk.x), vec4(h * Gzk.y), uvw.z).x;
    }
    vec2 Fk = hermite4(vec4(F.xz, 0.0, 0.0), vec4(F.yw, 0.0, 0.0), vec4(h * Gy.xz, 0.0, 0.0),
                       vec4(h * Gy.yw, 0.0, 0.0), uvw.y).xy;
    vec2 Gzk = Gz.xz + (Gz.yw - Gz.xz) * uvw.y;
    return hermite4(vec4(Fk.x), vec4(Fk.y), vec4(h * Gzk.x), vec4(h * Gzk.y), uvw.z).x;
}

// The field at a point (root units) with a full descent: for the refinement and the probe.
vec4 sample_field(vec3 local, out Leaf leaf) {
    local = clamp(local, vec3(0.0), vec3(1.0));
    leaf = find_leaf(local);
    return reconstruct(load_cell(leaf), cell_uvw(leaf, local), leaf.size);
}

#endif
