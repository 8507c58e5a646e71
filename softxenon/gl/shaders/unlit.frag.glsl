#version 330 core
// The light's marker: one flat colour (the light's diffuse colour), no lighting.
uniform vec3 u_colour;

out vec4 FragColor;

void main() {
    FragColor = vec4(u_colour, 1.0);
}
