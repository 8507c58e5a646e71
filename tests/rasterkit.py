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


# --- small scenes, for what takes a Scene (softxenon.views, softxenon render) --------------

def quad_draw(name, corners, uvs=((0, 0), (1, 0), (1, 1), (0, 1)), texture=None, filter="nearest"):
    """A scene.Draw of one quad: ``corners`` (4, 3) in world space, counter-clockwise as
    seen from the front, as the triangles 0-1-2 (triangle 0) and 0-2-3 (triangle 1); its
    normals +z; ``texture`` an (H, W, 4) uint8 array (white if None)."""
    from softxenon.scene import Draw, MaterialParams
    from softxenon.textures import WHITE_TEXTURE

    v = vertex_array(corners, uvs)
    v[:, 5:8] = (0.0, 0.0, 1.0)
    return Draw(name=name, vertices=v, indices=np.array([0, 1, 2, 0, 2, 3], np.uint32), model=np.eye(4),
                material=MaterialParams(), texture=WHITE_TEXTURE if texture is None else texture, filter=filter)


def camera_scene(size=(64, 48), fov=90.0):
    """A Scene with no objects of its own (pass the draws), the camera at the origin looking
    down -z (x right, y up) with a vertical field of view ``fov``: with 90 degrees, the
    view at distance d spans |y| <= d and |x| <= d * width / height."""
    from softxenon.scene import Camera, Scene
    return Scene(size=tuple(size), camera=Camera(position=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0), fov=fov))


def stacked_quads(n=8, front_to_back=False, size=(64, 48)):
    """(scene, draws): n quads facing the camera at distances 1, 2, ..., n, each twice as
    wide as the view at its distance, so every one covers every pixel; one draw each
    ("quad1" the nearest), drawn farthest first, or nearest first with ``front_to_back``.
    Drawn back to front, every fragment passes the depth test (overdraw n everywhere);
    front to back, only the first (overdraw 1)."""
    scene = camera_scene(size)
    aspect = size[0] / size[1]
    draws = []
    for d in range(1, n + 1):
        x, y = 2.0 * d * aspect, 2.0 * d
        draws.append(quad_draw(f"quad{d}", [(-x, -y, -d), (x, -y, -d), (x, y, -d), (-x, y, -d)]))
    return scene, (draws if front_to_back else draws[::-1])
