"""The pipeline in order: one draw call is four stage calls.

    vertices --vertex--> clip positions + varyings --clip--> triangles
             --setup--> window-space triangles, binned into row bands
             --rasterize (+ fragment shader)--> framebuffer

Rasterization has two passes (see rasterize.py): visibility (coverage + depth test) and
shading.  :meth:`Pipeline.draw` runs both for one draw at once, as glDrawElements would.
A whole frame goes faster through :meth:`Pipeline.queue` for every draw, then
:meth:`Pipeline.resolve`: every draw's visibility pass comes first, so each pixel is
shaded once, by the draw that finally owns it.  The images are identical.  At resolve
the draws' stages 1-3 run (shared out between the threads when the frame is big), then
each thread takes its share of the row bands through the clear, both raster passes of
every draw and the conversion to the image: one round of the threads per frame for the
raster work.

:class:`Pipeline` owns a framebuffer and the work buffers the stages write into (one set
per queued draw); they grow when a draw needs more room and are reused afterwards, so a
steady frame loop allocates almost nothing.  The stage kernels release the GIL, so the
draws and then the rows of the framebuffer are shared out between threads, one per core.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from softxenon.raster import program as programs
from softxenon.raster.clip import clip_triangles
from softxenon.raster.conventions import DEPTH_CLEAR
from softxenon.raster.framebuffer import Framebuffer, rgba8
from softxenon.raster.rasterize import (BANDS, bands_to_image, bands_to_rgba, bin_triangles, clear_bands,
                                        mark_owners, rasterize_depth)
from softxenon.raster.setup import CULL_NONE, setup_triangles

# Below this many vertices plus indices in a frame's draws, stages 1-3 run on one thread
PARALLEL_GEOMETRY_MIN = 200_000


@dataclass
class DrawStats:
    """What one draw did, for tests and curious users (after fauxgl's RasterizeInfo)."""
    vertices: int = 0           # vertex shader invocations
    triangles_in: int = 0       # triangles in the index buffer
    triangles_clipped: int = 0  # triangles leaving the clip stage
    triangles_set_up: int = 0   # triangles reaching the rasterizer
    depth_passed: int = 0       # fragments that passed the depth test when drawn
    fragments: int = 0          # fragments shaded: the pixels this draw owns at the end


class Buffers:
    """Reusable work arrays, grown by half again whenever a draw needs more rows."""

    def __init__(self):
        self._arrays = {}

    def get(self, name, rows, shape_tail, dtype, keep_rows=0):
        a = self._arrays.get(name)
        if a is None or a.shape[0] < rows or a.shape[1:] != shape_tail:
            new = np.empty((max(rows, int(1.5 * (a.shape[0] if a is not None else 0))),) + shape_tail, dtype)
            if a is not None and keep_rows and a.shape[1:] == shape_tail:
                new[:keep_rows] = a[:keep_rows]
            self._arrays[name] = a = new
        return a


@dataclass
class _Geometry:
    """One queued draw: its inputs, then what stages 1-3 made of them, for rasterization."""
    linked: object
    uniforms: object
    texture: object
    token: int
    stats: DrawStats
    inputs: tuple = ()         # what queue() was given, for the stages at resolve()
    kept: int = 0
    vid: np.ndarray = None     # per triangle (setup)
    bbox: np.ndarray = None
    win_xy: np.ndarray = None  # per vertex (setup)
    win_z: np.ndarray = None
    win_iw: np.ndarray = None
    varyings: np.ndarray = None
    starts: np.ndarray = None  # the triangles of each row band (rasterize.bin_triangles)
    lists: np.ndarray = None
    extent: np.ndarray = None  # (x0, y0, x1, y1) around all its triangles' boxes


class Pipeline:
    def __init__(self, width: int, height: int, threads: int | None = None):
        self._fb = Framebuffer(width, height)
        self._pending_clear = None  # clear() waits for the next resolve (see clear)
        self._slots = []     # Buffers, one per queued draw
        self._frame = Buffers()  # per-frame work arrays (the owned flags of resolve)
        self._queue = []     # _Geometry of the draws waiting for resolve()
        self._token = 0      # numbers the draws: a triangle's tag is token << 32 | index
        self.threads = max(1, threads or int(os.environ.get("SOFTXENON_THREADS", 0)) or os.cpu_count() or 1)
        # the calling thread takes a share itself (_in_parallel): the pool has one thread fewer
        self._pool = ThreadPoolExecutor(self.threads - 1, thread_name_prefix="softxenon-raster") \
            if self.threads > 1 else None

    @property
    def framebuffer(self) -> Framebuffer:
        """The framebuffer, with any clear() still waiting applied."""
        self._apply_clear()
        return self._fb

    def resize(self, width: int, height: int):
        if (width, height) != (self._fb.width, self._fb.height):
            self._fb = Framebuffer(width, height)

    def clear(self, background=(0.0, 0.0, 0.0)):
        """glClear of colour and depth.  Done by the next resolve(), each thread clearing
        its own row bands just before it rasterizes them (cache-warm, and no round of the
        threads of its own); reading the framebuffer first applies it."""
        if self._queue:
            self.resolve()  # draws queued before the clear come first, as in GL
        self._pending_clear = rgba8(*(float(c) for c in background))

    def _apply_clear(self):
        if self._pending_clear is not None:
            packed, self._pending_clear = self._pending_clear, None
            self._fb.clear(packed, self._by_rows)

    def image(self) -> np.ndarray:
        """The frame as a top-down (H, W, 3) uint8 image.  Draws still queued are resolved
        first, each thread converting its own bands as soon as it has shaded them."""
        out = np.empty((self._fb.height, self._fb.width, 3), dtype=np.uint8)
        if self._queue:
            self._resolve(out, bands_to_image)
        else:
            self.framebuffer.to_image(out, by_rows=self._by_rows)
        return out

    def image_rgba(self) -> np.ndarray:
        """The frame as OpenGL reads it back: bottom-up rows of RGBA8, an (H, W, 4) uint8
        array (glReadPixels with GL_RGBA, GL_UNSIGNED_BYTE), copied in the threads' bands
        like :meth:`image`.  No conversion: what a GL texture upload takes as it is."""
        fb = self._fb
        out = np.empty((fb.height, fb.width), dtype=np.uint32)
        if self._queue:
            self._resolve(out, bands_to_rgba)
        else:
            np.copyto(out, self.framebuffer.rgba)
        return out.view(np.uint8).reshape(fb.height, fb.width, 4)  # little-endian: r, g, b, a

    def draw(self, program, vertices, indices, uniforms, texture, cull=CULL_NONE) -> DrawStats:
        """Draw indexed triangles with a shader program now (glDrawElements)."""
        self.resolve()
        stats = self.queue(program, vertices, indices, uniforms, texture, cull)
        self.resolve()
        return stats

    def queue(self, program, vertices, indices, uniforms, texture, cull=CULL_NONE) -> DrawStats:
        """A draw for :meth:`resolve`, which runs all its stages.  The returned stats are
        complete after resolve().  Arrays passed in must stay unchanged until then."""
        linked = programs.link(program)
        if len(self._slots) <= len(self._queue):
            self._slots.append(Buffers())
        buf = self._slots[len(self._queue)]
        self._token += 1
        n, t = vertices.shape[0], indices.shape[0] // 3
        g = _Geometry(linked, uniforms, texture, self._token, DrawStats(vertices=n, triangles_in=t))
        if n == 0 or t == 0:
            return g.stats
        g.inputs = (buf, program.varyings, vertices, indices, cull)
        self._queue.append(g)
        return g.stats

    def resolve(self):
        """Run every queued draw: stages 1-3 of each (_geometry_of), then the visibility
        pass of each, in order, then the shading pass of each, so every pixel is shaded
        once, by the draw that owns it.  Each thread does both raster passes of every draw
        for its own row bands (after a pending clear of them), so the threads meet once
        per frame for the raster work, not once per draw."""
        self._resolve(None, None)

    def _resolve(self, image, read_back):
        """resolve(); with ``image`` the threads also read their bands back into it once
        they are shaded, with ``read_back(rgba, image, first_band, band_step)``:
        bands_to_image (Pipeline.image) or bands_to_rgba (Pipeline.image_rgba)."""
        queue, self._queue, fb = self._queue, [], self._fb
        self._geometry_of(queue)
        queue = [g for g in queue if g.kept]
        if not queue:
            self._apply_clear()
            if image is not None:
                read_back(fb.rgba, image, 0, 1)
            return
        background, self._pending_clear = self._pending_clear, None

        # which triangles own a pixel after pass 1: the shading pass skips the others (the
        # hidden ones: the back of a closed mesh, what is covered), one array per thread,
        # triangle t of the draw with token k at owned[thread, offsets[k - token0] + t]
        n = self.threads if sum(g.kept for g in queue) * 3 > self.threads else 1  # tiny: one thread
        token0 = queue[0].token
        offsets = np.zeros(queue[-1].token - token0 + 2, dtype=np.int64)
        for g in queue:
            offsets[g.token - token0 + 1] = g.kept
        offsets = np.cumsum(offsets)
        owned = self._frame.get("owned", n * offsets[-1], (), np.uint8)[:n * offsets[-1]].reshape(n, -1)
        # the box around every triangle of the frame: no pixel outside holds one of its tags
        extent = np.array([min(int(g.extent[0]) for g in queue), min(int(g.extent[1]) for g in queue),
                           max(int(g.extent[2]) for g in queue), max(int(g.extent[3]) for g in queue)],
                          dtype=np.int64)

        def bands(first, step):
            if background is not None:
                clear_bands(fb.rgba, fb.depth, background, DEPTH_CLEAR, first, step)
            won = [rasterize_depth(g.kept, g.starts, g.lists, g.vid, g.win_xy, g.win_z, g.bbox, fb.depth,
                                   fb.ids, g.token, first, step) for g in queue]
            mark_owners(fb.ids, token0, offsets, owned[first], extent, first, step)
            shaded = [self._shade(g, owned[first, offsets[g.token - token0]:offsets[g.token - token0 + 1]],
                                  first, step) for g in queue]
            if image is not None:
                read_back(fb.rgba, image, first, step)
            return won, shaded

        results = [bands(0, 1)] if n == 1 else self._in_parallel([(bands, k, n) for k in range(n)])
        for i, g in enumerate(queue):
            g.stats.depth_passed = sum(r[0][i] for r in results)
            g.stats.fragments = sum(r[1][i] for r in results)

    def compile(self, program, uniforms, texture):
        """Compile a shader program's kernels for textures with ``texture``'s filter, or load
        them from numba's disk cache, without drawing: its vertex and shading stages run on
        no vertices and no triangles, with arguments of the types a draw gives them.  The
        pipeline's own stages are left alone, so that processes compiling different
        programs at once do not each compile those too (softxenon.warmup)."""
        g = _Geometry(programs.link(program), uniforms, texture, 0, DrawStats())
        clip = np.zeros((1, 4), np.float64)
        g.varyings = np.zeros((1, program.varyings), np.float32)
        self._vertex_stage(g.linked, np.zeros((0, 8), np.float32), uniforms, clip, g.varyings)
        g.vid, g.win_xy, g.bbox = (np.zeros((1, k), np.int32) for k in (3, 2, 4))
        g.win_iw = np.zeros(1, np.float64)
        g.starts, g.lists = np.zeros(BANDS + 1, np.int64), np.zeros(1, np.int32)
        self._shade(g, np.zeros(1, np.uint8), 0, 1)

    # --- the stages ------------------------------------------------------------------------

    def _geometry_of(self, queue):
        """Stages 1-3 of the queued draws.  Draws are independent (each has its own work
        buffers) and the stage kernels release the GIL, so with several draws each thread
        takes a share, balanced by size; one draw alone cuts its vertices between threads.
        Small draws run on this thread, one after the other: their kernels take microseconds
        and the Python between them holds the GIL, so two threads only take turns (the
        Xenon scene's 24 draws, 49,000 vertices and indices: 0.4 ms slower shared out)."""
        def size(g):  # vertices + indices: the work of its stages 1-3
            return g.inputs[2].shape[0] + g.inputs[3].shape[0]
        if self.threads == 1 or len(queue) < 2 or sum(map(size, queue)) < PARALLEL_GEOMETRY_MIN:
            for g in queue:
                self._geometry(g, *g.inputs)
            return
        shares = [[] for _ in range(self.threads)]
        load = [0] * self.threads
        for g in sorted(queue, key=size, reverse=True):
            k = load.index(min(load))  # the least loaded thread takes the next biggest draw
            shares[k].append(g)
            load[k] += size(g)

        def run(share):
            for g in share:
                self._geometry(g, *g.inputs, split=False)  # no nested jobs on the pool
        self._in_parallel([(run, share) for share in shares])

    def _geometry(self, g, buf, nv, vertices, indices, cull, split=True):
        n, t = vertices.shape[0], indices.shape[0] // 3
        # 1. vertex: clip positions and varyings of every unique vertex (room for clipping)
        clip = buf.get("clip", n + 64, (4,), np.float64)
        var = buf.get(f"varyings{nv}", n + 64, (nv,), np.float32)
        self._vertex_stage(g.linked, vertices, g.uniforms, clip, var, split)
        # 2. clip: assemble triangles, clip them; grow the buffers and retry if too small
        tris = buf.get("tris", t + 64, (3,), np.int32)
        while True:
            n_tris, n_verts = clip_triangles(indices, n, clip, var, tris)
            if n_tris >= 0:
                break
            clip = buf.get("clip", 2 * clip.shape[0], (4,), np.float64, keep_rows=n)
            var = buf.get(f"varyings{nv}", 2 * var.shape[0], (nv,), np.float32, keep_rows=n)
            tris = buf.get("tris", 2 * tris.shape[0], (3,), np.int32)
        g.stats.triangles_clipped = n_tris
        # 3. setup: to window space, cull, bounding boxes
        cap_v = clip.shape[0]
        g.win_xy = buf.get("win_xy", cap_v, (2,), np.int32)
        g.win_z = buf.get("win_z", cap_v, (), np.float64)
        g.win_iw = buf.get("win_iw", cap_v, (), np.float64)
        g.vid = tris  # setup compacts the kept triangles in place
        g.bbox = buf.get("bbox", tris.shape[0], (4,), np.int32)
        fb = self._fb
        g.kept = setup_triangles(tris, n_tris, clip, fb.width, fb.height, cull, g.win_xy, g.win_z, g.win_iw,
                                 g.vid, g.bbox)
        g.stats.triangles_set_up = g.kept
        g.varyings = var
        # binning: each row band's list of triangles
        g.starts = buf.get("starts", BANDS + 1, (), np.int64)
        g.lists = buf.get("lists", g.kept + 2 * BANDS, (), np.int32)
        g.extent = buf.get("extent", 4, (), np.int64)
        needed = bin_triangles(g.kept, g.bbox, fb.height, g.starts, g.lists, g.extent)
        if needed > g.lists.shape[0]:
            g.lists = buf.get("lists", needed, (), np.int32)
            bin_triangles(g.kept, g.bbox, fb.height, g.starts, g.lists, g.extent)

    def _shade(self, g, owned, first_band, band_step):
        """Pass 2 of one draw (its program's draw_triangles) over bands first_band,
        first_band + band_step, ...: the fragments shaded."""
        fb = self._fb
        return g.linked.draw_triangles(g.kept, g.starts, g.lists, g.vid, g.win_xy, g.win_iw, g.bbox, g.varyings,
                                       g.uniforms, g.texture, fb.rgba, fb.ids, g.token, owned, first_band, band_step)

    def _vertex_stage(self, linked, vertices, uniforms, clip, var, split=True):
        """Vertices are independent: big meshes are cut into one slice per thread."""
        n = vertices.shape[0]
        self._split(n, lambda a, b: linked.run_vertex_shader(
            vertices[a:b], uniforms, clip[a:b], var[a:b]), smallest=4096 if split else n + 1)

    def _by_rows(self, height, job):
        """Run job(y0, y1) over the framebuffer's rows, one slice per thread."""
        self._split(height, job, smallest=64)

    def _split(self, n, job, smallest):
        """job(a, b) over [0, n) in one slice per thread; below ``smallest`` in one go."""
        if self.threads == 1 or n < smallest:
            job(0, n)
            return
        cuts = np.linspace(0, n, self.threads + 1).astype(np.int64)
        self._in_parallel([(job, int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:])])

    def _in_parallel(self, calls):
        """Run calls [(fn, *args), ...], one per thread, and return their results in order.
        The first runs on this thread while the pool runs the others: this thread is
        already running and holds the GIL, where waking a pool thread takes 0.1-0.7 ms."""
        jobs = [self._pool.submit(*call) for call in calls[1:]]
        try:
            first = calls[0][0](*calls[0][1:])
        finally:  # the others use the same buffers: they end before anything else runs
            for j in jobs:
                try:
                    j.result()
                except BaseException:  # noqa: BLE001 - raised below, with the results
                    pass
        return [first] + [j.result() for j in jobs]
