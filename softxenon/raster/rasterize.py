"""Stage 4, rasterization: which pixel centres each triangle covers, at what depth, with
which perspective-correct varyings; then the depth test, the fragment shader, and the
writes to the framebuffer.

It runs in two passes over each draw's triangles, so that no hidden fragment is shaded:

1. ``rasterize_depth`` (visibility): coverage and the depth test only.  A pixel that a
   fragment wins keeps its depth and the *tag* of the triangle that drew it in the
   framebuffer's ``ids`` buffer: a uint32, the draw's ``first_tag`` plus the triangle's
   number, the frame's triangles numbered on from those of the frames before
   (Framebuffer.frame_tags), so an old frame's tag never matches.
2. ``draw_triangles`` (shading, in kernel_template.py: it runs the program's fragment
   shader): walks the same triangles again, skipping those that own no pixel
   (``mark_owners`` runs between the passes), lists the pixels whose tag is the
   triangle's own (``queue_rows``), interpolates their varyings (the weights in
   ``interpolate_fragments``, then ``interpolate_varyings``) and, 256 fragments at a time,
   runs the fragment shader over them (``shade_batch``) and writes the colours
   (``write_colours``): once per visible pixel.  This module has the parts of it that do
   not depend on the program.

The loops over pixels and fragments are written so that LLVM compiles them to SIMD code
(4-16 pixels per instruction): no branch it cannot turn into a select, counters from 0 or
unsigned (numba checks signed indices for negative values), and the functions compiled
with ``njit_noalias`` where their arrays never overlap (see jit.py).  Rows of SPAN_MIN
pixels or more are first trimmed to the triangle's span (``row_span``); where a loop's
last partial step would run scalar (AVX2), the loops run whole steps (``whole_steps``,
``whole_fragments``).

The pipeline runs pass 1 for every draw of a frame before any pass 2 (``Pipeline.queue``
+ ``resolve``), or both back to back for a lone draw (``Pipeline.draw``).  With GL_LESS a
later fragment replaces an earlier one only when strictly nearer, so "the fragment that
wins the depth test last" is exactly the colour GL's forward rendering leaves: the image
is the same, the fragment shader runs once per pixel instead of once per layer.

in   tris      setup.Triangles      the set-up triangles (counter-clockwise) and their vertices
     bins      bands.Bins           each row band's triangles
     u, tex                         uniforms and the draw's texture, for the shader
out  fb        framebuffer.Planes   rgba (RGBA8; row 0 the bottom row), depth, ids
     returns the number of fragments that won the depth test (pass 1) or were shaded (2)

For an edge from a to b, the edge function of a point p is

    E(p) = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)

computed exactly in int64 on the 1/256-pixel grid (pass 1 steps it along a row in
float64 or int32, where that is exact too: rasterize_depth).  E > 0 on the inside of a
counter-clockwise triangle; a pixel centre with E == 0 is inside only on a bottom or left
edge (conventions.is_top_left), so shared edges are drawn exactly once.  The three edge
functions, divided by twice the area, are the screen-space barycentrics l0, l1, l2:

    depth     z = l0 z0 + l1 z1 + l2 z2                  (linear in screen space, as GL)
    varying   a = sum(l_k a_k / w_k) / sum(l_k / w_k)    (perspective-correct)

The rows are split into BANDS bands, shared out between threads (bands.py); each band keeps the
triangles' submission order, so the result never depends on the thread count.

Testing depth before shading is legal because the shaders neither discard nor write
depth.
"""

from typing import NamedTuple

import numpy as np

from softxenon.raster.bands import band_at, band_layout, band_rows_of
from softxenon.raster.conventions import HALF_PIXEL, SUBPIXEL, is_top_left
from softxenon.raster.jit import (PACK_LANES, PACK_ROOM, TARGET, add32, njit, njit_noalias, pack_tagged,
                                  shader_function)

