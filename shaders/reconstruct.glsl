// The three reconstructions as 7 one-dimensional steps; mirrors engine/src/format/reconstruct.cpp
// (read the comment there). Values are duals (value, d/du, d/dv, d/dw). MODE is a
// specialization constant, so each pipeline compiles only its own scheme.
#ifndef VKADF_RECONSTRUCT_GLSL
#define VKADF_RECONSTRUCT_GLSL

#include "adf.glsl"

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

// Returns (value, gradient) in root units; uvw in [0,1]^3, h the cell side.
vec4 reconstruct(Cell c, vec3 uvw, float h) {
    vec4 F_x[4], Gy_x[4], Gz_x[4], Gyz_x[4];  // index j + 2k
    for (int e = 0; e < 4; ++e) {
        int a = 2 * e, b = a + 1;  // corners (0,j,k) and (1,j,k)
        if (MODE == MODE_TRILINEAR) {
            F_x[e] = lerp_step(constant_dual(c.v[a].x), constant_dual(c.v[b].x), uvw.x, 0);
        } else {
            F_x[e] = hermite_step(constant_dual(c.v[a].x), constant_dual(c.v[b].x),
                                  constant_dual(h * c.v[a].y), constant_dual(h * c.v[b].y), uvw.x, 0);
            if (MODE == MODE_PSEUDO_TRICUBIC) {
                Gy_x[e] = lerp_step(constant_dual(c.v[a].z), constant_dual(c.v[b].z), uvw.x, 0);
                Gz_x[e] = lerp_step(constant_dual(c.v[a].w), constant_dual(c.v[b].w), uvw.x, 0);
            } else {
                Gy_x[e] = hermite_step(constant_dual(c.v[a].z), constant_dual(c.v[b].z),
                                       constant_dual(h * c.m[a].x), constant_dual(h * c.m[b].x), uvw.x, 0);
                Gz_x[e] = hermite_step(constant_dual(c.v[a].w), constant_dual(c.v[b].w),
                                       constant_dual(h * c.m[a].y), constant_dual(h * c.m[b].y), uvw.x, 0);
                Gyz_x[e] = hermite_step(constant_dual(c.m[a].z), constant_dual(c.m[b].z),
                                        constant_dual(h * c.m[a].w), constant_dual(h * c.m[b].w), uvw.x, 0);
            }
        }
    }
    vec4 F_y[2], Gz_y[2];
    for (int k = 0; k < 2; ++k) {
        int e0 = 2 * k, e1 = e0 + 1;  // edges (j=0,k) and (j=1,k)
        if (MODE == MODE_TRILINEAR) {
            F_y[k] = lerp_step(F_x[e0], F_x[e1], uvw.y, 1);
        } else {
            F_y[k] = hermite_step(F_x[e0], F_x[e1], h * Gy_x[e0], h * Gy_x[e1], uvw.y, 1);
            Gz_y[k] = MODE == MODE_PSEUDO_TRICUBIC
                          ? lerp_step(Gz_x[e0], Gz_x[e1], uvw.y, 1)
                          : hermite_step(Gz_x[e0], Gz_x[e1], h * Gyz_x[e0], h * Gyz_x[e1], uvw.y, 1);
        }
    }
    vec4 F = MODE == MODE_TRILINEAR ? lerp_step(F_y[0], F_y[1], uvw.z, 2)
                                    : hermite_step(F_y[0], F_y[1], h * Gz_y[0], h * Gz_y[1], uvw.z, 2);
    return vec4(F.x, F.yzw / h);
}

// The field at a point (root units) with a full descent: for the refinement and the probe.
vec4 sample_field(vec3 local, out Leaf leaf) {
    local = clamp(local, vec3(0.0), vec3(1.0));
    leaf = find_leaf(local);
    return reconstruct(load_cell(leaf.leaf), cell_uvw(leaf, local), leaf.size);
}

#endif
