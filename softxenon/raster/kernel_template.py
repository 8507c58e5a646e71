"""The per-program kernels, a template: program.link compiles it once per shader program.

Like Mesa's lp_rast_tri_tmp.h, which lp_rast_tri.c includes once per plane count, this
file is not used as a module of its own: for each shader program, program.link writes a
module that binds the template's parameters and then holds this file's code, and numba
compiles that module (and caches it on disk), so the shaders are inlined into the loops.
``python -m softxenon.raster.program phong`` prints the module for a program.

The template's parameters, bound by program.link:

    vertex_shader(vertex, u) -> (gl_Position, varyings)   the program's vertex shader
    fragment_shader(v, duv, u, tex) -> (r, g, b)          and its fragment shader
    store_varyings(out, i, varyings)    vertex i's named varyings into column i of out
    varyings_of(frag, i)                fragment i's varyings, by name, from column i
    interpolate_varyings(weights, varyings, i0, i1, i2, frag, lo, hi)
                                        every varying of fragments lo..hi, from the weights

The stages around these kernels are in vertex.py (stage 1) and rasterize.py (stage 4).
"""

import numpy as np

from softxenon.raster.bands import band_at, band_layout, band_rows_of
from softxenon.raster.conventions import FILTER_MIPMAP
from softxenon.raster.framebuffer import rgba8
from softxenon.raster.jit import SHADER_OPTIONS, njit, njit_noalias
from softxenon.raster.rasterize import (BATCH, fragment_queue, interpolate_fragments, queue_rows, whole_fragments,
                                       write_colours)
from softxenon.raster.texture import filter_of


VERTEX_BATCH = 512  # vertices shaded together: their columns stay in the L1 cache


# nogil: the pipeline runs the kernels on several threads; noalias: vertices, clip and
# varyings are separate arrays, so the copies into the rows run at full width
@njit_noalias(cache=True, nogil=True)
def run_vertex_shader(vertices, u, clip, varyings):
    """Stage 1 (vertex.py): the vertex shader on every vertex, its gl_Position into
    ``clip`` and its varyings into the vertex's row of ``varyings``.  A batch at a time:
    shade_vertices writes its results in columns, which are then turned into rows."""
    n, floats = vertices.shape[0], varyings.shape[1]
    position = np.empty((4, VERTEX_BATCH), np.float64)
    out = np.empty((floats, VERTEX_BATCH), np.float32)
    for start in range(0, n, VERTEX_BATCH):
        m = min(VERTEX_BATCH, n - start)
        shade_vertices(vertices, start, m, u, position, out)
        for i in range(m):
            for k in range(4):
                clip[start + i, k] = position[k, i]
            for k in range(floats):
                varyings[start + i, k] = out[k, i]


# noalias, columns out, and no ZeroDivisionError branch: LLVM then runs the loop 8
# vertices at a time (with rows out it stays one at a time)
@njit_noalias(cache=True, nogil=True, error_model="numpy")
def shade_vertices(vertices, start, n, u, position, out):
    """The vertex shader on the n vertices from row ``start``: vertex start + i's
    gl_Position into column i of ``position``, its varyings into column i of ``out``."""
    for i in range(n):
        j = start + i
        vertex = (vertices[j, 0], vertices[j, 1], vertices[j, 2], vertices[j, 3],
                  vertices[j, 4], vertices[j, 5], vertices[j, 6], vertices[j, 7])
        (x, y, z, w), v = vertex_shader(vertex, u)
        position[0, i] = x
        position[1, i] = y
        position[2, i] = z
        position[3, i] = w
        store_varyings(out, i, v)


# noalias: the batch's buffers are its own, so LLVM may run the loop 8 fragments at a time
@njit_noalias(cache=True, nogil=True, **SHADER_OPTIONS)
def shade_batch(frag, duvs, n, u, tex, out):
    """The fragment shader over n gathered fragments: fragment i's varyings are column i
    of ``frag`` (one row per varying), its uv derivatives column i of ``duvs``.  Written
    for SIMD: one straight loop from 0, columns read at unit stride, the results written
    to a buffer of its own; compiled with njit_noalias, LLVM then runs it 8 fragments at
    a time when the shader has no data-dependent branches (the built-in ones have none)."""
    for i in range(n):
        v = varyings_of(frag, i)  # the program's varyings, by name
        duv = (duvs[0, i], duvs[1, i], duvs[2, i], duvs[3, i])
        r, g, b = fragment_shader(v, duv, u, tex)
        out[i] = rgba8(r, g, b)  # as the RGBA8 buffer stores it (framebuffer.py)


@njit_noalias(cache=True, nogil=True)
def draw_triangles(tris, bins, u, tex, fb, first_tag, owned, share):
    """Pass 2, shading, of the draw's triangles in a thread's share of the bands.  Each
    band walks its triangles in submission order and owns its rows' pixels: no write
    races, and the image is the same whatever the number of threads.  A triangle's pixels
    that it won in pass 1 are queued (queue_rows), their weights and varyings interpolated,
    and every BATCH fragments shade_batch runs the shader and write_colours stores them."""
    starts, lists, bbox, vid, varyings = bins.starts, bins.lists, tris.bbox, tris.vid, tris.varyings
    rgba, ids = fb.rgba, fb.ids
    height, width = rgba.shape[0], rgba.shape[1]
    n_bands, band_rows = band_layout(height)
    q = fragment_queue(varyings.shape[1], BATCH + width)
    # a value, not the texture: interpolate_fragments is typed once for every filter
    mipmapped = filter_of(tex) == FILTER_MIPMAP
    at_x, at_y, weights, duvs, frag, out = q
    # np.int64(0), not 0: numba types a bare 0 as the literal 0 and would compile the
    # kernels the count goes to once more for that type
    queued = np.int64(0)
    shaded = np.int64(0)
    for pos in range(share[0], min(share[1], n_bands)):
        band = band_at(pos, n_bands)
        y_lo, y_end = band_rows_of(band, band_rows, height)
        for j in range(starts[band], starts[band + 1]):  # this band's triangles, in order
            t = int(lists[j])
            py0 = max(bbox[t, 1], y_lo)
            py1 = min(bbox[t, 3], y_end - 1)
            if py0 > py1 or not owned[t]:  # owned: it won a pixel of these bands (mark_owners)
                continue
            py = py0
            while py <= py1:  # more than one pass only when the queue fills up
                first = queued
                py, queued = queue_rows(tris, t, py, py1, np.uint32(first_tag + t), ids, q, queued)
                end = whole_fragments(first, queued)  # whole SIMD steps, past the queued ones
                interpolate_fragments(tris, t, first, end, q, mipmapped)
                interpolate_varyings(weights, varyings, vid[t, 0], vid[t, 1], vid[t, 2], frag,
                                     np.uint64(first), np.uint64(end))
                if py <= py1 or queued >= BATCH:  # full, or a batch's worth
                    shade_batch(frag, duvs, queued, u, tex, out)
                    write_colours(out, at_y, at_x, queued, rgba)
                    shaded += queued
                    queued = np.int64(0)
    shade_batch(frag, duvs, queued, u, tex, out)
    write_colours(out, at_y, at_x, queued, rgba)
    return shaded + queued
