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

// The cubic Hermite weights of p0, m0, p1, m1 at s, and their derivatives in s.
vec4 hermite_weights(float s) {
    float s2 = s * s;
    return vec4(1.0 + s2 * (2.0 * s - 3.0), s + s2 * (s - 2.0), s2 * (3.0 - 2.0 * s), s2 * (s - 1.0));
}
vec4 hermite_slopes(float s) {
    float s2 = s * s;
    return vec4(6.0 * s2 - 6.0 * s, 3.0 * s2 - 4.0 * s + 1.0, -6.0 * s2 + 6.0 * s, 3.0 * s2 - 2.0 * s);
}
float weigh(vec4 w, float p0, float m0, float p1, float m1) { return w.x * p0 + w.y * m0 + w.z * p1 + w.w * m1; }
vec2 weigh(vec4 w, vec2 p0, vec2 m0, vec2 p1, vec2 m1) { return w.x * p0 + w.y * m0 + w.z * p1 + w.w * m1; }
vec4 weigh(vec4 w, vec4 p0, vec4 m0, vec4 p1, vec4 m1) { return w.x * p0 + w.y * m0 + w.z * p1 + w.w * m1; }

vec4 hermite_step(vec4 p0, vec4 p1, vec4 m0, vec4 m1, float s, int axis) {
    vec4 r = weigh(hermite_weights(s), p0, m0, p1, m1);
    r[1 + axis] = weigh(hermite_slopes(s), p0.x, m0.x, p1.x, m1.x);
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

// ---- The tracer's form ------------------------------------------------------------------------
// The sphere-tracing steps need the value alone, at many points of one cell. What depends only
// on the cell is done once, when the cell is loaded (value_cell()), so that a step does only
// what depends on the point: the 4 x-edges, side by side in the lanes of a vec4 (edges (j,k) =
// 00, 10, 01, 11), are cubics in u in power form, and the y and z derivatives that the later
// steps need are lines in u, already times the cell side. Equal to reconstruct() in exact
// arithmetic; the probe test holds the two together.
struct ValueCell {
    vec4 c0, c1, c2, c3;  // the x-edges: c0 + c1 u + c2 u^2 + c3 u^3 (trilinear: c0 + c1 u)
    vec4 gy, dgy;         // h fy along the x-edges: gy + u dgy (pseudo-tricubic)
    vec4 gz, dgz;         // h fz along the x-edges: gz + u dgz (pseudo-tricubic)
    Cell cell;            // tricubic and trilinear-normals: they evaluate from the corners
    float h;
};

ValueCell value_cell(Cell c, float h) {
    ValueCell r;
    r.cell = c;
    r.h = h;
    // Corners (0,j,k) and (1,j,k) of the four x-edges.
    vec4 a0 = vec4(c.v[0].x, c.v[2].x, c.v[4].x, c.v[6].x), a1 = vec4(c.v[1].x, c.v[3].x, c.v[5].x, c.v[7].x);
    r.c0 = a0;
    r.c1 = a1 - a0;
    r.c2 = r.c3 = r.gy = r.dgy = r.gz = r.dgz = vec4(0.0);
    if (MODE != MODE_PSEUDO_TRICUBIC) return r;
    vec4 m0 = h * vec4(c.v[0].y, c.v[2].y, c.v[4].y, c.v[6].y), m1 = h * vec4(c.v[1].y, c.v[3].y, c.v[5].y, c.v[7].y);
    r.c1 = m0;
    r.c3 = m0 + m1 - 2.0 * (a1 - a0);
    r.c2 = (a1 - a0) - m0 - r.c3;
    r.gy = h * vec4(c.v[0].z, c.v[2].z, c.v[4].z, c.v[6].z);
    r.dgy = h * vec4(c.v[1].z, c.v[3].z, c.v[5].z, c.v[7].z) - r.gy;
    r.gz = h * vec4(c.v[0].w, c.v[2].w, c.v[4].w, c.v[6].w);
    r.dgz = h * vec4(c.v[1].w, c.v[3].w, c.v[5].w, c.v[7].w) - r.gz;
    return r;
}

// Tricubic's value: its x-steps interpolate the derivatives by Hermite too, per point.
float tricubic_value(Cell c, vec3 uvw, float h) {
    vec4 a0 = vec4(c.v[0].x, c.v[2].x, c.v[4].x, c.v[6].x), a1 = vec4(c.v[1].x, c.v[3].x, c.v[5].x, c.v[7].x);
    vec4 gx0 = vec4(c.v[0].y, c.v[2].y, c.v[4].y, c.v[6].y), gx1 = vec4(c.v[1].y, c.v[3].y, c.v[5].y, c.v[7].y);
    vec4 gy0 = vec4(c.v[0].z, c.v[2].z, c.v[4].z, c.v[6].z), gy1 = vec4(c.v[1].z, c.v[3].z, c.v[5].z, c.v[7].z);
    vec4 gz0 = vec4(c.v[0].w, c.v[2].w, c.v[4].w, c.v[6].w), gz1 = vec4(c.v[1].w, c.v[3].w, c.v[5].w, c.v[7].w);
    vec4 fxy0 = vec4(c.m[0].x, c.m[2].x, c.m[4].x, c.m[6].x), fxy1 = vec4(c.m[1].x, c.m[3].x, c.m[5].x, c.m[7].x);
    vec4 fxz0 = vec4(c.m[0].y, c.m[2].y, c.m[4].y, c.m[6].y), fxz1 = vec4(c.m[1].y, c.m[3].y, c.m[5].y, c.m[7].y);
    vec4 fyz0 = vec4(c.m[0].z, c.m[2].z, c.m[4].z, c.m[6].z), fyz1 = vec4(c.m[1].z, c.m[3].z, c.m[5].z, c.m[7].z);
    vec4 fxyz0 = vec4(c.m[0].w, c.m[2].w, c.m[4].w, c.m[6].w), fxyz1 = vec4(c.m[1].w, c.m[3].w, c.m[5].w, c.m[7].w);
    vec4 wu = hermite_weights(uvw.x), wv = hermite_weights(uvw.y), ww = hermite_weights(uvw.z);
    vec4 F = weigh(wu, a0, h * gx0, a1, h * gx1);
    vec4 Gy = weigh(wu, gy0, h * fxy0, gy1, h * fxy1);
    vec4 Gz = weigh(wu, gz0, h * fxz0, gz1, h * fxz1);
    vec4 Gyz = weigh(wu, fyz0, h * fxyz0, fyz1, h * fxyz1);
    // The y steps for the z-derivative carry Gyz as its tangent.
    vec2 Gzk = weigh(wv, Gz.xz, h * Gyz.xz, Gz.yw, h * Gyz.yw);
    vec2 Fk = weigh(wv, F.xz, h * Gy.xz, F.yw, h * Gy.yw);
    return weigh(ww, Fk.x, h * Gzk.x, Fk.y, h * Gzk.y);
}

// Pseudo-tricubic's x-edges at u: their values, and the tangents h fy, h fz along them.
vec4 x_edges(ValueCell c, float u, out vec4 Gy, out vec4 Gz) {
    Gy = c.gy + u * c.dgy;
    Gz = c.gz + u * c.dgz;
    return (c.c0 + u * c.c1) + (u * u) * (c.c2 + u * c.c3);  // Estrin's scheme: see cell_value()
}

// The reconstruction's value at uvw in [0,1]^3 (a little outside is fine: the cubics extend).
float cell_value(ValueCell c, vec3 uvw) {
    if (MODE == MODE_TRICUBIC) return tricubic_value(c.cell, uvw, c.h);
    float u = uvw.x, v = uvw.y, w = uvw.z;
    if (TRILINEAR_DISTANCE) {
        vec4 F = c.c0 + c.c1 * u;
        vec2 Fk = F.xz + (F.yw - F.xz) * v;
        return Fk.x + (Fk.y - Fk.x) * w;
    }
    // Each step of a ray waits for the last, and lavapipe runs one SIMD group at a time, so
    // what counts here is the longest chain of dependent operations more than their number: the
    // x-edges take two multiply-adds after u (Estrin's scheme), and in the y and z steps the
    // values of the step before come in last, after the weights and tangents that do not wait
    // for them. This took 2-3% off the pseudo-tricubic frame; Horner's form, with one more
    // dependent operation, took 3% off the instructions but nothing off the time.
    vec4 Gy, Gz;
    vec4 F = x_edges(c, u, Gy, Gz);
    vec4 wv = hermite_weights(v), ww = hermite_weights(w);
    vec2 Fk = wv.x * F.xz + (wv.z * F.yw + (wv.y * Gy.xz + wv.w * Gy.yw));
    vec2 Gzk = Gz.xz + (Gz.yw - Gz.xz) * v;
    return ww.x * Fk.x + (ww.z * Fk.y + (ww.y * Gzk.x + ww.w * Gzk.y));
}

// (value, gradient) with the gradient in the cell's coordinates (d/du, d/dv, d/dw: divide by h
// for root units), from the tracer's form: the same duals as reconstruct(), so that the tracer
// need not keep the Cell through its walk as well for the hit's normal.
vec4 cell_field(ValueCell c, vec3 uvw) {
    if (MODE == MODE_TRICUBIC || MODE == MODE_TRILINEAR_NORMALS)
        return reconstruct(c.cell, uvw, c.h) * vec4(1.0, c.h, c.h, c.h);
    float u = uvw.x, v = uvw.y, w = uvw.z;
    if (MODE == MODE_TRILINEAR) {
        vec4 F = c.c0 + c.c1 * u;  // the x-edges; d/du = c1
        vec2 Fk = F.xz + (F.yw - F.xz) * v, Fku = c.c1.xz + (c.c1.yw - c.c1.xz) * v, Fkv = F.yw - F.xz;
        return vec4(Fk.x + (Fk.y - Fk.x) * w, Fku.x + (Fku.y - Fku.x) * w, Fkv.x + (Fkv.y - Fkv.x) * w, Fk.y - Fk.x);
    }
    vec4 Gy, Gz;
    vec4 F = x_edges(c, u, Gy, Gz);
    vec4 Fu = c.c1 + u * (2.0 * c.c2 + 3.0 * u * c.c3);
    vec4 wv = hermite_weights(v), sv = hermite_slopes(v);
    vec2 Fk = weigh(wv, F.xz, Gy.xz, F.yw, Gy.yw);
    vec2 Fku = weigh(wv, Fu.xz, c.dgy.xz, Fu.yw, c.dgy.yw);
    vec2 Fkv = weigh(sv, F.xz, Gy.xz, F.yw, Gy.yw);
    vec2 Gzk = Gz.xz + (Gz.yw - Gz.xz) * v;
    vec2 Gzku = c.dgz.xz + (c.dgz.yw - c.dgz.xz) * v;
    vec2 Gzkv = Gz.yw - Gz.xz;
    vec4 ww = hermite_weights(w), sw = hermite_slopes(w);
    return vec4(weigh(ww, Fk.x, Gzk.x, Fk.y, Gzk.y), weigh(ww, Fku.x, Gzku.x, Fku.y, Gzku.y),
                weigh(ww, Fkv.x, Gzkv.x, Fkv.y, Gzkv.y), weigh(sw, Fk.x, Gzk.x, Fk.y, Gzk.y));
}

#endif
