"""Phong shading: the lighting is evaluated per pixel, from interpolated normals.

varyings: 0-1 uv, 2-4 world position, 5-7 world normal
"""

from softxenon.shaders.glsl import mat3_mul, mat4_mul, mul, normal_of, normalize, position_of, texture, uv_of
from softxenon.shaders.lighting import illuminate

VARYINGS = 8


def phong_vertex(vertex, u, out):
    position = position_of(vertex)
    world = mat4_mul(u.model, position)
    normal = mat3_mul(u.normal_matrix, normal_of(vertex))
    out[0], out[1] = uv_of(vertex)                  # v_uv
    out[2], out[3], out[4] = world[0], world[1], world[2]  # v_world
    out[5], out[6], out[7] = normal                 # v_normal (normalised per pixel)
    return mat4_mul(u.mvp, position)                # gl_Position


def phong_fragment(v, duv, u, tex):
    N = normalize((v[5], v[6], v[7]))
    P = (v[2], v[3], v[4])
    colour = illuminate(N, P, u)
    return mul(colour, texture(tex, (v[0], v[1]), duv))  # FragColor
