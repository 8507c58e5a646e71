"""The frame machinery around the stages: the deferred draws, the owner marks, the threads.

``Pipeline.queue`` defers a draw and ``Pipeline.resolve`` runs the frame (:func:`run_frame`):

1. stages 1-3 of every queued draw (``geometry_of``: shared out between the threads when
   the frame is big, each draw with work buffers of its own);
2. then each thread, for its own row bands (bands.py), in one round: the pending clear,
   the visibility pass of every draw in order, the owner marks (``mark_owners``: which
   triangles still own a pixel), the shading pass of every draw, and the read-back.

Every draw's visibility pass comes before any shading, so each pixel is shaded once, by
the draw that finally owns it; with GL_LESS that is the colour forward rendering leaves.

The stage kernels release the GIL, so :class:`Workers` runs them on one thread per core;
the calling thread takes the first share itself.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from softxenon.raster.bands import band_layout, band_rows_of, clear_bands
from softxenon.raster.conventions import DEPTH_CLEAR
from softxenon.raster.jit import njit
from softxenon.raster.rasterize import rasterize_depth

# Below this many vertices plus indices in a frame's draws, stages 1-3 run on one thread
PARALLEL_GEOMETRY_MIN = 200_000


class Workers:
    """One thread per core (SOFTXENON_THREADS to choose), the caller being the first."""

    def __init__(self, threads: int | None = None):
        self.threads = max(1, threads or int(os.environ.get("SOFTXENON_THREADS", 0)) or os.cpu_count() or 1)
        self._pool = ThreadPoolExecutor(self.threads - 1, thread_name_prefix="softxenon-raster") \
            if self.threads > 1 else None

    def in_parallel(self, calls):
        """Run calls [(fn, *args), ...], one per thread, and return their results in order.
        The first runs on this thread, which is already awake and holds the GIL."""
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

    def split(self, n, job, smallest):
        """job(a, b) over [0, n) in one slice per thread; below ``smallest`` in one go."""
        if self.threads == 1 or n < smallest:
            job(0, n)
            return
        cuts = np.linspace(0, n, self.threads + 1).astype(np.int64)
        self.in_parallel([(job, int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:])])

    def in_bands(self, job, threads=None):
        """job(share) on each thread, share = (k, n): thread k takes bands k, k + n, ..."""
        n = threads or self.threads
        return [job((0, 1))] if n == 1 else self.in_parallel([(job, (k, n)) for k in range(n)])


def geometry_of(draws, workers, geometry):
    """Stages 1-3 of the queued draws, ``geometry(draw, split)`` each.  With several big
    draws each thread takes a share, balanced by size; one draw alone, or one that is
    more than half of the work, splits its own between the threads instead.  Small frames
    run on this thread: their kernels take microseconds and the Python between them holds
    the GIL, so threads would only take turns."""
    def size(d):  # vertices + indices: the work of its stages 1-3
        return d.vertices.shape[0] + d.indices.shape[0]
    total = sum(map(size, draws))
    if (workers.threads == 1 or len(draws) < 2 or total < PARALLEL_GEOMETRY_MIN
            or 2 * max(map(size, draws)) > total):
        for d in draws:
            geometry(d, split=True)
        return
    shares = [[] for _ in range(workers.threads)]
    load = [0] * workers.threads
    for d in sorted(draws, key=size, reverse=True):
        k = load.index(min(load))  # the least loaded thread takes the next biggest draw
        shares[k].append(d)
        load[k] += size(d)

    def run(share):
        for d in share:
            geometry(d, split=False)  # no nested jobs on the pool
    workers.in_parallel([(run, share) for share in shares])


def rasterize_frame(draws, fb, workers, owned_buffer, background=None, image=None, read_back=None):
    """Stage 4 for every draw of the frame, each thread in its own row bands: the clear to
    ``background`` (an RGBA8 word, or None), pass 1 of every draw, the owner marks, pass 2
    of every draw, then ``read_back(fb.rgba, image, share)`` if asked.
    Fills each draw's stats.depth_passed and stats.fragments."""
    token0 = draws[0].token
    # owned[thread, offsets[k - token0] + t]: triangle t of the draw with token k owns a pixel
    offsets = np.zeros(draws[-1].token - token0 + 2, dtype=np.int64)
    for d in draws:
        offsets[d.token - token0 + 1] = d.kept
    offsets = np.cumsum(offsets)
    n = workers.threads if offsets[-1] * 3 > workers.threads else 1  # tiny: one thread
    owned = owned_buffer.get("owned", n * offsets[-1], (), np.uint8)[:n * offsets[-1]].reshape(n, -1)
    extent = frame_extent(draws)

    if background is not None and fb.overdraw is not None:
        fb.overdraw[:] = 0  # the overdraw view's counts start at the clear

    def bands(share):
        first = share[0]
        if background is not None:
            clear_bands(fb.rgba, fb.depth, background, DEPTH_CLEAR, share)
        won = [rasterize_depth(d.triangles, d.bins, fb.planes, d.token, share, fb.overdraw) for d in draws]
        mark_owners(fb.ids, token0, offsets, owned[first], extent, share)
        shaded = [d.linked.draw_triangles(d.triangles, d.bins, d.uniforms, d.texture, fb.planes, d.token,
                                          owned[first, offsets[d.token - token0]:offsets[d.token - token0 + 1]],
                                          share) for d in draws]
        if image is not None:
            read_back(fb.rgba, image, share)
        return won, shaded

    results = workers.in_bands(bands, n)
    for i, d in enumerate(draws):
        d.stats.depth_passed = sum(r[0][i] for r in results)
        d.stats.fragments = sum(r[1][i] for r in results)


def frame_extent(draws) -> np.ndarray:
    """The box (x0, y0, x1, y1) around every triangle of the frame: no pixel outside it
    holds one of this frame's tags."""
    boxes = [d.bins.extent for d in draws]
    return np.array([min(int(b[0]) for b in boxes), min(int(b[1]) for b in boxes),
                     max(int(b[2]) for b in boxes), max(int(b[3]) for b in boxes)], dtype=np.int64)


@njit(cache=True, nogil=True)
def mark_owners(ids, token0, offsets, owned, extent, share):
    """Between the passes: owned[offsets[k - token0] + t] = 1 for every triangle t of the
    draw with token k that owns a pixel in a thread's share of the bands
    (tags of older frames have smaller tokens and are ignored).  Only the pixels inside
    ``extent`` = (x0, y0, x1, y1), the box around the frame's triangles, can hold one of
    this frame's tags: the rest is not read.  Clears ``owned`` first: the pipeline reuses
    it from frame to frame."""
    first_band, band_step = share
    owned[:] = 0
    height = ids.shape[0]
    n_bands, band_rows = band_layout(height)
    n_tokens = offsets.shape[0] - 1
    x0, x1 = max(extent[0], 0), min(extent[2] + 1, ids.shape[1])
    for band in range(first_band, n_bands, band_step):
        y0, y1 = band_rows_of(band, band_rows, height)
        for y in range(max(y0, extent[1]), min(y1, extent[3] + 1)):
            last = -1
            for x in range(x0, x1):
                tag = ids[y, x]
                if tag == last:  # runs of one triangle's pixels: marked once
                    continue
                last = tag
                k = (tag >> 32) - token0
                if 0 <= k < n_tokens:
                    owned[offsets[k] + (tag & 0xFFFFFFFF)] = 1
