"""The light's marker: one flat colour (the light's diffuse colour), no lighting.

varyings: 0-1 uv (unused, but the rasterizer takes uv from varyings 0-1)
"""

from softxenon.shaders.glsl import mat4_mul, position_of, uv_of

VARYINGS = 2


def unlit_vertex(vertex, u, out):
    out[0], out[1] = uv_of(vertex)
    return mat4_mul(u.mvp, position_of(vertex))


def unlit_fragment(v, duv, u, tex):
    return u.colour
