#version 330 core
// Phong shading, fragment stage: the seed's illumination model per pixel, world space,
// times the texture.
in vec2 v_uv;
in vec3 v_world;
in vec3 v_normal;

#include "lighting.glsl"
uniform sampler2D u_texture;

out vec4 FragColor;

void main() {
    vec3 colour = illuminate(safe_normalize(v_normal), v_world);
    FragColor = vec4(colour * texture(u_texture, v_uv).rgb, 1.0);
}
