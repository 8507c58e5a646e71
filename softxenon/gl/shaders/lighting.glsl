// The seed's illumination model, shared by the Phong and Gouraud shaders (the twin of
// softxenon/shaders/lighting.py); softxenon.gl.renderer.shader_source() pastes it in
// place of a shader's include line for it.
//   ambient  = La * Ka
//   diffuse  = Ld * Kd * max(N . L, 0)
//   specular = Ls * Ks * max(R . V, 0) ^ shininess,  R = reflect(-L, N)
//   colour   = ambient + diffuse + specular          (the shader multiplies by the texture)
uniform vec3 u_view_position;
uniform vec3 u_light_position;
uniform vec3 u_light_ambient;
uniform vec3 u_light_diffuse;
uniform vec3 u_light_specular;
uniform vec3 u_ambient;
uniform vec3 u_diffuse;
uniform vec3 u_specular;
uniform float u_shininess;

// pow(0, 0) is undefined in GLSL; the CPU (Python's **) gives 1
float spec_power(float x, float n) {
    return n == 0.0 ? 1.0 : pow(x, n);
}

// GLSL's normalize(0) is undefined; the CPU gives the zero vector
vec3 safe_normalize(vec3 v) {
    float n = length(v);
    return n == 0.0 ? vec3(0.0) : v / n;
}

// ambient + diffuse + specular at world position P with unit normal N
vec3 illuminate(vec3 N, vec3 P) {
    vec3 L = safe_normalize(u_light_position - P);
    vec3 V = safe_normalize(u_view_position - P);
    vec3 R = reflect(-L, N);
    vec3 ambient = u_light_ambient * u_ambient;
    vec3 diffuse = u_light_diffuse * u_diffuse * max(dot(N, L), 0.0);
    vec3 specular = u_light_specular * u_specular * spec_power(max(dot(R, V), 0.0), u_shininess);
    return ambient + diffuse + specular;
}
