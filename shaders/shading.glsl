// How hits become colours for people to look at (linear RGB; stored as sRGB).
#ifndef VKADF_SHADING_GLSL
#define VKADF_SHADING_GLSL

// The same picture as shade_normals() in engine/src/present/shading.cpp (the exact
// renderer's), so ADF and reference images can be compared by eye: a neutral grey with a key
// light at the upper left of the view plus a headlight, on a dark grey background.
vec3 background_colour() { return vec3(0.05); }

vec3 key_light(vec3 f, vec3 r, vec3 u) { return normalize(-0.5 * r + 0.7 * u - 0.6 * f); }

// shadow: 0 (key light blocked) .. 1; occlusion: 0 (enclosed) .. 1 (open); both 1 when off.
vec3 shade(vec3 n, vec3 f, vec3 r, vec3 u, float shadow, float occlusion) {
    float light = 0.06 * occlusion + 0.7 * max(dot(n, key_light(f, r, u)), 0.0) * shadow +
                  0.3 * max(dot(n, -f), 0.0) * mix(1.0, occlusion, 0.6);
    return vec3(0.75 * light);
}

// Heat map ramp: 0 dark blue -> magenta -> orange -> 1 yellow.
vec3 heat(float x) {
    x = clamp(x, 0.0, 1.0);
    vec3 a = vec3(0.05, 0.03, 0.30), b = vec3(0.70, 0.10, 0.55), c = vec3(0.98, 0.50, 0.10), e = vec3(1.0, 0.95, 0.35);
    if (x < 1.0 / 3.0) return mix(a, b, x * 3.0);
    if (x < 2.0 / 3.0) return mix(b, c, x * 3.0 - 1.0);
    return mix(c, e, x * 3.0 - 2.0);
}

uint max_steps_for_heat(uint max_steps) { return min(max_steps, 128u); }

vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, vec3(0.0), vec3(1.0));
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}

#endif
