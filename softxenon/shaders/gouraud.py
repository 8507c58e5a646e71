"""Gouraud shading: the lighting is evaluated per vertex and the colour interpolated;
the texture is still sampled per pixel.

varyings: 0-1 uv, 2-4 lit colour
"""

from softxenon.shaders.glsl import mat3_mul, mat4_mul, mul, normal_of, normalize, position_of, texture, uv_of
from softxenon.shaders.lighting import illuminate

VARYINGS = 5


def gouraud_vertex(vertex, u, out):
    position = position_of(vertex)
    world = mat4_mul(u.model, position)
    N = normalize(mat3_mul(u.normal_matrix, normal_of(vertex)))
    colour = illuminate(N, (world[0], world[1], world[2]), u)
    out[0], out[1] = uv_of(vertex)                  # v_uv
    out[2], out[3], out[4] = colour                 # v_colour
    return mat4_mul(u.mvp, position)                # gl_Position


def gouraud_fragment(v, duv, u, tex):
    return mul((v[2], v[3], v[4]), texture(tex, (v[0], v[1]), duv))  # FragColor