SPAN_MIN = 32  # rows at least this long are trimmed to the triangle's span (row_span)
# pass 1's rows are run in whole steps of this many pixels (whole_steps): 4, the float64
# lanes of AVX2, where a loop's remainder runs scalar; 1 (the span as it is) where it runs
# masked, as with AVX-512 (jit.py), which the rounding only slows down
ROW_STEP = 1 if TARGET.masked_tails else 4


# The small helpers are inlined by LLVM (jit.shader_function), compiled once each, not by
# numba (inline="always"), which types them again inside every kernel that calls them.
@shader_function
def top_left_bias(dx, dy):
    """What the fill rule adds to an edge function: 0 for a bottom or left edge (a centre
    on it is inside), -1 otherwise, so "inside" is E + bias >= 0 for every edge."""
    return 0 if is_top_left(dx, dy) else -1


@shader_function
def edge_functions(win_xy, vid, t, px, py):
    """Triangle t's edge steps and its three edge functions at the centre of pixel
    (px, py): (a0, b0, a1, b1, a2, b2, e0, e1, e2).  Edge k is opposite vertex k and
    E_k(p) = a_k * (p.x - x) + b_k * (p.y - y) for a point (x, y) on it, so stepping one
    pixel right adds a_k * SUBPIXEL and one row up adds b_k * SUBPIXEL; e0 + e1 + e2 is
    twice the triangle's area wherever it is taken."""
    i0, i1, i2 = vid[t, 0], vid[t, 1], vid[t, 2]
    x0, y0 = np.int64(win_xy[i0, 0]), np.int64(win_xy[i0, 1])  # int64: the products below
    x1, y1 = np.int64(win_xy[i1, 0]), np.int64(win_xy[i1, 1])
    x2, y2 = np.int64(win_xy[i2, 0]), np.int64(win_xy[i2, 1])
    a0, b0 = y1 - y2, x2 - x1
    a1, b1 = y2 - y0, x0 - x2
    a2, b2 = y0 - y1, x1 - x0
    cx = px * SUBPIXEL + HALF_PIXEL
    cy = py * SUBPIXEL + HALF_PIXEL
    return (a0, b0, a1, b1, a2, b2,
            a0 * (cx - x1) + b0 * (cy - y1), a1 * (cx - x2) + b1 * (cy - y2), a2 * (cx - x0) + b2 * (cy - y0))


@shader_function
def span_reciprocals(step0, step1, step2):
    """1 / step_k for each edge's step (0 for a step of 0, which edge_span does not divide
    by): worked out once per triangle, so that a row's span costs multiplications."""
    return (1.0 / step0 if step0 != 0 else 0.0, 1.0 / step1 if step1 != 0 else 0.0,
            1.0 / step2 if step2 != 0 else 0.0)


@shader_function
def edge_span(e, step, inv, lo, hi):
    """Narrow [lo, hi) to the columns dx where the edge function e + step * dx can be
    >= 0, ``inv`` being 1 / step (one column of slack each side, so float rounding never
    cuts a pixel off)."""
    if step > 0:
        lo = max(lo, int(max(np.floor(-e * inv), -1.0)) - 1)
    elif step < 0:
        hi = min(hi, int(min(np.floor(-e * inv), float(hi))) + 2)
    elif e < 0:
        hi = lo  # parallel to the row and outside: nothing
    return lo, hi


@shader_function
def row_span(e0, e1, e2, step0, step1, step2, invs, n):
    """The part [lo, hi) of a row of n pixels where all three edge functions (stepping
    by step_k per pixel; ``invs`` their span_reciprocals) can be >= 0: long rows of big
    triangles skip the pixels outside.  Short rows are taken whole (the work would cost
    more than it saves)."""
    if n < SPAN_MIN:
        return 0, n
    lo, hi = edge_span(e0, step0, invs[0], np.int64(0), n)  # not a literal 0: edge_span compiled once
    lo, hi = edge_span(e1, step1, invs[1], lo, hi)
    lo, hi = edge_span(e2, step2, invs[2], lo, hi)
    hi = min(max(hi, 0), n)
    return min(max(lo, 0), hi), hi  # 0 <= lo <= hi <= n, empty when outside


