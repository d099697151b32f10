#version 450
// Lambert plus ambient, written sRGB-encoded into a UNORM attachment: the tracer writes
// sRGB-encoded values into its R8G8B8A8_UNORM colour target too, so both layers agree. The
// ADF instances' soft shadow darkens the light, their occlusion the ambient term: the factors
// vkadf's host-lighting pass wrote for this pixel from the depth pre-pass.
layout(location = 0) in vec3 world_normal;
layout(push_constant) uniform Draw {
    mat4 model_view_projection;
    mat3 normal_matrix;
    vec4 albedo;
} draw;
layout(set = 0, binding = 0, rgba8) uniform readonly image2D host_light;  // r shadow, g occlusion
layout(location = 0) out vec4 colour;
const vec3 kLight = normalize(vec3(-0.8, 1.0, -0.3));  // towards the light (upper left, behind), world space
vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
void main() {
    const vec2 light = imageLoad(host_light, ivec2(gl_FragCoord.xy)).rg;
    // No back-face culling (the Vulkan y flip turns windings round), so light both sides.
    const float lambert = abs(dot(normalize(world_normal), kLight));
    const float ambient = 0.3 * mix(0.5, 1.0, light.g);  // occlusion keeps half the ambient light
    colour = vec4(linear_to_srgb(draw.albedo.rgb * (ambient + 0.7 * lambert * light.r)), 1.0);
}
