"""The seed's illumination model, shared by the Phong and Gouraud shaders.

    ambient  = La * Ka
    diffuse  = Ld * Kd * max(N . L, 0)
    specular = Ls * Ks * max(R . V, 0) ^ shininess,   R = reflect(-L, N)
    colour   = ambient + diffuse + specular            (the shader multiplies by the texture)

All in world space; L points from the surface to the point light, V to the camera.  In
float32, as GLSL computes (the uniforms' vectors and the varyings are float32; ZERO is
GLSL's 0.0, where numba would take a bare 0.0 for a float64 and widen everything).
"""

from softxenon.raster.jit import shader_function
from softxenon.shaders.glsl import ZERO, add, dot, mul, neg, normalize, pow, reflect, scale, sub


@shader_function
def ambient_term(u):
    return mul(u.light_ambient, u.ambient)


@shader_function
def light_direction(P, u):
    """L: the unit vector from the surface point P to the point light."""
    return normalize(sub(u.light_position, P))


@shader_function
def view_direction(P, u):
    """V: the unit vector from P to the camera."""
    return normalize(sub(u.view_position, P))


@shader_function
def diffuse_term(N, L, u):
    return scale(mul(u.light_diffuse, u.diffuse), max(dot(N, L), ZERO))


@shader_function
def phong_power(x, shininess):
    """max(x, 0) ^ shininess, GLSL's pow (glsl.pow: polynomials, so the loop stays SIMD)."""
    return pow(max(x, ZERO), shininess)


@shader_function
def specular_term(N, L, V, u):
    R = reflect(neg(L), N)
    return scale(mul(u.light_specular, u.specular), phong_power(dot(R, V), u.shininess))


@shader_function
def illuminate(N, P, u):
    """ambient + diffuse + specular at world position P with unit normal N."""
    L = light_direction(P, u)
    V = view_direction(P, u)
    return add(add(ambient_term(u), diffuse_term(N, L, u)), specular_term(N, L, V, u))
