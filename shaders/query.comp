#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
// Batch distance queries against a scene (vkadf/query.h): for each world point, the least world
// distance over the instances and the world gradient of the nearest one's distance, from the
// same descent and reconstruction as the tracer's. Four modules (query.cpp): the points from a
// storage buffer or, with POINT_TEXELS, from a texel buffer (layout.h says why); with
// ONE_INSTANCE, for a BVH of one leaf, its instance evaluated without the walk (the same bits).
#include "scene.glsl"

layout(local_size_x = QUERY_WORKGROUP) in;

layout(push_constant) uniform Push { QueryParams params; };

layout(std430, set = 0, binding = BINDING_QUERY_RESULTS) writeonly buffer Results { vec4 results[]; };
void write_result(uint i, vec4 r) { results[i] = r; }
#ifdef POINT_TEXELS
layout(set = 0, binding = BINDING_QUERY_POINT_TEXELS) uniform usamplerBuffer point_texels;
vec3 query_point(uint i) { return uintBitsToFloat(texelFetch(point_texels, int(i)).xyz); }
#else
layout(std430, set = 0, binding = BINDING_QUERY_POINTS) readonly buffer Points { vec4 points[]; };
vec3 query_point(uint i) { return points[i].xyz; }
#endif

void main() {
    uint i = params.count.y + gl_GlobalInvocationID.x;  // dispatches of at most maxComputeWorkGroupCount[0] groups
    if (i >= params.count.x) return;
    scene_instances = params.count.z;
    vec3 p = query_point(i);
    const float nan = uintBitsToFloat(0x7FC00000u);
    if (any(isnan(p)) || any(isinf(p))) {
        write_result(i, vec4(nan));
        return;
    }
    uint nearest;
#ifdef ONE_INSTANCE
    // lavapipe runs the walk's loop and its stack for the whole SIMD group even where the BVH is
    // one leaf (docs/performance-log.md): its instance is evaluated here as the walk would.
    write_result(i, scene_instances == 1u ? lone_instance_distance(p, nearest) : no_distance());
#else
    write_result(i, scene_distance(p, nearest));
#endif
}
