#version 330 core
// Gouraud shading, fragment stage: the interpolated vertex colour times the texture.
in vec2 v_uv;
in vec3 v_colour;

uniform sampler2D u_texture;

out vec4 FragColor;

void main() {
    FragColor = vec4(v_colour * texture(u_texture, v_uv).rgb, 1.0);
}
