#version 330 core
// Gouraud shading, vertex stage: the seed's illumination model per vertex, world space;
// the colour is interpolated and multiplied by the texture per fragment.
layout (location = 0) in vec3 a_position;
layout (location = 1) in vec2 a_uv;
layout (location = 2) in vec3 a_normal;

uniform mat4 u_model;
uniform mat4 u_mvp;
uniform mat3 u_normal_matrix;
#include "lighting.glsl"

out vec2 v_uv;
out vec3 v_colour;

void main() {
    vec3 world = (u_model * vec4(a_position, 1.0)).xyz;
    v_colour = illuminate(safe_normalize(u_normal_matrix * a_normal), world);
    v_uv = a_uv;
    gl_Position = u_mvp * vec4(a_position, 1.0);
}
