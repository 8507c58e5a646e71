"""A toon (cel) shader: Phong's geometry, but the diffuse light snapped to three bands
and a hard-edged highlight.  Plug it in with

    softxenon render --shader examples/toon.py:toon -o toon.png

or from Python: ``softxenon.render(scene, program=toon.toon)``.
"""

from softxenon.shaders import ShaderProgram
from softxenon.shaders.glsl import add, dot, mul, neg, njit, normalize, reflect, scale, sub, texture
from softxenon.shaders.phong import Varyings, phong_vertex  # Phong's varyings: uv, world_pos, normal


@njit
def bands(x):
    """Snap a light intensity in [0, 1] to one of three levels."""
    if x > 0.66:
        return 1.0
    if x > 0.33:
        return 0.6
    return 0.25


def toon_fragment(v, duv, u, tex):
    N = normalize(v.normal)
    P = v.world_pos
    L = normalize(sub(u.light_position, P))
    V = normalize(sub(u.view_position, P))
    R = reflect(neg(L), N)
    diffuse = scale(mul(u.light_diffuse, u.diffuse), bands(max(dot(N, L), 0.0)))
    specular = scale(u.light_specular, 1.0 if dot(R, V) > 0.95 else 0.0)
    colour = add(add(mul(u.light_ambient, u.ambient), diffuse), scale(specular, 0.5))
    return mul(colour, texture(tex, v.uv, duv))


toon = ShaderProgram("toon", phong_vertex, toon_fragment, Varyings)
