"""Stage 4, rasterization: which pixel centres each triangle covers, at what depth, with
which perspective-correct varyings; then the depth test, the fragment shader, and the
writes to the framebuffer.

It runs in two passes over each draw's triangles, so that no hidden fragment is shaded:

1. ``rasterize_depth`` (visibility): coverage and the depth test only.  A pixel that a
   fragment wins keeps its depth and the *tag* of the triangle that drew it
   (``draw_token << 32 | triangle``) in the framebuffer's ``ids`` buffer.
2. ``draw_triangles`` (shading): walks the same triangles again, skipping those that own
   no pixel (``mark_owners`` runs between the passes), lists the pixels whose tag is the
   triangle's own (``queue_pixels``), interpolates their varyings (the weights in
   ``interpolate_fragments``, then ``interpolate_varyings``) and, 256 fragments at a time,
   runs the fragment shader over them (``shade_batch``) and writes the colours
   (``write_colours``): once per visible pixel.

The loops over pixels and fragments are written so that LLVM compiles them to SIMD code
(4-8 pixels per instruction): no branch it cannot turn into a select, counters from 0 or
unsigned (numba checks signed indices for negative values), and the functions compiled
with ``njit_noalias`` where their arrays never overlap (see jit.py).  Rows of 16 pixels or
more are first trimmed to the triangle's span (``row_span``).

The pipeline runs pass 1 for every draw of a frame before any pass 2 (``Pipeline.queue``
+ ``resolve``), or both back to back for a lone draw (``Pipeline.draw``).  With GL_LESS a
later fragment replaces an earlier one only when strictly nearer, so "the fragment that
wins the depth test last" is exactly the colour GL's forward rendering leaves: the image
is the same, the fragment shader runs once per pixel instead of once per layer.

in   kept, vid, bbox                 from the setup stage (triangles counter-clockwise)
     win_xy, win_z, win_iw           per vertex, from the setup stage
     varyings  float32 (cap, V)      per-vertex varyings (vertex and clip stages)
     u, tex                          uniforms and the draw's texture, for the shader
out  rgba      uint32 (H, W)         RGBA8; row 0 is the bottom row (GL window coordinates)
     depth     float32 (H, W), ids int64 (H, W)
     returns the number of fragments that won the depth test (pass 1) or were shaded (2)

For an edge from a to b, the edge function of a point p is

    E(p) = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)

computed exactly in int64 on the 1/256-pixel grid.  E > 0 on the inside of a
counter-clockwise triangle; a pixel centre with E == 0 is inside only on a bottom or left
edge (conventions.is_top_left), so shared edges are drawn exactly once.  The three edge
functions, divided by twice the area, are the screen-space barycentrics l0, l1, l2:

    depth     z = l0 z0 + l1 z1 + l2 z2                  (linear in screen space, as GL)
    varying   a = sum(l_k a_k / w_k) / sum(l_k / w_k)    (perspective-correct)

The rows are split into BANDS bands, interleaved between threads; each band keeps the
triangles' submission order, so the result never depends on the thread count.

Testing depth before shading is legal because the shaders neither discard nor write
depth.  ``fragment_shader`` is bound per program by :mod:`softxenon.raster.program`.
"""

import numpy as np

from softxenon.raster.conventions import FILTER_MIPMAP, HALF_PIXEL, SUBPIXEL
from softxenon.raster.framebuffer import clear_buffers, convert_to_image, rgba8
from softxenon.raster.jit import njit, njit_noalias, shader_function
from softxenon.raster.texture import filter_of

BANDS = 32  # row bands, shared out between threads (pipeline.py)
SPAN_MIN = 16  # rows at least this long are trimmed to the triangle's span (row_span)

fragment_shader = None  # bound to the program's fragment shader by program.link()
varyings_of = None      # bound by program.link(): (frag[0, i], ..., frag[V - 1, i])
interpolate_varyings = None  # bound by program.link(): frag[k, i] from the weights, k < V


# The small helpers are inlined by LLVM (jit.shader_function), compiled once each, not by
# numba (inline="always"), which typed them again inside every variant of every kernel
# that calls them: half of draw_triangles' compile time, seven variants a cold start.
@shader_function
def top_left_bias(dx, dy):
    """0 for a bottom or left edge (a centre on it is inside), -1 otherwise (see conventions)."""
    if dy < 0 or (dy == 0 and dx > 0):
        return 0
    return -1


