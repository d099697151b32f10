#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
// The host-geometry pass: soft shadows and ambient occlusion that the ADF instances cast on the
// host's own raster geometry. One invocation per pixel of the host's depth buffer: the depth is
// turned back into a world point with the host's inverse view-projection, its normal is read
// from the host's normal image or derived from the neighbouring depths, and the world point is
// lit against every instance by the same walks as the tracer's effects between instances
// (scene.glsl). The host multiplies the factors into its own lighting.
#include "scene.glsl"

layout(push_constant) uniform Push { HostLightParams params; };
layout(local_size_x = HOST_LIGHT_WORKGROUP_X, local_size_y = HOST_LIGHT_WORKGROUP_Y) in;

layout(set = 0, binding = BINDING_HOST_DEPTH) uniform sampler2D host_depth;
layout(set = 0, binding = BINDING_HOST_NORMAL) uniform sampler2D host_normal;
layout(set = 0, binding = BINDING_HOST_LIGHT, rgba8) uniform writeonly image2D light_image;

mat4 inverse_view_projection() {
    return mat4(params.inverse_view_projection[0], params.inverse_view_projection[1],
                params.inverse_view_projection[2], params.inverse_view_projection[3]);
}

// The world point of pixel p at depth z (pixel centres; Vulkan NDC, y pointing down).
vec3 world_point(ivec2 p, float z) {
    vec2 ndc = 2.0 * (vec2(p) + 0.5) / vec2(params.size.xy) - 1.0;
    vec4 w = inverse_view_projection() * vec4(ndc, z, 1.0);
    return w.xyz / w.w;
}

float depth_at(ivec2 p) { return texelFetch(host_depth, clamp(p, ivec2(0), ivec2(params.size.xy) - 1), 0).r; }

// The surface's normal from the depth buffer: on each axis the neighbour nearer in depth, so
// that a silhouette's far side does not bend the normal; turned towards the viewer.
vec3 normal_from_depth(ivec2 p, float z, vec3 here) {
    float left = depth_at(p - ivec2(1, 0)), right = depth_at(p + ivec2(1, 0));
    float below = depth_at(p - ivec2(0, 1)), above = depth_at(p + ivec2(0, 1));
    vec3 dx = abs(right - z) < abs(z - left) ? world_point(p + ivec2(1, 0), right) - here
                                              : here - world_point(p - ivec2(1, 0), left);
    vec3 dy = abs(above - z) < abs(z - below) ? world_point(p + ivec2(0, 1), above) - here
                                               : here - world_point(p - ivec2(0, 1), below);
    vec3 n = cross(dx, dy);
    float len = length(n);
    if (!(len > 0.0)) return vec3(0.0);
    n /= len;
    vec3 view = world_point(p, 1.0) - world_point(p, 0.0);  // from the eye through the pixel
    return dot(n, view) > 0.0 ? -n : n;
}

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    if (p.x >= int(params.size.x) || p.y >= int(params.size.y)) return;
    scene_instances = params.size.z;
    float z = depth_at(p);
    // The far plane (cleared depth) and anything not a number hold no geometry of the host's.
    if (!(z < 1.0) || !(z >= 0.0)) {
        imageStore(light_image, p, vec4(1.0, 1.0, 0.0, 1.0));
        return;
    }
    vec3 here = world_point(p, z);
    vec3 n = (params.size.w & HOST_LIGHT_NORMALS) != 0u ? texelFetch(host_normal, p, 0).xyz : normal_from_depth(p, z, here);
    float len = length(n);
    n = len > 0.0 ? n / len : vec3(0.0);
    float shadow = 1.0, occlusion = 1.0;
    const float offset = params.extent.y;  // off the surface, so that it does not shadow itself
    if ((params.size.w & HOST_LIGHT_SHADOWS) != 0u)
        shadow = others_shadow(here + offset * n, params.light.xyz, offset, INSTANCE_MISS, 1.0, params.light.w);
    if ((params.size.w & HOST_LIGHT_OCCLUSION) != 0u && len > 0.0)
        occlusion = world_occlusion(here, n, params.extent.x, INSTANCE_MISS);
    imageStore(light_image, p, vec4(shadow, occlusion, 0.0, 1.0));
}
