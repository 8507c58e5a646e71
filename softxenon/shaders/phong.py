"""Phong shading: the lighting is evaluated per pixel, from interpolated normals."""

from softxenon.shaders import varyings
from softxenon.shaders.glsl import mat3_mul, mat4_mul, mul, normal_of, normalize, position_of, texture, uv_of
from softxenon.shaders.lighting import illuminate

Varyings = varyings(uv=2, world_pos=3, normal=3)  # normal: normalised per pixel


def phong_vertex(vertex, u):
    position = position_of(vertex)
    world = mat4_mul(u.model, position)
    out = Varyings(uv=uv_of(vertex), world_pos=(world[0], world[1], world[2]),
                   normal=mat3_mul(u.normal_matrix, normal_of(vertex)))
    return mat4_mul(u.mvp, position), out          # gl_Position, the varyings


def phong_fragment(v, duv, u, tex):
    N = normalize(v.normal)
    colour = illuminate(N, v.world_pos, u)
    return mul(colour, texture(tex, v.uv, duv))    # FragColor
