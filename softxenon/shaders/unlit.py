"""The light's marker: one flat colour (the light's diffuse colour), no lighting."""

from softxenon.shaders import varyings
from softxenon.shaders.glsl import mat4_mul, position_of, uv_of

Varyings = varyings(uv=2)  # unused, but every program has its uv


def unlit_vertex(vertex, u):
    return mat4_mul(u.mvp, position_of(vertex)), Varyings(uv=uv_of(vertex))


def unlit_fragment(v, duv, u, tex):
    return u.colour