@shader_function
def whole_steps(x_lo, x_hi, width, step):
    """The columns [x0, x0 + n) that pass 1's pixel loop takes for the span [x_lo, x_hi)
    of a row ``width`` pixels wide: the span rounded up to whole SIMD steps of ``step``
    pixels, moved left where it would leave the row.  The extra pixels cost little to
    test (the edge functions are exact there too) and spare the loop its scalar remainder."""
    if step == 1:  # ROW_STEP is a constant: compiled as one branch or the other
        return x_lo, x_hi - x_lo
    n = min((x_hi - x_lo + step - 1) // step * step, width)
    return min(x_lo, width - n), n


# Pass 1 walks a triangle's rows in one of three ways, by its size (rasterize_depth):
NARROW = 6  # boxes at most this many pixels wide: walk_narrow
# walk_edges32 takes a triangle whose edge functions stay below this in its box
EDGE32_LIMIT = 1 << 30
# and runs its rows in whole steps of this many pixels: 8, the int32 and float32 lanes of
# AVX2 (1 where a loop's last step runs masked, as ROW_STEP)
ROW_STEP32 = 1 if TARGET.masked_tails else 8

# the row walkers are inlined into rasterize_depth by LLVM; noalias: their planes are
# separate arrays
WALKER_OPTIONS = dict(cache=True, forceinline=True, nogil=True, error_model="numpy")


@njit_noalias(cache=True, nogil=True, error_model="numpy")
def rasterize_depth(tris, bins, fb, first_tag, share, overdraw=None):
    """Pass 1: coverage (edge functions, fill rule) and the depth test of the draw's set-up
    triangles (binned in ``bins``) in a thread's share of the bands; with ``overdraw``, counts
    the passes.  Each triangle's rows are walked by the walker for its size:

    * walk_narrow, boxes of at most NARROW columns: the edge functions in float64;
    * walk_edges32, where the edge functions fit in int32 across the box (most triangles
      of a mesh): in int32, so 8 pixels a step with AVX2;
    * walk_spans, the big ones: each row's span worked out exactly, then the depth test
      alone over it.

    They find the same pixels and the same depths: z along a row from the box's left
    column, in float64, rounded to float32 once."""
    bbox, starts, lists = tris.bbox, bins.starts, bins.lists
    height = fb.depth.shape[0]
    n_bands, band_rows = band_layout(height)
    won = 0
    for pos in range(share[0], min(share[1], n_bands)):
        band = band_at(pos, n_bands)
        y_lo, y_end = band_rows_of(band, band_rows, height)
        for j in range(starts[band], starts[band + 1]):  # this band's triangles, in order
            t = int(lists[j])
            py0 = max(bbox[t, 1], y_lo)
            py1 = min(bbox[t, 3], y_end - 1)
            if py0 > py1:
                continue
            box, edges, steps, rises, plane = walk_setup(tris, t, py0, py1)
            tag = np.uint32(first_tag + t)
            if box[1] - box[0] < NARROW:
                won += walk_narrow(fb, overdraw, tag, box, edges, steps, rises, plane)
            elif fits_int32(edges, steps, rises, box):
                won += walk_edges32(fb, overdraw, tag, box, edges, steps, rises, plane)
            else:
                won += walk_spans(fb, overdraw, tag, box, edges, steps, rises, plane)
    return won


@shader_function
def walk_setup(tris, t, py0, py1):
    """What a row walker takes for triangle t's rows py0..py1: its box (px0, px1, py0,
    py1); its three edge functions at the centre of pixel (px0, py0), the fill rule's
    bias added (inside when all three are >= 0), and what one pixel right (steps) and one
    row up (rises) adds to them; and the plane of the depth,
    z = z2 + (e0 - bias0) c0 + (e1 - bias1) c1, as (z2, c0, c1, bias0, bias1)."""
    vid = tris.vid
    px0, px1 = tris.bbox[t, 0], tris.bbox[t, 2]
    a0, b0, a1, b1, a2, b2, e0, e1, e2 = edge_functions(tris.win_xy, vid, t, px0, py0)
    inv_area = 1.0 / (e0 + e1 + e2)
    bias0, bias1, bias2 = top_left_bias(b0, -a0), top_left_bias(b1, -a1), top_left_bias(b2, -a2)  # dy is -a
    z0, z1, z2 = tris.win_z[vid[t, 0]], tris.win_z[vid[t, 1]], tris.win_z[vid[t, 2]]
    return ((px0, px1, py0, py1), (e0 + bias0, e1 + bias1, e2 + bias2),
            (a0 * SUBPIXEL, a1 * SUBPIXEL, a2 * SUBPIXEL), (b0 * SUBPIXEL, b1 * SUBPIXEL, b2 * SUBPIXEL),
            (z2, (z0 - z2) * inv_area, (z1 - z2) * inv_area, float(bias0), float(bias1)))


@shader_function
def fits_int32(edges, steps, rises, box):
    """Whether every edge function stays below EDGE32_LIMIT in magnitude wherever
    walk_edges32 takes it: the box, and the ROW_STEP32 columns either side its whole
    steps may run over (linear: the largest is at a corner)."""
    px0, px1, py0, py1 = box
    nx, ny = px1 - px0 + 1 + 2 * ROW_STEP32, py1 - py0
    most = 0
    for k in range(3):
        most = max(most, abs(edges[k]) + abs(steps[k]) * nx + abs(rises[k]) * ny)
    return most < EDGE32_LIMIT


@njit_noalias(**WALKER_OPTIONS)
def walk_narrow(fb, overdraw, tag, box, edges, steps, rises, plane):
    """Pass 1 over the rows py0..py1 of a triangle at most NARROW pixels wide, each row
    whole: the edge functions in float64, exact (integers below 2**53, see
    conventions.GUARD_BAND), 4 pixels a step with AVX2 (on rows this short, 8 were slower:
    docs/performance.md), in whole steps (whole_steps).  Returns the pixels won."""
    depth, ids = fb.depth, fb.ids
    width = depth.shape[1]
    px0, px1, py0, py1 = box
    e0, e1, e2 = edges
    fs0, fs1, fs2 = float(steps[0]), float(steps[1]), float(steps[2])
    z2, c0, c1, bias0, bias1 = plane
    zs = fs0 * c0 + fs1 * c1  # z along a row: zr + zs * dx
    x0, n = whole_steps(px0, px1 + 1, width, ROW_STEP)
    start = float(x0 - px0)  # the loop's first pixel, from the box's left
    won = 0  # int64: the loop's widest type, which sets its steps at 4 lanes with AVX2
    for py in range(py0, py1 + 1):
        drow, irow = depth[py], ids[py]
        f0, f1, f2 = float(e0), float(e1), float(e2)
        zr = z2 + float(e0 - bias0) * c0 + float(e1 - bias1) * c1  # at the box's left; no bias in l0, l1
        for i in range(np.int32(n)):  # int32: to float64 in one SIMD instruction
            dx = start + float(i)  # an exact integer
            x = np.uint64(x0) + np.uint64(i)  # unsigned: no negative-index fix-up
            zf = np.float32(zr + zs * dx)
            # inside, and GL_LESS; & rather than "and": the depth is read for every
            # pixel, a plain SIMD load rather than a masked one
            if (f0 + fs0 * dx >= 0.0) & (f1 + fs1 * dx >= 0.0) & (f2 + fs2 * dx >= 0.0) & (zf < drow[x]):
                drow[x] = zf
                irow[x] = tag
                won += 1
                if overdraw is not None:  # the overdraw view's count (views.py);
                    overdraw[py, x] += 1  # for None, compiled out
        e0, e1, e2 = e0 + rises[0], e1 + rises[1], e2 + rises[2]
    return won


@njit_noalias(**WALKER_OPTIONS)
def walk_edges32(fb, overdraw, tag, box, edges, steps, rises, plane):
    """Pass 1 over the rows py0..py1 of a triangle whose edge functions fit in int32
    (fits_int32): each row trimmed to the triangle's span (row_span) and run in whole
    steps (whole_steps), the edge functions stepped in int32 (add32), so that every value
    the loop loads or stores is 32 bits: 8 pixels a step with AVX2, 16 with AVX-512 (the
    depth's float64 arithmetic in two halves).  Returns the pixels won."""
    depth, ids = fb.depth, fb.ids
    width = depth.shape[1]
    px0, px1, py0, py1 = box
    e0, e1, e2 = edges
    step0, step1, step2 = steps
    s0, s1, s2 = np.int32(step0), np.int32(step1), np.int32(step2)
    z2, c0, c1, bias0, bias1 = plane
    zs = step0 * c0 + step1 * c1
    invs = span_reciprocals(float(step0), float(step1), float(step2))
    won = 0
    for py in range(py0, py1 + 1):
        lo, hi = row_span(e0, e1, e2, step0, step1, step2, invs, px1 - px0 + 1)
        x0, n = whole_steps(px0 + lo, px0 + hi, width, ROW_STEP32)
        drow, irow = depth[py], ids[py]
        dx = x0 - px0  # the loop's first pixel, from the box's left
        r0, r1, r2 = np.int32(e0 + step0 * dx), np.int32(e1 + step1 * dx), np.int32(e2 + step2 * dx)
        zr = z2 + float(e0 - bias0) * c0 + float(e1 - bias1) * c1  # at the box's left
        fdx = float(dx)
        row_won = np.uint32(0)  # not numba's int64: the loop's widest type sets its steps' width
        for i in range(np.int32(n)):
            x = np.uint64(x0) + np.uint64(i)
            zf = np.float32(zr + zs * (fdx + float(np.int32(i))))  # dx from the box's left, exact
            inside = np.int32(r0 | r1 | r2) >= 0  # all three >= 0: no sign bit in any
            r0, r1, r2 = add32(r0, s0), add32(r1, s1), add32(r2, s2)
            if inside & (zf < drow[x]):
                drow[x] = zf
                irow[x] = tag
                row_won = np.uint32(row_won + np.uint32(1))
                if overdraw is not None:
                    overdraw[py, x] += 1
        won += row_won
        e0, e1, e2 = e0 + rises[0], e1 + rises[1], e2 + rises[2]
    return won


@njit_noalias(**WALKER_OPTIONS)
def walk_spans(fb, overdraw, tag, box, edges, steps, rises, plane):
    """Pass 1 over the rows py0..py1 of any triangle, for the big ones: each row's span
    exactly (edge_interval: three integer divisions), then the depth test alone over it,
    8 pixels a step with AVX2.  Returns the pixels won."""
    depth, ids = fb.depth, fb.ids
    px0, px1, py0, py1 = box
    e0, e1, e2 = edges
    step0, step1, step2 = steps
    z2, c0, c1, bias0, bias1 = plane
    zs = step0 * c0 + step1 * c1
    n = min(px1, depth.shape[1] - 1) - px0 + 1  # the box is in the framebuffer (setup): in any case, so is x
    won = 0
    for py in range(py0, py1 + 1):
        lo, hi = edge_interval(e0, step0, np.int64(0), n)
        lo, hi = edge_interval(e1, step1, lo, hi)
        lo, hi = edge_interval(e2, step2, lo, hi)
        drow, irow = depth[py], ids[py]
        zr = z2 + float(e0 - bias0) * c0 + float(e1 - bias1) * c1  # at the box's left
        flo = float(lo)
        row_won = np.uint32(0)
        for i in range(np.int32(max(hi - lo, 0))):
            x = np.uint64(px0 + lo) + np.uint64(i)
            zf = np.float32(zr + zs * (flo + float(np.int32(i))))
            if zf < drow[x]:
                drow[x] = zf
                irow[x] = tag
                row_won = np.uint32(row_won + np.uint32(1))
                if overdraw is not None:
                    overdraw[py, x] += 1
        won += row_won
        e0, e1, e2 = e0 + rises[0], e1 + rises[1], e2 + rises[2]
    return won


@shader_function
def edge_interval(e, step, lo, hi):
    """Narrow [lo, hi) to the columns dx where the edge function e + step * dx is >= 0,
    exactly: the first such column is ceil(-e / step) (step > 0), the last floor(e / -step)
    (step < 0), divisions of integers known to be >= 0."""
    if step > 0:
        if e < 0:
            lo = max(lo, np.int64((np.uint64(-e) + np.uint64(step - 1)) // np.uint64(step)))
    elif step < 0:
        if e >= 0:
            hi = min(hi, np.int64(np.uint64(e) // np.uint64(-step)) + 1)
        else:
            hi = lo
    elif e < 0:
        hi = lo  # parallel to the row and outside: nothing
    return lo, hi


BATCH = 256  # fragments gathered before the shader runs over them (kernel_template.draw_triangles)
# pass 2 interpolates a triangle's queued fragments in whole steps of this many
# (whole_fragments): 8 where a loop's remainder runs scalar (AVX2: 8 float32 lanes), 1
# (the fragments as they are) where it runs masked (AVX-512)
FRAGMENT_STEP = 1 if TARGET.masked_tails else 8


class Fragments(NamedTuple):
    """The fragments of pass 2 waiting for the fragment shader, column i each (room of
    them: a batch and a row, so a row always fits after a flush, and FRAGMENT_STEP more
    that queue_rows leaves free, for whole_fragments)."""
    at_x: np.ndarray        # int32 (room,): the pixel's column (32 bits: a lane of a float32 loop)
    at_y: np.ndarray        # int32 (room,): and its row
    weights: np.ndarray     # float32 (3, room): perspective-correct barycentrics
    duvs: np.ndarray        # float32 (4, room): du/dx, dv/dx, du/dy, dv/dy (mipmaps only)
    frag: np.ndarray        # float32 (V, room): the interpolated varyings
    out: np.ndarray         # uint32 (room,): the RGBA8 colours shade_batch returns


@njit(cache=True, inline="always")
def fragment_queue(n_varyings, room):
    room += FRAGMENT_STEP
    return Fragments(np.empty(room, dtype=np.int32), np.empty(room, dtype=np.int32),
                     np.empty((3, room), dtype=np.float32), np.zeros((4, room), dtype=np.float32),
                     np.empty((n_varyings, room), dtype=np.float32), np.empty(room, dtype=np.uint32))


# inlined by numba, not LLVM: as a forceinline call it slowed the shading pass down
@njit(cache=True, inline="always")
def queue_rows(tris, t, py, py1, tag, ids, q, queued):
    """Queue the pixels of triangle t's rows py..py1 whose tag is ``tag`` (they won pass 1),
    until the queue has no room for the next row.  Returns (the next row, queued).  Rows
    of SPAN_MIN pixels or more are trimmed to the triangle's span (row_span) first."""
    px0, px1 = tris.bbox[t, 0], tris.bbox[t, 2]
    n = px1 - px0 + 1
    wide = n >= SPAN_MIN
    a0, b0, a1, b1, a2, b2, row0, row1, row2 = edge_functions(tris.win_xy, tris.vid, t, px0, py) if wide \
        else (0, 0, 0, 0, 0, 0, 0, 0, 0)
    row0 += top_left_bias(b0, -a0)  # as in pass 1: inside when all three are >= 0
    row1 += top_left_bias(b1, -a1)
    row2 += top_left_bias(b2, -a2)
    room = q.at_x.shape[0] - FRAGMENT_STEP
    step0, step1, step2 = a0 * SUBPIXEL, a1 * SUBPIXEL, a2 * SUBPIXEL
    invs = span_reciprocals(float(step0), float(step1), float(step2))
    while py <= py1 and queued + n <= room:
        lo, hi = row_span(row0, row1, row2, step0, step1, step2, invs, n) if wide else (0, n)
        row0 += b0 * SUBPIXEL
        row1 += b1 * SUBPIXEL
        row2 += b2 * SUBPIXEL
        queued = queue_pixels(ids[py], px0 + lo, px0 + hi, tag, py, q.at_x, q.at_y, queued)
        py += 1
    return py, queued


@njit(cache=True, forceinline=True)
def queue_pixels(ids_row, x0, x1, tag, py, at_x, at_y, queued):
    """Append the pixels x0..x1 - 1 of row py whose tag is ``tag`` to the queue: with
    AVX-512 or AVX2, a vector of columns a step (jit.pack_tagged); otherwise one at a
    time without a branch (every pixel is written, the count moves on for the ones that
    match), the count unsigned (a signed index costs a negative-index fix-up per store)."""
    if PACK_LANES:  # a constant: compiled as one loop or the other
        q = np.int64(queued)
        x1 = min(x1, x0 + at_x.shape[0] - q - PACK_ROOM)  # never past the queue (queue_rows leaves room: a no-op)
        for x in range(x0, x1, PACK_LANES):
            q += pack_tagged(ids_row, x, x1 - x, tag, x, py, at_x, at_y, q)
        return q
    q = np.uint64(queued)
    row = ids_row[x0:x1]  # indexed from 0
    for dx in range(row.shape[0]):
        at_x[q] = x0 + dx
        at_y[q] = py
        q += np.uint64(row[dx] == tag)
    return np.int64(q)


@shader_function
def whole_fragments(lo, hi):
    """Where the interpolation of queued fragments lo..hi stops: at hi rounded up to a
    whole number of FRAGMENT_STEP steps from lo, so that its loops need no scalar
    remainder.  The fragments past hi are stale or unwritten entries of the queue: worked
    on and never used."""
    return lo + (hi - lo + FRAGMENT_STEP - 1) // FRAGMENT_STEP * FRAGMENT_STEP


@shader_function
def perspective_planes(tris, t):
    """The planes of q_k = l_k / w_k, vertex k's screen-space barycentric over its clip w,
    across triangle t: q_k = c_k + x_k dx + y_k dy at dx pixels right and dy up from the
    centre of its bounding box's bottom-left pixel, as ((c0, x0, y0), (c1, ..), (c2, ..)).
    Worked out in float64 from the exact edge functions, once per triangle."""
    vid, win_iw = tris.vid, tris.win_iw
    a0, b0, a1, b1, a2, b2, e0, e1, e2 = edge_functions(tris.win_xy, vid, t, tris.bbox[t, 0], tris.bbox[t, 1])
    inv_area = 1.0 / (e0 + e1 + e2)
    s0, s1, s2 = win_iw[vid[t, 0]] * inv_area, win_iw[vid[t, 1]] * inv_area, win_iw[vid[t, 2]] * inv_area
    return ((e0 * s0, a0 * SUBPIXEL * s0, b0 * SUBPIXEL * s0), (e1 * s1, a1 * SUBPIXEL * s1, b1 * SUBPIXEL * s1),
            (e2 * s2, a2 * SUBPIXEL * s2, b2 * SUBPIXEL * s2))


@shader_function
def plane32(plane):
    """A plane's three coefficients as float32, what the fragment loops take."""
    return np.float32(plane[0]), np.float32(plane[1]), np.float32(plane[2])


@shader_function
def uv_planes(planes, varyings, i0, i1, i2):
    """The planes of U = sum q_k (u_k - u_0), V likewise, and S = sum q_k (1 / w) from
    the perspective planes: u - u_0 = U / S.  Relative to vertex 0's (u, v), so that the
    derivatives below lose nothing to a large offset of the coordinates (a tiled texture)."""
    du1, du2 = float(varyings[i1, 0]) - float(varyings[i0, 0]), float(varyings[i2, 0]) - float(varyings[i0, 0])
    dv1, dv2 = float(varyings[i1, 1]) - float(varyings[i0, 1]), float(varyings[i2, 1]) - float(varyings[i0, 1])
    p0, p1, p2 = planes
    pu = (p1[0] * du1 + p2[0] * du2, p1[1] * du1 + p2[1] * du2, p1[2] * du1 + p2[2] * du2)
    pv = (p1[0] * dv1 + p2[0] * dv2, p1[1] * dv1 + p2[1] * dv2, p1[2] * dv1 + p2[2] * dv2)
    ps = (p0[0] + p1[0] + p2[0], p0[1] + p1[1] + p2[1], p0[2] + p1[2] + p2[2])
    return plane32(pu), plane32(pv), plane32(ps)


ONE = np.float32(1.0)


# "contract": multiply-adds fused (jit.py)
@njit_noalias(cache=True, forceinline=True, error_model="numpy", fastmath={"contract"})
def interpolate_fragments(tris, t, lo, hi, q, mipmapped):
    """Perspective-correct weights (and uv derivatives, for a mipmapped texture) of queued
    fragments lo..hi, all of triangle t (interpolate_varyings then applies the weights to
    the varyings): loops over the fragments with no branch and no float64, which LLVM
    runs 16 at a time with AVX-512, 8 with AVX2.  The planes are float32 from the box's
    corner (perspective_planes), so their terms stay about the size of the weights.
    noalias: its arrays never overlap; the loop counters are unsigned, so no index can be
    negative."""
    lo, hi = np.uint64(lo), np.uint64(hi)
    at_x, at_y, weights, duvs = q.at_x, q.at_y, q.weights, q.duvs
    px0, py0 = tris.bbox[t, 0], tris.bbox[t, 1]
    planes = perspective_planes(tris, t)
    (c0, x0, y0), (c1, x1, y1), (c2, x2, y2) = plane32(planes[0]), plane32(planes[1]), plane32(planes[2])
    for i in range(lo, hi):
        dx, dy = np.float32(np.int32(at_x[i] - px0)), np.float32(np.int32(at_y[i] - py0))  # exact
        q0 = c0 + x0 * dx + y0 * dy  # perspective correction: weights by 1/w, renormalised
        q1 = c1 + x1 * dx + y1 * dy
        q2 = c2 + x2 * dx + y2 * dy
        s = ONE / (q0 + q1 + q2)
        weights[0, i] = q0 * s
        weights[1, i] = q1 * s
        weights[2, i] = q2 * s
    if mipmapped:  # a constant once LLVM inlines this into the draw's kernel
        (uc, ux, uy), (vc, vx, vy), (sc, sx, sy) = uv_planes(planes, tris.varyings, tris.vid[t, 0],
                                                             tris.vid[t, 1], tris.vid[t, 2])
        # uv derivatives across the 2x2 quad each pixel belongs to, as a GPU takes them
        # (the quad's other pixels need not be covered): from its bottom-left pixel a,
        # u_b - u_a = (U_a + U_x) / (S_a + S_x) - U_a / S_a = (U_x S_a - U_a S_x) / (S_a S_b)
        for i in range(lo, hi):
            qx = np.float32(np.int32((at_x[i] & ~1) - px0))
            qy = np.float32(np.int32((at_y[i] & ~1) - py0))
            ua = uc + ux * qx + uy * qy
            va = vc + vx * qx + vy * qy
            sa = sc + sx * qx + sy * qy
            rx = ONE / (sa * (sa + sx))
            ry = ONE / (sa * (sa + sy))
            duvs[0, i] = (ux * sa - ua * sx) * rx
            duvs[1, i] = (vx * sa - va * sx) * rx
            duvs[2, i] = (uy * sa - ua * sy) * ry
            duvs[3, i] = (vy * sa - va * sy) * ry


@njit(cache=True, nogil=True)
def write_colours(out, at_y, at_x, n, rgba):
    """The shaded batch back into the framebuffer: fragment i to pixel (at_x[i], at_y[i]),
    one RGBA8 word each.  The pixels are in the framebuffer (queue_pixels listed them), so
    their indices go in unsigned: no negative-index fix-up per store."""
    for i in range(n):
        rgba[np.uint64(at_y[i]), np.uint64(at_x[i])] = out[i]
