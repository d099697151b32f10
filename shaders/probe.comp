#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_samplerless_texture_functions : require
// Evaluates the GPU reconstruction at a list of world points, exactly as the tracer does
// (same descent, same cell loading, the same forms of the 7 steps), so tests can hold it
// against the C++ reference.
#include "reconstruct.glsl"

layout(local_size_x = PROBE_WORKGROUP) in;

layout(push_constant) uniform Push { ProbeParams params; };

layout(std430, set = 0, binding = BINDING_PROBE_POINTS) readonly buffer Points { vec4 points[]; };
layout(std430, set = 0, binding = BINDING_PROBE_RESULTS) writeonly buffer Results { vec4 results[]; };
layout(std430, set = 0, binding = BINDING_PROBE_CELLS) writeonly buffer LeafCells { uvec4 leaf_cells[]; };

void main() {
    uint i = params.count.y + gl_GlobalInvocationID.x;  // dispatches of at most maxComputeWorkGroupCount[0] groups
    if (i >= params.count.x) return;
    float root_size = params.root.w;
    vec3 local = (points[i].xyz - params.root.xyz) / root_size;
    local = clamp(local, vec3(0.0), vec3(1.0));
    Leaf leaf = find_leaf(local);
    vec3 uvw = cell_uvw(leaf, local);
    // The value as the tracer's steps compute it, the gradient as its shading does (here in
    // root units).
    ValueCell cell = value_cell(load_cell(leaf), leaf.size);
    float value = cell_value(cell, uvw);
    vec3 gradient = cell_field(cell, uvw).yzw * leaf.scale;
    results[i] = vec4(value * root_size, gradient);
    leaf_cells[i] = uvec4(leaf.level, leaf.cell);
}
