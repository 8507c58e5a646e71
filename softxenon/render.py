"""Render a scene to an image on the CPU: the public API.

    import softxenon
    scene = softxenon.load_scene("assets/xenon/scene.toml")
    image = softxenon.render(scene, size=(640, 480), shading="gouraud")  # (480, 640, 3) uint8

:class:`Renderer` keeps the pipeline, meshes and textures between frames (the viewer
draws with one); :func:`render` is the one-shot form.
"""

from __future__ import annotations

import sys

import numpy as np

from softxenon import scene as scenes
from softxenon.raster import program as programs
from softxenon.raster.pipeline import Pipeline
from softxenon.raster.setup import CULL_BACK, CULL_NONE
from softxenon.raster.texture import build_texture
from softxenon.shaders import BUILTIN, UNLIT, ShaderProgram, make_uniforms


class Renderer:
    def __init__(self, resources: scenes.ResourceCache | None = None):
        self.resources = resources or scenes.ResourceCache()
        self.pipeline: Pipeline | None = None
        self._textures = {}  # (id of the uint8 array, filter) -> Texture with its mip chain
        self.last_stats = []

    def texture(self, rgba: np.ndarray, filter: str):
        key = (id(rgba), filter)
        if key not in self._textures:
            self._textures[key] = (rgba, build_texture(rgba, filter))  # keep rgba alive: id stays unique
        return self._textures[key][1]

    def render(self, scene: scenes.Scene, program: ShaderProgram | None = None, cull_back=False,
               draws: list | None = None) -> np.ndarray:
        """One frame of ``scene`` as a top-down (H, W, 3) uint8 image."""
        self._queue_frame(scene, program, cull_back, draws)
        return self.pipeline.image()  # resolves the queue: every visible pixel shaded once

    def render_rgba(self, scene: scenes.Scene, program: ShaderProgram | None = None, cull_back=False,
                    draws: list | None = None) -> np.ndarray:
        """The same frame as OpenGL reads it back: bottom-up rows, (H, W, 4) uint8 RGBA
        (Pipeline.image_rgba).  The viewer's form: it goes to the window texture as it is."""
        self._queue_frame(scene, program, cull_back, draws)
        return self.pipeline.image_rgba()

    def _queue_frame(self, scene, program, cull_back, draws):
        width, height = scene.size
        if self.pipeline is None:
            self.pipeline = Pipeline(width, height)
        self.pipeline.resize(width, height)
        program = program or BUILTIN[scene.shading]
        draws = scenes.prepare(scene, self.resources) if draws is None else draws
        warn_if_compiling([program] + ([UNLIT] if any(d.unlit for d in draws) else []))
        cam = scene.camera
        view = cam.view_matrix()
        projection = cam.projection_matrix(width / height)
        self.pipeline.clear(scene.background)
        self.last_stats = []
        for d in draws:
            u = make_uniforms(d.model, view, projection, cam.position, scene.light, d.material, d.colour)
            stats = self.pipeline.queue(UNLIT if d.unlit else program, d.vertices, d.indices, u,
                                        self.texture(d.texture, d.filter), CULL_BACK if cull_back else CULL_NONE)
            self.last_stats.append((d.name, stats))


_warned = set()


def warn_if_compiling(program_list):
    """numba's first compile takes a while: say so, once, instead of looking hung."""
    for p in program_list:
        if p.name in _warned:
            continue
        _warned.add(p.name)
        module = programs.link(p)
        if programs.JIT_ENABLED and not programs.has_disk_cache(module):
            print(f"softxenon: compiling the {p.name} shader program (first run only; up to a minute)...",
                  file=sys.stderr, flush=True)


def render(scene, size=None, shading=None, program: ShaderProgram | None = None, cull_back=False) -> np.ndarray:
    """Render a Scene (or a scene/OBJ path) to a top-down (H, W, 3) uint8 image."""
    if not isinstance(scene, scenes.Scene):
        scene = scenes.load_scene_or_obj(scene)
    scene = scene.with_options(size=size, shading=shading)
    return Renderer().render(scene, program=program, cull_back=cull_back)


class _CallableModule(type(sys)):
    """``softxenon.render`` is both this module and, called, the render() function above:
    importing the module (as ``from softxenon.render import Renderer`` does) makes it the
    package's ``render`` attribute, and ``softxenon.render(scene)`` must keep working."""

    def __call__(self, *args, **kwargs):
        return render(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
