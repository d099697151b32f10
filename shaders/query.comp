#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
// Batch distance queries against a scene (vkadf/query.h): for each world point, the least world
// distance over the instances and the world gradient of the nearest one's distance, from the
// same descent and reconstruction as the tracer's.
#include "scene.glsl"

layout(local_size_x = QUERY_WORKGROUP) in;

layout(push_constant) uniform Push { QueryParams params; };

layout(std430, set = 0, binding = BINDING_QUERY_POINTS) readonly buffer Points { vec4 points[]; };
layout(std430, set = 0, binding = BINDING_QUERY_RESULTS) writeonly buffer Results { vec4 results[]; };

void main() {
    uint i = params.count.y + gl_GlobalInvocationID.x;  // dispatches of at most maxComputeWorkGroupCount[0] groups
    if (i >= params.count.x) return;
    scene_instances = params.count.z;
    vec3 p = points[i].xyz;
    const float nan = uintBitsToFloat(0x7FC00000u);
    if (any(isnan(p)) || any(isinf(p))) {
        results[i] = vec4(nan);
        return;
    }
    uint nearest;
    results[i] = scene_distance(p, nearest);
}
