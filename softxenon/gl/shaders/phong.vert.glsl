#version 330 core
// Phong shading, vertex stage: pass the world position and normal on; the lighting is
// evaluated per fragment (softxenon/shaders/phong.py does the same on the CPU).
layout (location = 0) in vec3 a_position;
layout (location = 1) in vec2 a_uv;
layout (location = 2) in vec3 a_normal;

uniform mat4 u_model;
uniform mat4 u_mvp;            // projection * view * model, computed on the CPU
uniform mat3 u_normal_matrix;  // inverse-transpose of the model's 3x3, computed on the CPU

out vec2 v_uv;
out vec3 v_world;
out vec3 v_normal;

void main() {
    v_uv = a_uv;
    v_world = (u_model * vec4(a_position, 1.0)).xyz;
    v_normal = u_normal_matrix * a_normal;  // normalised per fragment
    gl_Position = u_mvp * vec4(a_position, 1.0);
}