@shader_function
def perspective_uv(l0, l1, l2, iw0, iw1, iw2, varyings, i0, i1, i2):
    """Perspective-correct (u, v) = varyings 0 and 1 at barycentrics l0, l1, l2."""
    q0 = l0 * iw0
    q1 = l1 * iw1
    q2 = l2 * iw2
    r = 1.0 / (q0 + q1 + q2)
    u = (q0 * varyings[i0, 0] + q1 * varyings[i1, 0] + q2 * varyings[i2, 0]) * r
    v = (q0 * varyings[i0, 1] + q1 * varyings[i1, 1] + q2 * varyings[i2, 1]) * r
    return u, v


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
def edge_span(e, step, lo, hi):
    """Narrow [lo, hi) to the columns dx where the edge function e + step * dx can be
    >= 0 (one column of slack each side, so float rounding never cuts a pixel off)."""
    if step > 0:
        lo = max(lo, int(max(np.floor(-e / step), -1.0)) - 1)
    elif step < 0:
        hi = min(hi, int(min(np.floor(e / -step), float(hi))) + 2)
    elif e < 0:
        hi = lo  # parallel to the row and outside: nothing
    return lo, hi


@shader_function
def row_span(e0, e1, e2, step0, step1, step2, n):
    """The part [lo, hi) of a row of n pixels where all three edge functions (stepping
    by step_k per pixel) can be >= 0: long rows of big triangles skip the pixels outside.
    Short rows are taken whole (the divisions would cost more than they save)."""
    if n < SPAN_MIN:
        return 0, n
    lo, hi = edge_span(e0, step0, np.int64(0), n)  # not a literal 0: edge_span compiled once
    lo, hi = edge_span(e1, step1, lo, hi)
    lo, hi = edge_span(e2, step2, lo, hi)
    hi = min(max(hi, 0), n)
    return min(max(lo, 0), hi), hi  # 0 <= lo <= hi <= n, empty when outside


