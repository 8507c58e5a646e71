"""The pipeline in order: one draw call is four stage calls.

    vertices --vertex--> clip positions + varyings --clip--> triangles
             --setup--> window-space triangles --rasterize (+ fragment shader)--> framebuffer

:class:`Pipeline` owns a framebuffer and the work buffers the stages write into; they
grow when a draw needs more room and are reused afterwards, so a steady frame loop
allocates nothing.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from softxenon.raster import program as programs
from softxenon.raster.clip import clip_triangles
from softxenon.raster.framebuffer import Framebuffer
from softxenon.raster.setup import CULL_NONE, setup_triangles


@dataclass
class DrawStats:
    """What one draw did, for tests and curious users (after fauxgl's RasterizeInfo)."""
    vertices: int = 0        # vertex shader invocations
    triangles_in: int = 0    # triangles in the index buffer
    triangles_clipped: int = 0  # triangles leaving the clip stage
    triangles_set_up: int = 0   # triangles reaching the rasterizer
    fragments: int = 0       # fragments that passed the depth test and were shaded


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


class Pipeline:
    def __init__(self, width: int, height: int, threads: int | None = None):
        self.framebuffer = Framebuffer(width, height)
        self.buffers = Buffers()
        # the raster kernel releases the GIL, so plain threads run it on every core
        self.threads = max(1, threads or int(os.environ.get("SOFTXENON_THREADS", 0)) or os.cpu_count() or 1)
        self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="softxenon-raster") if self.threads > 1 else None

    def resize(self, width: int, height: int):
        if (width, height) != (self.framebuffer.width, self.framebuffer.height):
            self.framebuffer = Framebuffer(width, height)

    def clear(self, background=(0.0, 0.0, 0.0)):
        self.framebuffer.clear(background)

    def draw(self, program, vertices, indices, uniforms, texture, cull=CULL_NONE) -> DrawStats:
        """Draw indexed triangles with a shader program (glDrawElements)."""
        linked = programs.link(program)
        fb, buf = self.framebuffer, self.buffers
        n = vertices.shape[0]
        t = indices.shape[0] // 3
        stats = DrawStats(vertices=n, triangles_in=t)
        if n == 0 or t == 0:
            return stats
        nv = program.varyings
        # 1. vertex: clip positions and varyings of every unique vertex (room for clipping)
        clip = buf.get("clip", n + 64, (4,), np.float64)
        var = buf.get(f"varyings{nv}", n + 64, (nv,), np.float32)
        linked.run_vertex_shader(vertices, uniforms, clip, var)
        # 2. clip: assemble triangles, clip them; grow the buffers and retry if too small
        tris = buf.get("tris", t + 64, (3,), np.int64)
        while True:
            n_tris, n_verts = clip_triangles(indices, n, clip, var, tris)
            if n_tris >= 0:
                break
            clip = buf.get("clip", 2 * clip.shape[0], (4,), np.float64, keep_rows=n)
            var = buf.get(f"varyings{nv}", 2 * var.shape[0], (nv,), np.float32, keep_rows=n)
            tris = buf.get("tris", 2 * tris.shape[0], (3,), np.int64)
        stats.triangles_clipped = n_tris
        # 3. setup: to window space, cull, bounding boxes
        cap = tris.shape[0]
        vid = buf.get("vid", cap, (3,), np.int64)
        xy = buf.get("xy", cap, (3, 2), np.int64)
        z = buf.get("z", cap, (3,), np.float64)
        inv_w = buf.get("inv_w", cap, (3,), np.float64)
        bbox = buf.get("bbox", cap, (4,), np.int64)
        kept = setup_triangles(tris, n_tris, clip, fb.width, fb.height, cull, vid, xy, z, inv_w, bbox)
        stats.triangles_set_up = kept
        # 4. rasterize, depth test, fragment shader: row bands shared out between threads
        args = (kept, vid, xy, z, inv_w, bbox, var, uniforms, texture, fb.color, fb.depth)
        n = self.threads if kept * 3 > self.threads else 1  # a few triangles: not worth a thread
        if n == 1:
            stats.fragments = linked.draw_triangles(*args, 0, 1)
        else:
            jobs = [self._pool.submit(linked.draw_triangles, *args, k, n) for k in range(n)]
            stats.fragments = sum(j.result() for j in jobs)
        return stats
