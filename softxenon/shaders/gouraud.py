"""Gouraud shading: the lighting is evaluated per vertex and the colour interpolated;
the texture is still sampled per pixel."""

from softxenon.shaders import varyings
from softxenon.shaders.glsl import mat3_mul, mat4_mul, mul, normal_of, normalize, position_of, texture, uv_of
from softxenon.shaders.lighting import illuminate

Varyings = varyings(uv=2, colour=3)


def gouraud_vertex(vertex, u):
    position = position_of(vertex)
    world = mat4_mul(u.model, position)
    N = normalize(mat3_mul(u.normal_matrix, normal_of(vertex)))
    colour = illuminate(N, (world[0], world[1], world[2]), u)
    return mat4_mul(u.mvp, position), Varyings(uv=uv_of(vertex), colour=colour)  # gl_Position, the varyings


def gouraud_fragment(v, duv, u, tex):
    return mul(v.colour, texture(tex, v.uv, duv))  # FragColor
