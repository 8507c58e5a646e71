"""The frame machinery around the stages: the deferred draws, the owner marks, the threads.

``Pipeline.queue`` defers a draw and ``Pipeline.resolve`` runs the frame (:func:`run_frame`):

1. stages 1-3 of every queued draw (``geometry_of``: shared out between the threads when
   the frame is big, each draw with work buffers of its own);
2. then each thread, for its own row bands (bands.py), in one round (:class:`FrameBands`):
   the pending clear, the visibility pass of every draw in order, the owner marks
   (``mark_owners``: which triangles still own a pixel), the shading pass of every draw,
   and the read-back.

A small frame's stages 1-3 run on the calling thread alone, draw after draw.  The other
threads then start on their bands at once, each draw's visibility pass as soon as its
stage 3 is done, and take more bands than the calling thread, which joins them late
(``Workers.lead``, adjusted frame by frame so that all end together).

Every draw's visibility pass comes before any shading, so each pixel is shaded once, by
the draw that finally owns it; with GL_LESS that is the colour forward rendering leaves.

The stage kernels release the GIL, so :class:`Workers` runs them on one thread per core;
the calling thread takes the first share itself.
"""

from __future__ import annotations

import os
import queue
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from softxenon.raster.bands import (ALL_BANDS, BANDS, EMPTY_EXTENT, band_at, band_layout, band_rows_of, band_shares,
                                    box_columns, clear_bands)
from softxenon.raster.conventions import DEPTH_CLEAR
from softxenon.raster.framebuffer import TAGS_END
from softxenon.raster.jit import PACK_LANES, njit, pack_changes

# Below this many vertices plus indices in a frame's draws, stages 1-3 run on one thread
PARALLEL_GEOMETRY_MIN = 200_000
# and from this many, the other threads start on their bands meanwhile (run_frame); below
# it a thread's start costs the calling thread more than the overlap gives
AHEAD_GEOMETRY_MIN = 16_384


