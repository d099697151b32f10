#version 450
// The host's ordinary geometry: position + normal, placed by a model matrix. The push
// constants are exactly 128 bytes, the minimum every device guarantees.
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
layout(push_constant) uniform Draw {
    mat4 model_view_projection;
    mat3 normal_matrix;  // inverse transpose of the model's 3x3 (the box is scaled unevenly)
    vec4 albedo;         // linear RGB
} draw;
layout(location = 0) out vec3 world_normal;
void main() {
    world_normal = draw.normal_matrix * normal;
    gl_Position = draw.model_view_projection * vec4(position, 1.0);
}
