#version 330 core
// Phong shading, fragment stage: the seed's illumination model per pixel, world space.
//   ambient  = La * Ka
//   diffuse  = Ld * Kd * max(N . L, 0)
//   specular = Ls * Ks * max(R . V, 0) ^ shininess,  R = reflect(-L, N)
//   colour   = (ambient + diffuse + specular) * texture
in vec2 v_uv;
in vec3 v_world;
in vec3 v_normal;

uniform vec3 u_view_position;
uniform vec3 u_light_position;
uniform vec3 u_light_ambient;
uniform vec3 u_light_diffuse;
uniform vec3 u_light_specular;
uniform vec3 u_ambient;
uniform vec3 u_diffuse;
uniform vec3 u_specular;
uniform float u_shininess;
uniform sampler2D u_texture;

out vec4 FragColor;

// pow(0, 0) is undefined in GLSL; the CPU (Python's **) gives 1
float spec_power(float x, float n) {
    return n == 0.0 ? 1.0 : pow(x, n);
}

// GLSL's normalize(0) is undefined; the CPU gives the zero vector
vec3 safe_normalize(vec3 v) {
    float n = length(v);
    return n == 0.0 ? vec3(0.0) : v / n;
}

void main() {
    vec3 N = safe_normalize(v_normal);
    vec3 L = safe_normalize(u_light_position - v_world);
    vec3 V = safe_normalize(u_view_position - v_world);
    vec3 R = reflect(-L, N);
    vec3 ambient = u_light_ambient * u_ambient;
    vec3 diffuse = u_light_diffuse * u_diffuse * max(dot(N, L), 0.0);
    vec3 specular = u_light_specular * u_specular * spec_power(max(dot(R, V), 0.0), u_shininess);
    vec3 colour = ambient + diffuse + specular;
    FragColor = vec4(colour * texture(u_texture, v_uv).rgb, 1.0);
}