class Workers:
    """One thread per core (SOFTXENON_THREADS to choose), the caller being the first.
    With ``overlap_geometry`` the others start on a small frame's bands while the caller
    runs its stages 1-3 (run_frame); without it they wait for the caller, which suits a
    process that has other work of its own for the other core then."""

    def __init__(self, threads: int | None = None, overlap_geometry: bool = True):
        self.threads = max(1, threads or int(os.environ.get("SOFTXENON_THREADS", 0)) or os.cpu_count() or 1)
        self._pool = ThreadPoolExecutor(self.threads - 1, thread_name_prefix="softxenon-raster") \
            if self.threads > 1 else None
        self.overlap_geometry = overlap_geometry
        # how many of the calling thread's bands the others take in a small frame (run_frame)
        self.lead = 0.0

    def in_parallel(self, calls):
        """Run calls [(fn, *args), ...], one per thread, and return their results in order.
        The first runs on this thread, which is already awake and holds the GIL."""
        return self.gather(calls[0], [self.start(*call) for call in calls[1:]])

    def start(self, fn, *args):
        """fn(*args) on one of the other threads: its future, for :meth:`gather`."""
        return self._pool.submit(fn, *args)

    def gather(self, first, jobs):
        """first = (fn, *args) on this thread, then the results of ``jobs`` (started), in order."""
        try:
            result = first[0](*first[1:])
        finally:  # the others use the same buffers: they end before anything else runs
            for j in jobs:
                try:
                    j.result()
                except BaseException:  # noqa: BLE001 - raised below, with the results
                    pass
        return [result] + [j.result() for j in jobs]

    def split(self, n, job, smallest):
        """job(a, b) over [0, n) in one slice per thread; below ``smallest`` in one go."""
        if self.threads == 1 or n < smallest:
            job(0, n)
            return
        cuts = np.linspace(0, n, self.threads + 1).astype(np.int64)
        self.in_parallel([(job, int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:])])

    def in_bands(self, job, threads=None):
        """job(share) on each thread, with equal shares of the bands (bands.band_shares)."""
        n = threads or self.threads
        return [job(ALL_BANDS)] if n == 1 else self.in_parallel([(job, s) for s in band_shares(n)])

    def balance(self, results, shares):
        """After a small frame: move the calling thread's bands to the others by as much as
        it ended before them (or back), half the way at a time.  ``results`` end with each
        thread's start and end times."""
        (start, end), others = results[0][-2:], max(r[-1] for r in results[1:])
        per_band = (end - start) / max(shares[0][1] - shares[0][0], 1)
        n = self.threads
        moved = (others - end) / (per_band * (1 + 1 / (n - 1))) if per_band > 0 else 0.0
        self.lead = min(max(self.lead - 0.5 * moved, 0.0), BANDS // n - 1.0)


def run_frame(draws, fb, workers, owned_buffer, geometry, background=None, image=None, read_back=None):
    """Pipeline.resolve: stages 1-3 of the queued draws (``geometry(draw, split)`` each),
    then stage 4 of those with triangles left, after the clear to ``background`` (an
    RGBA8 word, or None); ``read_back`` as rasterize_frame's."""
    total = sum(d.vertices.shape[0] + d.indices.shape[0] for d in draws)
    if (workers.threads == 1 or not workers.overlap_geometry
            or not AHEAD_GEOMETRY_MIN <= total < PARALLEL_GEOMETRY_MIN):
        geometry_of(draws, workers, geometry)
        rasterize_frame([d for d in draws if d.kept], fb, workers, owned_buffer, background, image, read_back)
        return
    # a small frame: stages 1-3 on this thread, while the others start on their bands
    work = FrameBands(fb, owned_buffer, background, image, read_back, workers.threads)
    shares = band_shares(workers.threads, round(workers.lead))
    jobs = [workers.start(work.run, k, share) for k, share in enumerate(shares) if k]
    try:
        for d in draws:
            geometry(d, split=False)  # no jobs for the pool: its threads are busy
            if d.kept:
                work.add(d)
    finally:
        work.close()  # the others go on to the owner marks (after an error, with the draws so far)
        results = workers.gather((work.run, 0, shares[0]), jobs)
    workers.balance(results, shares)
    work.count(results)


def rasterize_frame(draws, fb, workers, owned_buffer, background=None, image=None, read_back=None):
    """Stage 4 for every draw of the frame, each thread in its own row bands (FrameBands);
    ``read_back(fb.rgba, image, share, box, word)`` reads a thread's bands into ``image``
    if given (bands.bands_to_image, with Framebuffer.clean_region).
    Fills each draw's stats.depth_passed and stats.fragments."""
    n = workers.threads if sum(d.kept for d in draws) * 3 > workers.threads else 1  # tiny: one thread
    work = FrameBands(fb, owned_buffer, background, image, read_back, n)
    for d in draws:
        work.add(d)
    work.close()
    work.count(workers.in_parallel([(work.run, k, share) for k, share in enumerate(band_shares(n))]))


class FrameBands:
    """Stage 4 of one frame, as each thread runs it in its own bands (:meth:`run`): the
    clear to ``background`` (an RGBA8 word, or None), pass 1 of every draw, the owner
    marks, pass 2 of every draw, then the read-back if asked.  The draws are added as
    stages 1-3 finish them, and a thread runs pass 1 of each as soon as it is added."""

    def __init__(self, fb, owned_buffer, background, image, read_back, threads):
        self.fb, self.background, self.image, self.read_back = fb, background, image, read_back
        self._owned_buffer, self._threads = owned_buffer, threads
        self._draws = []
        self._feeds = [queue.SimpleQueue() for _ in range(threads)]  # thread k's draws as they come
        self.first_tag = self._next_tag = fb.frame_tags()  # the frame's triangles' tags start here
        if background is not None:
            self.to_clear = fb.clear_box(background)  # the box this frame's clear writes
            if fb.overdraw is not None:
                fb.overdraw[:] = 0  # the overdraw view's counts start at the clear

    def add(self, d):
        """A draw through stages 1-3, with triangles to rasterize: its triangles get the
        next d.kept tags."""
        d.stats.first_tag = self._next_tag
        self._next_tag += d.kept
        if self._next_tag > TAGS_END:
            raise RuntimeError("more than 2**31 triangles in one frame")
        self._draws.append(d)
        for feed in self._feeds[1:]:
            feed.put(d)

    def close(self):
        """Every draw is in: the owner marks' layout, then the threads may go past pass 1."""
        draws, tags = self._draws, self._next_tag - self.first_tag
        self.fb.next_tag = self._next_tag
        # owned[thread, tag - first_tag]: the triangle with that tag owns a pixel of the thread's bands
        rows = self._threads * tags
        self.owned = self._owned_buffer.get("owned", rows, (), np.uint8)[:rows].reshape(self._threads, tags)
        self.extent = frame_extent(draws)
        self.fb.drawn(self.extent)
        for feed in self._feeds[1:]:
            feed.put(None)

    def run(self, k, share):
        """Thread k's part, in its bands ``share``: per draw, the fragments that passed
        the depth test and those shaded; then the start and end times."""
        start, fb = time.perf_counter(), self.fb
        if self.background is not None:
            clear_bands(fb.rgba, fb.depth, self.background, DEPTH_CLEAR, share, self.to_clear)
        draws = self._draws if k == 0 else iter(self._feeds[k].get, None)  # thread 0 adds them
        won = [d.code.rasterize_depth(d.triangles, d.bins, fb.planes, d.first_tag, share, fb.overdraw) for d in draws]
        owned, first = self.owned[k], self.first_tag
        mark_owners(fb.ids, first, owned, self.extent, share)
        shaded = [d.code.draw_triangles(d.triangles, d.bins, d.uniforms, d.texture, fb.planes, d.first_tag,
                                        owned[d.first_tag - first:d.first_tag - first + d.kept], share)
                  for d in self._draws]
        if self.image is not None:
            self.read_back(fb.rgba, self.image, share, *fb.clean_region())
        return won, shaded, start, time.perf_counter()

    def count(self, results):
        """Each draw's stats.depth_passed and stats.fragments, from every thread's run()."""
        for i, d in enumerate(self._draws):
            d.stats.depth_passed = sum(r[0][i] for r in results)
            d.stats.fragments = sum(r[1][i] for r in results)


def frame_extent(draws) -> np.ndarray:
    """The box (x0, y0, x1, y1) around every triangle of the frame: no pixel outside it
    holds one of this frame's tags."""
    boxes = [d.bins.extent for d in draws] or [EMPTY_EXTENT]
    return np.array([min(int(b[0]) for b in boxes), min(int(b[1]) for b in boxes),
                     max(int(b[2]) for b in boxes), max(int(b[3]) for b in boxes)], dtype=np.int64)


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


@njit(cache=True, nogil=True)
def mark_owners(ids, first_tag, owned, extent, share):
    """Between the passes: owned[tag - first_tag] = 1 for every tag of this frame's
    triangles (first_tag on, one per entry of ``owned``) that a pixel of a thread's share
    of the bands holds; older frames' tags are smaller and ignored.  Only the pixels inside
    ``extent`` = (x0, y0, x1, y1), the box around the frame's triangles, can hold one of
    this frame's tags: the rest is not read.  A row's runs of one tag are marked once: with
    AVX-512 or AVX2, the tags where a run starts are found a vector at a time
    (jit.pack_changes).  Clears ``owned`` first: the pipeline reuses it from frame to frame."""
    owned[:] = 0
    height = ids.shape[0]
    n_bands, band_rows = band_layout(height)
    x0, x1 = box_columns(extent, ids.shape[1])
    starts = np.empty(max(PACK_LANES, 1), np.uint32)  # the tags where runs start, a vector's worth
    for pos in range(share[0], min(share[1], n_bands)):
        y0, y1 = band_rows_of(band_at(pos, n_bands), band_rows, height)
        for y in range(max(y0, extent[1]), min(y1, extent[3] + 1)):
            last = np.uint32(0)  # no triangle's tag
            if PACK_LANES:  # a constant: compiled as one loop or the other
                row = ids[y]
                for x in range(x0, x1, PACK_LANES):
                    for j in range(pack_changes(row, x, x1 - x, last, starts)):
                        mark_owner(owned, starts[j], first_tag)
                    last = row[min(x + PACK_LANES, x1) - 1]
                continue
            row = ids[y, x0:x1]  # indexed from 0: numba adds no negative-index fix-up
            for i in range(row.shape[0]):
                tag = row[i]
                if tag == last:  # runs of one triangle's pixels: marked once
                    continue
                last = tag
                mark_owner(owned, tag, first_tag)


@njit(cache=True, inline="always")
def mark_owner(owned, tag, first_tag):
    """owned[tag - first_tag] = 1 if the tag is one of this frame's."""
    k = np.int64(tag) - first_tag
    if 0 <= k < owned.shape[0]:
        owned[k] = 1
