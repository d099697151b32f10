// How hits become colours for people to look at (linear RGB; stored as sRGB).
#ifndef VKADF_SHADING_GLSL
#define VKADF_SHADING_GLSL

vec3 background_colour() { return vec3(0.02); }

// A neutral clay material: a key light from the upper left behind the viewer, a weaker fill
// from the view direction, a little ambient.
vec3 shade(vec3 n, vec3 view_dir) {
    vec3 key = normalize(vec3(-0.5, 0.8, 0.4));
    float diffuse = max(dot(n, key), 0.0);
    float fill = max(dot(n, -view_dir), 0.0);
    vec3 h = normalize(key - view_dir);
    float specular = pow(max(dot(n, h), 0.0), 40.0) * 0.25;
    return vec3(0.80, 0.78, 0.74) * (0.08 + 0.70 * diffuse + 0.25 * fill) + vec3(specular);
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
