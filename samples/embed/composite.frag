#version 450
// Depth-composites one traced ADF over the host's raster: the traced colour at this pixel,
// at the depth the tracer computed (clip z / clip w of the hit under the same
// view-projection), so the pipeline's LESS depth test against the raster depth buffer decides
// per pixel who is in front, both ways.
layout(set = 0, binding = 0, rgba8) uniform readonly image2D traced_colour;
layout(set = 0, binding = 1, r32f) uniform readonly image2D traced_depth;
layout(location = 0) out vec4 colour;
void main() {
    const ivec2 p = ivec2(gl_FragCoord.xy);
    const float depth = imageLoad(traced_depth, p).r;
    if (depth >= 1.0) discard;  // the ray missed: the raster (or the clear colour) stays
    gl_FragDepth = depth;
    colour = imageLoad(traced_colour, p);
}
