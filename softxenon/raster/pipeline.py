"""The pipeline in order: one draw call is four stage calls.

    vertices --vertex--> clip positions + varyings --clip--> triangles
             --setup--> window-space triangles, binned into row bands
             --rasterize (+ fragment shader)--> framebuffer

:meth:`Pipeline.draw` is glDrawElements: it runs the four stages of one draw, in the
order above.  A whole frame goes faster through :meth:`Pipeline.queue` for every draw,
then :meth:`Pipeline.resolve`, which runs the same stages with every draw's visibility
pass first, so each pixel is shaded once (frame.py).  The images are identical.

:class:`Pipeline` owns a framebuffer and the work buffers the stages write into (one set
per queued draw); they grow when a draw needs more room and are reused afterwards, so a
steady frame loop allocates almost nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from softxenon.raster import frame
from softxenon.raster import program as programs
from softxenon.raster.bands import (ALL_BANDS, BANDS, EMPTY_EXTENT, Bins, band_layout, band_table, bands_to_bgra,
                                    bands_to_image, bin_triangles, count_bins, fill_bins)
from softxenon.raster.clip import clip_triangles, vertex_outcodes
from softxenon.raster.framebuffer import Framebuffer, rgba8
from softxenon.raster.jit import Compiled, fingerprints
from softxenon.raster.rasterize import rasterize_depth
from softxenon.raster.setup import CULL_NONE, Triangles, set_up, setup_triangles, triangle_buffers, viewport_transform

# From this many triangles a draw alone is clipped and set up in one part per thread
PARALLEL_SETUP_MIN = 32_768


@dataclass
class DrawStats:
    """What one draw did, for tests and curious users (after fauxgl's RasterizeInfo)."""
    vertices: int = 0           # vertex shader invocations
    triangles_in: int = 0       # triangles in the index buffer
    triangles_clipped: int = 0  # triangles leaving the clip stage
    triangles_set_up: int = 0   # triangles reaching the rasterizer
    depth_passed: int = 0       # fragments that passed the depth test when drawn
    fragments: int = 0          # fragments shaded: the pixels this draw owns at the end
    first_tag: int = 0          # its triangle t's tag is first_tag + t (frame.FrameBands.add)


class Buffers:
    """Reusable work arrays, grown by half again whenever a draw needs more rows."""

    def __init__(self):
        self._arrays = {}

    def get(self, name, rows, shape_tail, dtype, keep_rows=0):
        a = self._arrays.get(name)
        if a is None or a.shape[0] < rows or a.shape[1:] != shape_tail:
            new = np.empty((max(rows, int(1.5 * (a.shape[0] if a is not None else 0))),) + shape_tail, dtype)
            if a is not None and keep_rows and a.shape[1:] == shape_tail:
                kept = min(keep_rows, a.shape[0])  # the rows it has of them
                new[:kept] = a[:kept]
            self._arrays[name] = a = new
        return a


@dataclass
class Draw:
    """One draw call on its way through the stages: its inputs, then what each made."""
    linked: object              # the linked program (program.link)
    uniforms: object
    texture: object
    vertices: np.ndarray        # float32 (N, 8), the indexed VBO
    indices: np.ndarray         # int (3T,)
    cull: int
    n_varyings: int             # the program's varying floats per vertex
    buffers: Buffers
    stats: DrawStats
    code: Compiled = None       # the kernels of its stages (draw_code): set before stage 1
    clip: np.ndarray = None     # 1. vertex: clip-space positions and varyings per vertex
    varyings: np.ndarray = None
    tris: np.ndarray = None     # 2. clip: the triangles' vertex indices
    triangles: Triangles = None  # 3. setup: what the rasterizer reads
    bins: Bins = None           #    and each row band's list of them

    @property
    def kept(self) -> int:
        return self.triangles.kept if self.triangles is not None else 0

    @property
    def first_tag(self) -> int:
        """4. rasterize: triangle t's tag is first_tag + t (frame.FrameBands.add)."""
        return self.stats.first_tag


class Pipeline:
    def __init__(self, width: int, height: int, threads: int | None = None, overlap_geometry: bool = True):
        """``threads`` and ``overlap_geometry``: frame.Workers."""
        self._fb = Framebuffer(width, height)
        self._pending_clear = None  # clear() waits for the next resolve (see clear)
        self._slots = []            # Buffers, one per queued draw
        self._frame = Buffers()     # per-frame work arrays (the owner marks)
        self._queue = []            # the Draws waiting for resolve()
        self.workers = frame.Workers(threads, overlap_geometry)

    @property
    def threads(self) -> int:
        return self.workers.threads

    def draw(self, program, vertices, indices, uniforms, texture, cull=CULL_NONE) -> DrawStats:
        """Draw indexed triangles with a shader program now (glDrawElements)."""
        self.resolve()  # draws queued earlier come first
        d = self._new_draw(program, vertices, indices, uniforms, texture, cull)
        if d.stats.triangles_in == 0 or d.stats.vertices == 0:
            return d.stats
        d.code = draw_code(d, self._fb.overdraw)
        vertex_stage(d, self.workers, split=True)          # 1. vertex shader per unique vertex
        clip_stage(d)                                      # 2. primitive assembly, clipping
        setup_stage(d, self._fb.width, self._fb.height)    # 3. window space, culling, binning
        if d.kept:                                         # 4. rasterization and fragment shader
            frame.rasterize_frame([d], self._fb, self.workers, self._frame, self._take_clear())
        else:
            self._apply_clear()
        return d.stats

    def queue(self, program, vertices, indices, uniforms, texture, cull=CULL_NONE) -> DrawStats:
        """A draw for :meth:`resolve`, which runs all its stages.  The returned stats are
        complete after resolve().  Arrays passed in must stay unchanged until then."""
        d = self._new_draw(program, vertices, indices, uniforms, texture, cull)
        if d.stats.triangles_in and d.stats.vertices:
            self._queue.append(d)
        return d.stats

    def resolve(self):
        """Run every queued draw (frame.py): stages 1-3 of each, then each thread does both
        raster passes of every draw for its own row bands."""
        self._resolve(None, None)

    def clear(self, background=(0.0, 0.0, 0.0)):
        """glClear of colour and depth.  Done by the next resolve(), each thread clearing
        its own row bands just before it rasterizes them; reading the framebuffer first
        applies it."""
        if self._queue:
            self.resolve()  # draws queued before the clear come first, as in GL
        self._pending_clear = rgba8(*(float(c) for c in background))

    @property
    def framebuffer(self) -> Framebuffer:
        """The framebuffer, with any clear() still waiting applied.  The caller may write
        its planes, so the next clear is of all of it (Framebuffer.forget_clear)."""
        self._apply_clear()
        self._fb.forget_clear()
        return self._fb

    def resize(self, width: int, height: int):
        if (width, height) != (self._fb.width, self._fb.height):
            self._fb = Framebuffer(width, height)

    def image(self) -> np.ndarray:
        """The frame as a top-down (H, W, 3) uint8 image.  Draws still queued are resolved
        first, each thread converting its own bands as soon as it has shaded them."""
        out = np.empty((self._fb.height, self._fb.width, 3), dtype=np.uint8)
        if self._queue:
            self._resolve(out, bands_to_image)
        else:
            self._apply_clear()
            self._fb.to_image(out, self.workers.in_bands)
        return out

    def image_bgra(self) -> np.ndarray:
        """The frame as a window holds its pixels: top-down rows of BGRA8, an (H, W, 4)
        uint8 array (bytes b, g, r, a), read back in the threads' bands like :meth:`image`.
        The viewer's form: with these bytes its window texture is a copy of the frame, and
        the blit onto the window is one too (softxenon/viewer/window.py)."""
        fb = self._fb
        out = np.empty((fb.height, fb.width), dtype=np.uint32)
        if self._queue:
            self._resolve(out, bands_to_bgra)
        else:
            self._apply_clear()
            self._fb.to_bgra(out, self.workers.in_bands)
        return out.view(np.uint8).reshape(fb.height, fb.width, 4)  # little-endian: b, g, r, a

    def compile(self, program, uniforms, texture):
        """Compile a shader program's kernels for textures with ``texture``'s filter, or load
        them from numba's disk cache, without drawing: its vertex loop and shading pass run
        on no vertices and no triangles, with arguments of the types a draw gives them.  The
        pipeline's own stages are left alone, so that processes compiling different
        programs at once do not each compile those too (softxenon.warmup)."""
        d = self._new_draw(program, np.zeros((0, 8), np.float32), np.zeros(0, np.uint32), uniforms, texture,
                           CULL_NONE)
        d.clip, d.varyings = np.zeros((1, 4)), np.zeros((1, program.floats), np.float32)
        d.linked.run_vertex_shader(d.vertices, uniforms, d.clip, d.varyings)
        d.triangles = triangle_buffers(1, 1, d.varyings)
        d.bins = Bins(np.zeros(BANDS + 1, np.int64), np.zeros(1, np.int32), np.zeros(4, np.int64))
        d.linked.draw_triangles(d.triangles, d.bins, uniforms, texture, self._fb.planes, d.first_tag,
                                np.zeros(1, np.uint8), ALL_BANDS)

    # --- the frame machinery's hooks -------------------------------------------------------

    def _new_draw(self, program, vertices, indices, uniforms, texture, cull) -> Draw:
        if len(self._slots) <= len(self._queue):
            self._slots.append(Buffers())
        stats = DrawStats(vertices=vertices.shape[0], triangles_in=indices.shape[0] // 3)
        # C order (a copy only if they are not): their slices then have the type they have (draw_code)
        vertices, indices = np.ascontiguousarray(vertices), np.ascontiguousarray(indices)
        return Draw(programs.link(program), uniforms, texture, vertices, indices, int(cull), program.floats,
                    self._slots[len(self._queue)], stats)

    def _resolve(self, image, read_back):
        """resolve(); with ``image`` the threads also read their bands back into it."""
        queue, self._queue, fb = self._queue, [], self._fb
        if queue or image is not None or self._pending_clear is not None:
            frame.run_frame(queue, fb, self.workers, self._frame, lambda d, split: geometry(d, self.workers, fb, split),
                            self._take_clear(), image, read_back)

    def _take_clear(self):
        background, self._pending_clear = self._pending_clear, None
        return background

    def _apply_clear(self):
        if self._pending_clear is not None:
            self._fb.clear(self._take_clear(), self.workers.in_bands)


# --- stages 1-3 of one draw ------------------------------------------------------------------

def draw_code(d: Draw, overdraw) -> Compiled:
    """The kernels of a draw's stages, each called straight to its compiled code after its
    first call (jit.Compiled), without numba's dispatch.  Shared by the draws of one kind:
    the same program and the same types of what comes from outside the pipeline
    (vertices, indices, uniforms, texture, and ``overdraw``, the framebuffer's overdraw
    counts); the pipeline makes every other argument, of the same types in every frame."""
    types = fingerprints(d.vertices, d.indices, d.uniforms, d.texture, overdraw)
    if types is None:  # an argument numba cannot fingerprint: the kernels themselves, its dispatch
        return SimpleNamespace(**_kernels_of(d))
    code = _draw_code.get((d.linked, types))
    if code is None:
        code = _draw_code[d.linked, types] = Compiled(**_kernels_of(d))
    return code


def _kernels_of(d: Draw) -> dict:
    return dict(run_vertex_shader=d.linked.run_vertex_shader, vertex_outcodes=vertex_outcodes,
                clip_triangles=clip_triangles, setup_triangles=setup_triangles, bin_triangles=bin_triangles,
                rasterize_depth=rasterize_depth, draw_triangles=d.linked.draw_triangles)


_draw_code = {}  # (linked program, the outside arguments' fingerprints) -> its Compiled


def geometry(d: Draw, workers, fb, split=True):
    """Stages 1-3 of one draw, as Pipeline.draw runs them; with ``split``, a big draw's
    stages 2 and 3 on every thread (clip_and_set_up_in_parts)."""
    d.code = draw_code(d, fb.overdraw)
    vertex_stage(d, workers, split)
    if split and workers.threads > 1 and d.indices.shape[0] >= 3 * PARALLEL_SETUP_MIN:
        clip_and_set_up_in_parts(d, workers, fb.width, fb.height)
        return
    clip_stage(d)
    setup_stage(d, fb.width, fb.height)


def vertex_stage(d: Draw, workers, split=True):
    """1. The vertex shader on every unique vertex: clip positions and varyings, with room
    for the vertices clipping adds.  Big meshes are cut into one slice per thread."""
    n, nv = d.vertices.shape[0], d.n_varyings
    d.clip = d.buffers.get("clip", n + 64, (4,), np.float64)
    d.varyings = d.buffers.get(f"varyings{nv}", n + 64, (nv,), np.float32)
    workers.split(n, lambda a, b: d.code.run_vertex_shader(d.vertices[a:b], d.uniforms, d.clip[a:b], d.varyings[a:b]),
                  smallest=4096 if split else n + 1)


def clip_stage(d: Draw):
    """2. Primitive assembly and clipping against the frustum; when clipping makes more
    triangles or vertices than the buffers hold, they grow and it runs again."""
    n, t, nv = d.vertices.shape[0], d.indices.shape[0] // 3, d.n_varyings
    d.tris = d.buffers.get("tris", t + 64, (3,), np.int32)
    codes = d.buffers.get("codes", n, (), np.int32)
    d.code.vertex_outcodes(d.clip, 0, n, codes)
    while True:
        n_tris, _ = d.code.clip_triangles(d.indices, n, d.clip, d.varyings, d.tris, n, codes)
        if n_tris >= 0:
            break
        rows = 2 * min(d.clip.shape[0], d.varyings.shape[0])  # the one that ran out (another draw
        # of this slot may have grown "clip", which all programs share)
        d.clip = d.buffers.get("clip", rows, (4,), np.float64, keep_rows=n)
        d.varyings = d.buffers.get(f"varyings{nv}", rows, (nv,), np.float32, keep_rows=n)
        d.tris = d.buffers.get("tris", 2 * d.tris.shape[0], (3,), np.int32)
    d.stats.triangles_clipped = n_tris


def setup_stage(d: Draw, width, height):
    """3. Perspective divide, viewport, culling and bounding boxes; then each row band's
    list of the triangles (bands.bin_triangles) for the rasterizer."""
    buf, cap_v = d.buffers, d.clip.shape[0]
    out = Triangles(0, d.tris, buf.get("bbox", d.tris.shape[0], (4,), np.int32),  # vid: compacted in place
                    buf.get("win_xy", cap_v, (2,), np.int32), buf.get("win_z", cap_v, (), np.float64),
                    buf.get("win_iw", cap_v, (), np.float64), d.varyings)
    d.triangles = out._replace(kept=d.code.setup_triangles(d.tris, d.stats.triangles_clipped, d.clip, width, height,
                                                           d.cull, out))
    bin_stage(d, height)


def bin_stage(d: Draw, height):
    """The end of stage 3: each row band's list of the set-up triangles (bands.bin_triangles)."""
    buf = d.buffers
    d.stats.triangles_set_up = d.kept
    d.bins = Bins(buf.get("starts", BANDS + 1, (), np.int64), buf.get("lists", d.kept + 2 * BANDS, (), np.int32),
                  buf.get("extent", 4, (), np.int64))
    needed = d.code.bin_triangles(d.triangles, height, d.bins)
    if needed > d.bins.lists.shape[0]:
        d.bins = d.bins._replace(lists=buf.get("lists", needed, (), np.int32))
        d.code.bin_triangles(d.triangles, height, d.bins)


def clip_and_set_up_in_parts(d: Draw, workers, width, height):
    """Stages 2 and 3 of a big draw on every thread, in three rounds.  First each thread
    takes a share of the vertices (their outcodes, their window coordinates).  Then a part
    of the index buffer: it clips it into rows of the triangle buffer of its own, the
    vertices it makes going to rows of its own too, sets it up there and counts its
    triangles per band.  The parts' triangles are moved together, in submission order, and
    each thread lists its part's in the bands.  The same triangles and bins, in the same
    order, as clip_stage and setup_stage give (only the new vertices' row numbers differ)."""
    n, t, nv, k = d.vertices.shape[0], d.indices.shape[0] // 3, d.n_varyings, workers.threads
    buf = d.buffers
    codes = buf.get("codes", n, (), np.int32)
    win = [None] * 3

    def grow(new_vertices, new_triangles):  # room for each part's new vertices and triangles
        rows = n + k * new_vertices
        d.clip = buf.get("clip", rows, (4,), np.float64, keep_rows=n)
        d.varyings = buf.get(f"varyings{nv}", rows, (nv,), np.float32, keep_rows=n)
        win[:] = (buf.get("win_xy", rows, (2,), np.int32, keep_rows=n),
                  buf.get("win_z", rows, (), np.float64, keep_rows=n),
                  buf.get("win_iw", rows, (), np.float64, keep_rows=n))
        d.tris = buf.get("tris", t + k * new_triangles, (3,), np.int32)
        return ((min(d.clip.shape[0], d.varyings.shape[0], *(w.shape[0] for w in win)) - n) // k,
                (d.tris.shape[0] - t) // k)
    room_v, room_t = grow(64, 64)

    def vertex_share(p):
        lo, hi = n * p // k, n * (p + 1) // k
        vertex_outcodes(d.clip, lo, hi, codes)
        viewport_transform(d.clip, lo, hi, width, height, *win)
    workers.in_parallel([(vertex_share, p) for p in range(k)])

    band_of, n_bands = band_table(height), band_layout(height)[0]
    cuts = [t * p // k for p in range(k + 1)]  # part p: triangles [cuts[p], cuts[p + 1])
    while True:
        counts = np.zeros((k, n_bands), np.int64)  # part p's triangles in band b
        extents = np.tile(np.array(EMPTY_EXTENT, np.int64), (k, 1))
        tri_rows = [cuts[p] + p * room_t for p in range(k)]  # where part p's triangles go
        bbox = buf.get("bbox", d.tris.shape[0], (4,), np.int32)

        def part(p):
            a, b, lo = cuts[p], cuts[p + 1], tri_rows[p]
            first, end = n + p * room_v, n + (p + 1) * room_v  # its new vertices' rows
            tris, boxes = d.tris[lo:lo + b - a + room_t], bbox[lo:lo + b - a + room_t]
            n_tris, last = clip_triangles(d.indices[3 * a:3 * b], n, d.clip[:end], d.varyings[:end], tris, first,
                                          codes)
            if n_tris < 0:
                return -1, -1
            viewport_transform(d.clip, first, last, width, height, *win)
            kept = set_up(tris, n_tris, width, height, d.cull, Triangles(0, tris, boxes, *win, d.varyings))
            count_bins(boxes, 0, kept, band_of, counts[p], extents[p])
            return n_tris, kept
        made = workers.in_parallel([(part, p) for p in range(k)])
        if all(m[0] >= 0 for m in made):
            break
        room_v, room_t = grow(2 * room_v, 2 * room_t)  # a part ran out of room: the parts again
    d.stats.triangles_clipped = sum(m[0] for m in made)
    at = [0] * (k + 1)  # part p's triangles are to be rows [at[p], at[p + 1])
    for p in range(k):  # each part's rows down after the ones before (numpy copes with the overlap)
        lo, kept = tri_rows[p], made[p][1]
        at[p + 1] = at[p] + kept
        d.tris[at[p]:at[p + 1]] = d.tris[lo:lo + kept]
        bbox[at[p]:at[p + 1]] = bbox[lo:lo + kept]
    d.triangles = Triangles(at[k], d.tris, bbox, *win, d.varyings)
    d.stats.triangles_set_up = at[k]

    starts = buf.get("starts", BANDS + 1, (), np.int64)
    starts[0] = 0
    starts[1:n_bands + 1] = np.cumsum(counts.sum(axis=0))
    fills = starts[:n_bands] + np.cumsum(counts, axis=0) - counts  # part p's first entry in each band
    extent = buf.get("extent", 4, (), np.int64)
    extent[:] = extents[:, :2].min(axis=0).tolist() + extents[:, 2:].max(axis=0).tolist()
    d.bins = Bins(starts, buf.get("lists", int(starts[n_bands]), (), np.int32), extent)
    workers.in_parallel([(fill_bins, bbox, at[p], at[p + 1], band_of, fills[p], d.bins.lists)
                         for p in range(k)])