@shader_function
def band_layout(height):
    """(number of row bands, rows per band) for a framebuffer ``height`` rows high (at
    least one band of one row: a zero-height framebuffer has one empty band)."""
    n_bands = max(min(BANDS, height), 1)
    return n_bands, max((height + n_bands - 1) // n_bands, 1)


@shader_function
def band_rows_of(band, band_rows, height):
    """The rows [y0, y1) of one band (band_layout)."""
    return band * band_rows, min(band * band_rows + band_rows, height)


@njit(cache=True, nogil=True)
def bin_triangles(kept, bbox, height, starts, lists, extent):
    """Sort triangles into the row bands their boxes touch, keeping submission order (a
    counting sort): band b's triangles are lists[starts[b]:starts[b + 1]], so a band's
    raster loop visits only its own.  Returns the number of entries needed; when that is
    more than ``lists`` holds, nothing is written to it and the caller grows it.  Also
    ``extent`` = (x0, y0, x1, y1), the box around all the boxes (mark_owners looks no
    further)."""
    n_bands, band_rows = band_layout(height)
    for b in range(n_bands + 1):
        starts[b] = 0
    extent[0], extent[1], extent[2], extent[3] = 2**31 - 1, 2**31 - 1, -1, -1
    for t in range(kept):
        for b in range(bbox[t, 1] // band_rows, bbox[t, 3] // band_rows + 1):
            starts[b + 1] += 1
        extent[0] = min(extent[0], bbox[t, 0])
        extent[1] = min(extent[1], bbox[t, 1])
        extent[2] = max(extent[2], bbox[t, 2])
        extent[3] = max(extent[3], bbox[t, 3])
    for b in range(n_bands):
        starts[b + 1] += starts[b]
    total = starts[n_bands]
    if total > lists.shape[0]:
        return total
    fill = starts[:n_bands].copy()
    for t in range(kept):
        for b in range(bbox[t, 1] // band_rows, bbox[t, 3] // band_rows + 1):
            lists[fill[b]] = t
            fill[b] += 1
    return total


@njit_noalias(cache=True, nogil=True, error_model="numpy")
def rasterize_depth(kept, starts, lists, vid, win_xy, win_z, bbox, depth, ids, token, first_band, band_step):
    """Pass 1: coverage (edge functions, fill rule) and the depth test, for bands
    first_band, first_band + band_step, ... of the framebuffer's rows.  The loop over a
    row's pixels has no branch LLVM cannot turn into a mask: it runs 8 pixels at a time."""
    height = depth.shape[0]
    n_bands, band_rows = band_layout(height)
    base = token << 32
    won = 0
    for band in range(first_band, n_bands, band_step):
        y_lo, y_end = band_rows_of(band, band_rows, height)
        y_hi = y_end - 1
        for j in range(starts[band], starts[band + 1]):  # this band's triangles, in order
            t = int(lists[j])  # int64: it goes into a 64-bit tag
            py0 = max(bbox[t, 1], y_lo)
            py1 = min(bbox[t, 3], y_hi)
            if py0 > py1:
                continue
            px0, px1 = bbox[t, 0], bbox[t, 2]
            a0, b0, a1, b1, a2, b2, row0, row1, row2 = edge_functions(win_xy, vid, t, px0, py0)
            inv_area = 1.0 / (row0 + row1 + row2)
            bias0 = top_left_bias(b0, -a0)  # an edge's dy is -a
            bias1 = top_left_bias(b1, -a1)
            bias2 = top_left_bias(b2, -a2)
            row0 += bias0  # the fill rule folded in: inside when all three are >= 0
            row1 += bias1
            row2 += bias2
            z0, z1, z2 = win_z[vid[t, 0]], win_z[vid[t, 1]], win_z[vid[t, 2]]
            tag = base | t
            step0, step1, step2 = a0 * SUBPIXEL, a1 * SUBPIXEL, a2 * SUBPIXEL
            # the pixel loop takes the edge functions in float64: still exact (integers
            # below 2**53, see conventions.GUARD_BAND), and a float multiply is one
            # instruction where an int64 one is three
            fs0, fs1, fs2 = float(step0), float(step1), float(step2)
            # z = l0 z0 + l1 z1 + l2 z2 is linear in x: along a row it is zr + zs * dx
            c0, c1 = (z0 - z2) * inv_area, (z1 - z2) * inv_area
            zs = fs0 * c0 + fs1 * c1
            for py in range(py0, py1 + 1):
                lo, hi = row_span(row0, row1, row2, step0, step1, step2, px1 - px0 + 1)
                drow = depth[py, px0 + lo:px0 + hi]  # views from the span's start: indexed
                irow = ids[py, px0 + lo:px0 + hi]    # from 0, no negative-index case to check
                f0 = float(row0) + fs0 * lo
                f1 = float(row1) + fs1 * lo
                f2 = float(row2) + fs2 * lo
                zr = z2 + (f0 - bias0) * c0 + (f1 - bias1) * c1  # the bias is not in l0, l1
                for dx in range(hi - lo):
                    e0 = f0 + fs0 * dx
                    e1 = f1 + fs1 * dx
                    e2 = f2 + fs2 * dx
                    if (e0 >= 0.0) & (e1 >= 0.0) & (e2 >= 0.0):  # inside
                        zf = np.float32(zr + zs * dx)
                        if zf < drow[dx]:  # GL_LESS
                            drow[dx] = zf
                            irow[dx] = tag
                            won += 1
                row0 += b0 * SUBPIXEL
                row1 += b1 * SUBPIXEL
                row2 += b2 * SUBPIXEL
    return won


@njit(cache=True, nogil=True)
def clear_bands(rgba, depth, packed, d, first_band, band_step):
    """glClear of bands first_band, first_band + band_step, ...: a thread clears its own
    bands just before pass 1 draws into them (Pipeline.clear)."""
    height = rgba.shape[0]
    n_bands, band_rows = band_layout(height)
    for band in range(first_band, n_bands, band_step):
        y0, y1 = band_rows_of(band, band_rows, height)
        clear_buffers(rgba[y0:y1], depth[y0:y1], packed, d)


@njit(cache=True, nogil=True)
def bands_to_image(rgba, image, first_band, band_step):
    """The read-back (framebuffer.convert_to_image) of bands first_band, first_band +
    band_step, ... into the top-down ``image``: band rows [y0, y1) are its rows [h - y1, h - y0)."""
    height = rgba.shape[0]
    n_bands, band_rows = band_layout(height)
    for band in range(first_band, n_bands, band_step):
        y0, y1 = band_rows_of(band, band_rows, height)
        convert_to_image(rgba[y0:y1], image[height - y1:height - y0])


@njit(cache=True, nogil=True)
def bands_to_rgba(rgba, out, first_band, band_step):
    """The read-back of bands first_band, first_band + band_step, ... as the framebuffer
    stores them: bottom-up RGBA8 words, the bytes glReadPixels(GL_RGBA, GL_UNSIGNED_BYTE)
    returns (a copy; the viewer uploads it to its window texture as it is)."""
    height = rgba.shape[0]
    n_bands, band_rows = band_layout(height)
    for band in range(first_band, n_bands, band_step):
        y0, y1 = band_rows_of(band, band_rows, height)
        # a loop, not out[y0:y1] = rgba[y0:y1]: numba's slice assignment brings its
        # shape-mismatch error message, string formatting that took 2 s to compile
        for y in range(y0, y1):
            src, dst = rgba[y], out[y]
            for x in range(src.shape[0]):
                dst[x] = src[x]


@njit(cache=True, nogil=True)
def mark_owners(ids, token0, offsets, owned, extent, first_band, band_step):
    """Between the passes: owned[offsets[k - token0] + t] = 1 for every triangle t of the
    draw with token k that owns a pixel in bands first_band, first_band + band_step, ...
    (tags of older frames have smaller tokens and are ignored).  Only the pixels inside
    ``extent`` = (x0, y0, x1, y1), the box around the frame's triangles, can hold one of
    this frame's tags: the rest is not read.  Clears ``owned`` first: the pipeline reuses
    it from frame to frame."""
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


BATCH = 256  # fragments gathered before the shader runs over them (rasterize -> shade_batch)


def shade_batch(frag, duvs, n, u, tex, out):
    """The fragment shader over n gathered fragments: fragment i's varyings are column i
    of ``frag`` (one row per varying), its uv derivatives column i of ``duvs``.  Written
    for SIMD: one straight loop from 0, columns read at unit stride, the results written
    to a buffer of its own; compiled with njit_noalias, LLVM then runs it 8 fragments at
    a time when the shader has no data-dependent branches (the built-in ones have none)."""
    for i in range(n):
        v = varyings_of(frag, i)  # a tuple of the program's varyings, made by program.link()
        duv = (duvs[0, i], duvs[1, i], duvs[2, i], duvs[3, i])
        r, g, b = fragment_shader(v, duv, u, tex)
        out[i] = rgba8(r, g, b)  # as the RGBA8 buffer stores it (framebuffer.py)


def draw_triangles(kept, starts, lists, vid, win_xy, win_iw, bbox, varyings, u, tex, rgba, ids, token,
                   owned, first_band, band_step):
    height, width = rgba.shape[0], rgba.shape[1]
    mipmapped = filter_of(tex) == FILTER_MIPMAP  # a constant: compiled once per filter
    # Pass 2, shading.  The framebuffer is cut into bands of rows; this call draws bands
    # first_band, first_band + band_step, ... (one thread each, see pipeline.py).  A band
    # walks its triangles (bin_triangles) in submission order and owns its rows' pixels:
    # no write races, and the image is the same whatever the number of threads.
    # Each triangle: the pixels it won in pass 1 are listed (queue_pixels), their
    # perspective-correct weights and uv derivatives worked out (interpolate_fragments)
    # and their varyings interpolated (interpolate_varyings), and they are queued; every
    # BATCH fragments, shade_batch runs the shader and write_colours puts the colours in
    # the framebuffer.
    n_bands, band_rows = band_layout(height)
    base = token << 32
    room = BATCH + width  # a row always fits after a flush
    frag = np.empty((varyings.shape[1], room), dtype=np.float32)  # the queued fragments' varyings
    duvs = np.zeros((4, room), dtype=np.float64)   # and uv derivatives (mipmaps only)
    at_x = np.empty(room, dtype=np.int64)          # and pixels
    at_y = np.empty(room, dtype=np.int64)
    # perspective-correct barycentrics, worked out in float64 and kept as float32: the
    # varyings (float32) are then interpolated 16 at a time (AVX-512), as a GPU does it
    weights = np.empty((3, room), dtype=np.float32)
    out = np.empty(room, dtype=np.uint32)          # the RGBA8 colours shade_batch returns
    # np.int64(0), not 0: numba first types a bare 0 as the literal 0, and compiles each
    # kernel the count goes to once more for that type (shade_batch: seconds of a cold start)
    queued = np.int64(0)
    shaded = 0
    for band in range(first_band, n_bands, band_step):
        y_lo, y_end = band_rows_of(band, band_rows, height)
        y_hi = y_end - 1
        for j in range(starts[band], starts[band + 1]):  # this band's triangles, in order
            t = int(lists[j])  # int64: it goes into a 64-bit tag
            py0 = max(bbox[t, 1], y_lo)
            py1 = min(bbox[t, 3], y_hi)
            if py0 > py1 or not owned[t]:  # owned: it won a pixel of these bands (mark_owners)
                continue
            px0, px1 = bbox[t, 0], bbox[t, 2]
            tag = base | t
            first = queued  # this triangle's fragments are at first..queued
            n = px1 - px0 + 1
            wide = n >= SPAN_MIN  # only then trim the rows to the triangle (row_span)
            a0, b0, a1, b1, a2, b2, row0, row1, row2 = edge_functions(win_xy, vid, t, px0, py0) if wide \
                else (0, 0, 0, 0, 0, 0, 0, 0, 0)
            row0 += top_left_bias(b0, -a0)  # as in pass 1: inside when all three are >= 0
            row1 += top_left_bias(b1, -a1)
            row2 += top_left_bias(b2, -a2)
            for py in range(py0, py1 + 1):
                lo, hi = row_span(row0, row1, row2, a0 * SUBPIXEL, a1 * SUBPIXEL, a2 * SUBPIXEL, n) if wide \
                    else (0, n)
                row0 += b0 * SUBPIXEL
                row1 += b1 * SUBPIXEL
                row2 += b2 * SUBPIXEL
                if queued + n > room:  # full: shade what is queued
                    interpolate_fragments(t, px0, py0, first, queued, vid, win_xy, win_iw, varyings,
                                          at_x, at_y, weights, duvs, mipmapped)
                    interpolate_varyings(weights, varyings, vid[t, 0], vid[t, 1], vid[t, 2], frag,
                                         np.uint64(first), np.uint64(queued))
                    shade_batch(frag, duvs, queued, u, tex, out)
                    write_colours(out, at_y, at_x, queued, rgba)
                    shaded += queued
                    queued = first = np.int64(0)
                queued = queue_pixels(ids[py, px0 + lo:px0 + hi], tag, px0 + lo, py, at_x, at_y, queued)
            interpolate_fragments(t, px0, py0, first, queued, vid, win_xy, win_iw, varyings,
                                  at_x, at_y, weights, duvs, mipmapped)
            interpolate_varyings(weights, varyings, vid[t, 0], vid[t, 1], vid[t, 2], frag,
                                 np.uint64(first), np.uint64(queued))
            if queued >= BATCH:
                shade_batch(frag, duvs, queued, u, tex, out)
                write_colours(out, at_y, at_x, queued, rgba)
                shaded += queued
                queued = np.int64(0)
    shade_batch(frag, duvs, queued, u, tex, out)
    write_colours(out, at_y, at_x, queued, rgba)
    return shaded + queued


@njit(cache=True, forceinline=True)
def queue_pixels(ids_row, tag, px0, py, at_x, at_y, queued):
    """Append the pixels of one row (from column px0) whose tag is ``tag`` to the queue;
    without a branch (every pixel is written, the count moves on for the ones that match).
    The count is unsigned: a signed index costs a negative-index fix-up per store."""
    q = np.uint64(queued)
    for dx in range(ids_row.shape[0]):
        at_x[q] = px0 + dx
        at_y[q] = py
        q += np.uint64(ids_row[dx] == tag)
    return np.int64(q)


# "contract": multiply-adds fused (jit.py); the edge values stay exact, their products
# being integers below 2**53
@njit_noalias(cache=True, forceinline=True, error_model="numpy", fastmath={"contract"})
def interpolate_fragments(t, px0, py0, lo, hi, vid, win_xy, win_iw, varyings, at_x, at_y, weights, duvs,
                          mipmapped):
    """Perspective-correct weights (and uv derivatives, for a mipmapped texture) of queued
    fragments lo..hi, all of triangle t (interpolate_varyings then applies the weights to
    the varyings): loops over the fragments with no branch, which LLVM runs 8 at a time.
    (px0, py0) is the pixel the edge functions are taken at.  noalias: its arrays never
    overlap; the loop counters are unsigned, so no index can be negative."""
    lo, hi = np.uint64(lo), np.uint64(hi)
    i0, i1, i2 = vid[t, 0], vid[t, 1], vid[t, 2]
    a0, b0, a1, b1, a2, b2, e00, e10, e20 = edge_functions(win_xy, vid, t, px0, py0)
    inv_area = 1.0 / (e00 + e10 + e20)
    iw0, iw1, iw2 = win_iw[i0], win_iw[i1], win_iw[i2]
    # The edge functions in float64: still exact (integers below 2**53, see
    # conventions.GUARD_BAND), and a float multiply is one instruction where a 64-bit
    # integer one is three.
    e00, e10 = float(e00), float(e10)
    sa0, sb0, sa1, sb1 = float(a0 * SUBPIXEL), float(b0 * SUBPIXEL), float(a1 * SUBPIXEL), float(b1 * SUBPIXEL)
    for i in range(lo, hi):
        dx, dy = float(at_x[i] - px0), float(at_y[i] - py0)
        l0 = (e00 + (sa0 * dx + sb0 * dy)) * inv_area  # the exact edge value, then scaled
        l1 = (e10 + (sa1 * dx + sb1 * dy)) * inv_area
        l2 = 1.0 - l0 - l1
        q0 = l0 * iw0  # perspective correction: weights by 1/w, renormalised
        q1 = l1 * iw1
        q2 = l2 * iw2
        s = 1.0 / (q0 + q1 + q2)
        weights[0, i] = q0 * s
        weights[1, i] = q1 * s
        weights[2, i] = q2 * s
    if mipmapped:
        # uv derivatives across the 2x2 quad each pixel belongs to, as a GPU takes them
        # (the quad's other pixels need not be covered)
        for i in range(lo, hi):
            px, py = at_x[i], at_y[i]
            qx = float((px & ~1) - px0)  # the quad's bottom-left pixel, from (px0, py0)
            qy = float((py & ~1) - py0)
            ea0 = e00 + (sa0 * qx + sb0 * qy)
            ea1 = e10 + (sa1 * qx + sb1 * qy)
            ua, va = perspective_uv(ea0 * inv_area, ea1 * inv_area, 1.0 - (ea0 + ea1) * inv_area,
                                    iw0, iw1, iw2, varyings, i0, i1, i2)
            eb0 = ea0 + sa0
            eb1 = ea1 + sa1
            ub, vb = perspective_uv(eb0 * inv_area, eb1 * inv_area, 1.0 - (eb0 + eb1) * inv_area,
                                    iw0, iw1, iw2, varyings, i0, i1, i2)
            ec0 = ea0 + sb0
            ec1 = ea1 + sb1
            uc, vc = perspective_uv(ec0 * inv_area, ec1 * inv_area, 1.0 - (ec0 + ec1) * inv_area,
                                    iw0, iw1, iw2, varyings, i0, i1, i2)
            duvs[0, i] = ub - ua
            duvs[1, i] = vb - va
            duvs[2, i] = uc - ua
            duvs[3, i] = vc - va


@njit(cache=True, nogil=True)
def write_colours(out, at_y, at_x, n, rgba):
    """The shaded batch back into the framebuffer: fragment i to pixel (at_x[i], at_y[i]),
    one RGBA8 word each.  The pixels are in the framebuffer (queue_pixels listed them), so
    their indices go in unsigned: no negative-index fix-up per store."""
    for i in range(n):
        rgba[np.uint64(at_y[i]), np.uint64(at_x[i])] = out[i]
