"""Small helpers for the raster tests: draw triangles given straight in clip space."""

from __future__ import annotations

import numpy as np

from softxenon.raster.pipeline import Pipeline
from softxenon.raster.texture import build_texture
from softxenon.scene import Light, MaterialParams
from softxenon.shaders import UNLIT, ShaderProgram, make_uniforms, varyings
from softxenon.shaders.glsl import texture

WHITE = build_texture(np.full((1, 1, 4), 255, np.uint8), "nearest")


def vertex_array(positions, uvs=None):
    """(N, 8) float32 vertices from (N, 3) positions (and (N, 2) uvs)."""
    p = np.asarray(positions, dtype=np.float32)
    v = np.zeros((len(p), 8), np.float32)
    v[:, :3] = p
    if uvs is not None:
        v[:, 3:5] = np.asarray(uvs, dtype=np.float32)
    v[:, 7] = 1.0
    return v


def clip_uniforms(matrix=None, colour=(1.0, 1.0, 1.0)):
    """Uniforms whose mvp is ``matrix`` (identity: positions are already NDC)."""
    m = np.eye(4) if matrix is None else np.asarray(matrix, dtype=np.float64)
    return make_uniforms(np.eye(4), np.eye(4), m, (0.0, 0.0, 0.0), Light(), MaterialParams(), colour)


Textured = varyings(uv=2)


def textured_vertex(vertex, u):
    x, y, z = vertex[0], vertex[1], vertex[2]
    m = u.mvp
    return ((m[0, 0] * x + m[0, 1] * y + m[0, 2] * z + m[0, 3],
             m[1, 0] * x + m[1, 1] * y + m[1, 2] * z + m[1, 3],
             m[2, 0] * x + m[2, 1] * y + m[2, 2] * z + m[2, 3],
             m[3, 0] * x + m[3, 1] * y + m[3, 2] * z + m[3, 3]),
            Textured(uv=(vertex[3], vertex[4])))


def textured_fragment(v, duv, u, tex):
    return texture(tex, v.uv, duv)


TEXTURED = ShaderProgram("test_textured", textured_vertex, textured_fragment, Textured)


def draw(size, vertices, indices, program=UNLIT, uniforms=None, tex=WHITE, pipeline=None, clear=True):
    """Draw and return (pipeline, stats); the framebuffer is bottom-up."""
    w, h = size
    p = pipeline or Pipeline(w, h)
    if clear:
        p.clear((0.0, 0.0, 0.0))
    stats = p.draw(program, vertices, np.asarray(indices, dtype=np.uint32),
                   uniforms or clip_uniforms(), tex)
    return p, stats


def coverage(size, vertices, indices):
    """How many triangles wrote each pixel: each triangle drawn alone, masks summed."""
    w, h = size
    p = Pipeline(w, h)
    count = np.zeros((h, w), np.int64)
    idx = np.asarray(indices, dtype=np.uint32).reshape(-1, 3)
    for tri in idx:
        p.clear((0.0, 0.0, 0.0))
        p.draw(UNLIT, vertices, tri, clip_uniforms(), WHITE)
        count += p.framebuffer.color[..., 0] > 0.5
    return count
