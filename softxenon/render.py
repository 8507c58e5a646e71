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
from softxenon import warmup
from softxenon.raster import program as programs
from softxenon.raster.pipeline import Pipeline
from softxenon.raster.setup import CULL_BACK, CULL_NONE
from softxenon.raster.texture import build_texture
from softxenon.shaders import BUILTIN, UNLIT, ShaderProgram, make_uniforms


class Renderer:
    def __init__(self, resources: scenes.ResourceCache | None = None, overlap_geometry: bool = True):
        """``overlap_geometry``: as frame.Workers; the viewer turns it off (its display
        thread uses the other core while a frame's stages 1-3 run)."""
        self.resources = resources or scenes.ResourceCache()
        self.overlap_geometry = overlap_geometry
        self.pipeline: Pipeline | None = None
        self._textures = {}  # (id of the uint8 array, filter) -> Texture with its mip chain
        self.last_stats = []
        self.warmups = []      # softxenon.warmup.Warmup: programs compiling for this renderer
        self._checked = set()  # (program name, filter) of the kernels known to be there
        self._camera_key, self._camera = None, None  # the last camera and its matrices (_camera_matrices)

    def warm_up(self, program_list, draws, loader: bool = False) -> list[str]:
        """Start compiling, in worker processes, what drawing ``draws`` with each of
        ``program_list`` (in this order) needs and the disk cache does not hold
        (softxenon.warmup), and say so; with ``loader``, the OBJ loader's kernels first
        (:meth:`wait_for_loader`).  ``draws`` need only their ``filter`` and ``unlit``
        (scenes.planned_draws: before the meshes are read).  Returns the names of the
        programs being compiled.  A frame with one of them waits for it; the viewer asks
        :meth:`ready` first."""
        if not programs.JIT_ENABLED:
            return []
        tried = {job for w in self.warmups for job in w.jobs}  # under way, done, or failed
        jobs = (warmup.loader_jobs() if loader else []) + warmup.needed_jobs(list(program_list), draws)
        jobs = [job for job in jobs if job not in tried]
        if not jobs:
            return []
        try:
            w = warmup.Warmup(jobs)
        except OSError as exc:  # no processes to be had: compiled where drawn, as numba does
            print(f"softxenon: warning: cannot compile in the background ({exc})", file=sys.stderr)
            return []
        self.warmups.append(w)
        names = list(dict.fromkeys(job[0] for job in jobs if job != warmup.LOADER))
        listed = " and ".join([", ".join(names[:-1]), names[-1]] if len(names) > 1 else names)
        what = [f"the {listed} shader program{'s' if len(names) > 1 else ''}"] if names else []
        what = (["the OBJ loader"] if warmup.LOADER in jobs else []) + what
        print(f"softxenon: compiling {' and '.join(what)} in {w.workers} process{'es' if w.workers > 1 else ''} "
              "(first run only; tens of seconds)...", file=sys.stderr, flush=True)
        return names

    def wait_for_loader(self) -> None:
        """Until the OBJ loader a warm-up compiles is ready (at once if none does)."""
        for w in self.warmups:
            w.wait([warmup.LOADER[0]])

    def compiling_loader(self) -> bool:
        """Whether a warm-up is still compiling the OBJ loader."""
        return any(w.pending(warmup.LOADER[0]) for w in self.warmups)

    def ready(self, program: ShaderProgram, draws) -> bool:
        """Whether a frame of ``draws`` with ``program`` can be drawn without waiting for
        a warm-up (the light marker's unlit program included)."""
        return not any(w.pending(p.name) for w in self.warmups for p in programs_of(program, draws))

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

    def render_bgra(self, scene: scenes.Scene, program: ShaderProgram | None = None, cull_back=False,
                    draws: list | None = None) -> np.ndarray:
        """The same frame as a window holds it: top-down rows, (H, W, 4) uint8 BGRA
        (Pipeline.image_bgra).  The viewer's form: it goes to the window texture as it is."""
        self._queue_frame(scene, program, cull_back, draws)
        return self.pipeline.image_bgra()

    def sized_pipeline(self, width: int, height: int) -> Pipeline:
        """The renderer's pipeline, made or resized to width x height first."""
        if self.pipeline is None:
            self.pipeline = Pipeline(width, height, overlap_geometry=self.overlap_geometry)
        self.pipeline.resize(width, height)
        return self.pipeline

    def _queue_frame(self, scene, program, cull_back, draws):
        width, height = scene.size
        self.sized_pipeline(width, height)
        program = program or BUILTIN[scene.shading]
        draws = scenes.prepare(scene, self.resources) if draws is None else draws
        self._make_ready(program, draws)
        cam = scene.camera
        view, projection = self._camera_matrices(cam, width / height)
        self.pipeline.clear(scene.background)
        self.last_stats = []
        for d in draws:
            u = make_uniforms(d.model, view, projection, cam.position, scene.light, d.material, d.colour)
            stats = self.pipeline.queue(UNLIT if d.unlit else program, d.vertices, d.indices, u,
                                        self.texture(d.texture, d.filter), CULL_BACK if cull_back else CULL_NONE)
            self.last_stats.append((d.name, stats))

    def _camera_matrices(self, cam, aspect):
        """The camera's view and projection matrices, kept while it stays where it is: a
        still camera costs no numpy calls per frame."""
        key = (tuple(cam.position), tuple(cam.target), tuple(cam.up), cam.fov, cam.near, cam.far, aspect)
        if key != self._camera_key:
            self._camera_key, self._camera = key, (cam.view_matrix(), cam.projection_matrix(aspect))
        return self._camera

    def _make_ready(self, program, draws):
        """Before a frame: the first time a program is drawn with (textures of a filter
        it has not drawn yet), compile what it needs in the background and wait for it,
        or for the part of a warm-up already under way.  A program no worker can import
        (not a built-in one) is compiled here meanwhile, after a word that it takes a while."""
        unseen = [(p, f) for p in programs_of(program, draws) for f in warmup.filters_of(p, draws)
                  if (p.name, f) not in self._checked]
        if not unseen:
            return
        wanted = list(dict.fromkeys(p for p, _ in unseen))
        self.warm_up(wanted, draws)
        for p in wanted:  # one no worker can import: compiled here meanwhile
            if programs.JIT_ENABLED and warmup.BUILTIN.get(p.name) is not p:
                if not programs.has_disk_cache(programs.link(p)):
                    print(f"softxenon: compiling the {p.name} shader program (first run only; up to a minute)...",
                          file=sys.stderr, flush=True)
                for f in warmup.filters_of(p, draws):
                    warmup.compile_program(p, f)
        for w in self.warmups:
            w.wait([p.name for p in wanted])
        self._checked.update((p.name, f) for p, f in unseen)


def programs_of(program, draws) -> list:
    """The programs a frame of ``draws`` with ``program`` runs: the light marker is unlit."""
    return [program] + ([UNLIT] if any(d.unlit for d in draws) else [])


def switchable_programs(shading: str, draws) -> list:
    """Every program the viewer can switch to, in the order it needs them: the first
    frame's (``shading``'s and the light marker's), then the other shading's."""
    first = BUILTIN[shading]
    return programs_of(first, draws) + [p for p in BUILTIN.values() if p is not first]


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
