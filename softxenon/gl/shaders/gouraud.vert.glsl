#version 330 core
// Gouraud shading, vertex stage: the seed's illumination model per vertex, world space;
// the colour is interpolated and multiplied by the texture per fragment.
layout (location = 0) in vec3 a_position;
layout (location = 1) in vec2 a_uv;
layout (location = 2) in vec3 a_normal;

uniform mat4 u_model;
uniform mat4 u_mvp;
uniform mat3 u_normal_matrix;
uniform vec3 u_view_position;
uniform vec3 u_light_position;
uniform vec3 u_light_ambient;
uniform vec3 u_light_diffuse;
uniform vec3 u_light_specular;
uniform vec3 u_ambient;
uniform vec3 u_diffuse;
uniform vec3 u_specular;
uniform float u_shininess;

out vec2 v_uv;
out vec3 v_colour;

float spec_power(float x, float n) {
    return n == 0.0 ? 1.0 : pow(x, n);
}

vec3 safe_normalize(vec3 v) {
    float n = length(v);
    return n == 0.0 ? vec3(0.0) : v / n;
}

void main() {
    vec3 world = (u_model * vec4(a_position, 1.0)).xyz;
    vec3 N = safe_normalize(u_normal_matrix * a_normal);
    vec3 L = safe_normalize(u_light_position - world);
    vec3 V = safe_normalize(u_view_position - world);
    vec3 R = reflect(-L, N);
    vec3 ambient = u_light_ambient * u_ambient;
    vec3 diffuse = u_light_diffuse * u_diffuse * max(dot(N, L), 0.0);
    vec3 specular = u_light_specular * u_specular * spec_power(max(dot(R, V), 0.0), u_shininess);
    v_colour = ambient + diffuse + specular;
    v_uv = a_uv;
    gl_Position = u_mvp * vec4(a_position, 1.0);
}
