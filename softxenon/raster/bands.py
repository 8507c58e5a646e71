"""Row bands: how the framebuffer's rows are shared out between threads.

The rows are cut into BANDS bands, and the bands put in an order (``band_at``) in which
every run is spread over the whole picture: the first half of it is the even bands, the
second the odd ones.  A thread takes one run of that order (``band_shares``), so its share
of a picture is spread over all of it, and the shares need not be equal.  Every band
keeps its triangles in submission order (``bin_triangles``), so the image never depends
on the number of threads.  Each thread clears its own bands, rasterizes into them and
reads them back (``clear_bands``, ``bands_to_image``, ``bands_to_bgra``): no two threads
ever write the same pixel.

in   the set-up triangles (setup.Triangles: their bounding boxes)
out  Bins (below)

A thread's ``share`` is (lo, hi): it takes the bands at positions lo <= i < hi of that
order (``ALL_BANDS`` for all of them).
"""

from typing import NamedTuple

import numpy as np

from softxenon.raster.jit import njit, njit_noalias, shader_function

BANDS = 32  # row bands, shared out between threads
ALL_BANDS = (0, BANDS)  # the share of a thread that takes every band
EMPTY_EXTENT = (2**31 - 1, 2**31 - 1, -1, -1)  # x0, y0, x1, y1 around no box: the first box sets it


class Bins(NamedTuple):
    """Each row band's triangles, in submission order."""
    starts: np.ndarray      # int64 (BANDS + 1,): band b's triangles are lists[starts[b]:starts[b + 1]]
    lists: np.ndarray       # int32 (n,): indices of set-up triangles
    extent: np.ndarray      # int64 (4,): x0, y0, x1, y1, the box around all the triangles' boxes


@shader_function
def band_layout(height):
    """(number of row bands, rows per band) for a framebuffer ``height`` rows high (at
    least one band of one row: a zero-height framebuffer has one empty band)."""
    n_bands = max(min(BANDS, height), 1)
    return n_bands, max((height + n_bands - 1) // n_bands, 1)


@shader_function
def band_at(i, n_bands):
    """The band at position i of the order shares are cut from: with all BANDS (32) bands,
    i's five bits reversed (positions 0-15 are bands 0, 16, 8, 24, 4, ..., the even ones);
    with fewer (a framebuffer under 32 rows high), band i."""
    if n_bands < BANDS:
        return i
    return (((i & 1) << 4) | ((i & 2) << 2) | (i & 4) | ((i & 8) >> 2) | ((i & 16) >> 4))


def band_shares(threads: int, lead: int = 0) -> list:
    """The shares of ``threads`` threads: runs of about equal length of the band order,
    except that the first thread's is ``lead`` positions shorter and the others' longer
    (it starts late: it runs the frame's stages 1-3 first, frame.run_frame)."""
    if threads == 1:
        return [ALL_BANDS]
    first = max(1, BANDS // threads - lead)
    cuts = [0] + [first + (BANDS - first) * k // (threads - 1) for k in range(threads)]
    return list(zip(cuts[:-1], cuts[1:]))


@shader_function
def band_rows_of(band, band_rows, height):
    """The rows [y0, y1) of one band (band_layout)."""
    return band * band_rows, min(band * band_rows + band_rows, height)


@njit(cache=True, nogil=True)
def bin_triangles(tris, height, bins):
    """Sort the set-up triangles into the row bands their boxes touch, keeping submission
    order (a counting sort), so a band's raster loop visits only its own.  Returns the
    number of entries needed; when that is more than ``bins.lists`` holds, nothing is
    written to it and the caller grows it.  Also sets ``bins.extent`` (mark_owners looks
    no further).  A big draw's pipeline runs the same steps, count_bins and fill_bins, on
    one part of the triangles per thread (pipeline.py)."""
    starts, lists, extent = bins.starts, bins.lists, bins.extent
    band_of = band_table(height)
    n_bands = band_layout(height)[0]
    starts[:] = 0
    extent[0], extent[1], extent[2], extent[3] = EMPTY_EXTENT
    count_bins(tris.bbox, 0, tris.kept, band_of, starts[1:], extent)
    for b in range(n_bands):
        starts[b + 1] += starts[b]
    total = starts[n_bands]
    if total > lists.shape[0]:
        return total
    fill_bins(tris.bbox, 0, tris.kept, band_of, starts[:n_bands].copy(), lists)
    return total


@njit(cache=True, nogil=True)
def band_table(height):
    """Each row's band: a look-up, not a division per triangle."""
    n_bands, band_rows = band_layout(height)
    band_of = np.empty(height, dtype=np.int64)
    for b in range(n_bands):
        y0, y1 = band_rows_of(b, band_rows, height)
        for y in range(y0, y1):
            band_of[y] = b
    return band_of


@njit(cache=True, nogil=True)
def count_bins(bbox, lo, hi, band_of, counts, extent):
    """counts[b] += the triangles of rows [lo, hi) of ``bbox`` whose box touches band b,
    and ``extent`` (x0, y0, x1, y1) grown to their boxes.  The boxes' rows are in
    [0, height): setup clamps them."""
    x0, y0, x1, y1 = extent[0], extent[1], extent[2], extent[3]  # kept in registers
    for t in range(lo, hi):
        for b in range(band_of[bbox[t, 1]], band_of[bbox[t, 3]] + 1):
            counts[b] += 1
        x0, y0 = min(x0, bbox[t, 0]), min(y0, bbox[t, 1])
        x1, y1 = max(x1, bbox[t, 2]), max(y1, bbox[t, 3])
    extent[0], extent[1], extent[2], extent[3] = x0, y0, x1, y1


@njit(cache=True, nogil=True)
def fill_bins(bbox, lo, hi, band_of, fill, lists):
    """Triangles lo..hi - 1, in order, into the lists of the bands their boxes touch: band
    b's next entry is lists[fill[b]]."""
    for t in range(lo, hi):
        for b in range(band_of[bbox[t, 1]], band_of[bbox[t, 3]] + 1):
            lists[fill[b]] = t
            fill[b] += 1


@njit(cache=True, nogil=True)
def clear_bands(rgba, depth, packed, d, share, box):
    """glClear of a thread's share of the bands, just before pass 1 draws into them, in
    ``box`` = (x0, y0, x1, y1), inclusive (Framebuffer.clear_box: outside it nothing was
    drawn since the last clear to the same colour)."""
    height = rgba.shape[0]
    n_bands, band_rows = band_layout(height)
    x0, x1 = box_columns(box, rgba.shape[1])
    for pos in range(share[0], min(share[1], n_bands)):
        y0, y1 = band_rows_of(band_at(pos, n_bands), band_rows, height)
        y0, y1 = max(y0, box[1]), min(y1, box[3] + 1)
        if y0 < y1 and x0 < x1:
            clear_buffers(rgba[y0:y1], depth[y0:y1], packed, d, x0, x1)


@njit(cache=True, nogil=True)
def bands_to_image(rgba, image, share, box, packed):
    """The read-back (convert_to_image) of a thread's share of the bands into the top-down
    ``image``: band rows [y0, y1) are its rows [h - y1, h - y0).  Outside ``box`` = (x0,
    y0, x1, y1), inclusive, every pixel holds the RGBA8 word ``packed`` (the clear:
    Framebuffer.clean_region), which is written there without reading the buffer."""
    height = rgba.shape[0]
    n_bands, band_rows = band_layout(height)
    for pos in range(share[0], min(share[1], n_bands)):
        y0, y1 = band_rows_of(band_at(pos, n_bands), band_rows, height)
        convert_to_image(rgba[y0:y1], image[height - y1:height - y0], y0, box, packed)


@njit(cache=True, nogil=True)
def bands_to_bgra(rgba, out, share, box, packed):
    """The read-back of a thread's share of the bands as a window holds pixels: top-down
    rows of BGRA8 words (convert_to_bgra), which the viewer's window texture takes as
    they are (softxenon/viewer/window.py); ``box`` and ``packed`` as bands_to_image's."""
    height = rgba.shape[0]
    n_bands, band_rows = band_layout(height)
    for pos in range(share[0], min(share[1], n_bands)):
        y0, y1 = band_rows_of(band_at(pos, n_bands), band_rows, height)
        convert_to_bgra(rgba[y0:y1], out[height - y1:height - y0], y0, box, packed)


@shader_function
def box_columns(box, width):
    """The columns [lo, hi) of a row ``width`` pixels wide inside ``box`` = (x0, y0, x1,
    y1), inclusive: 0 <= lo <= hi <= width."""
    lo = min(max(box[0], 0), width)
    return lo, max(lo, min(box[2] + 1, width))


@shader_function
def row_in_box(y, width, box):
    """The columns [lo, hi) of row ``y`` inside ``box`` (empty outside its rows)."""
    if y < box[1] or y > box[3]:
        return 0, 0
    return box_columns(box, width)


# noalias (the arrays never overlap) and no branches: both loops run 8 values at a time
@njit_noalias(cache=True, nogil=True)
def clear_buffers(rgba, depth, packed, d, x0, x1):
    """Columns [x0, x1) of every row."""
    for y in range(rgba.shape[0]):
        row = rgba[y, x0:x1]
        for x in range(row.shape[0]):
            row[x] = packed
        drow = depth[y, x0:x1]
        for x in range(drow.shape[0]):
            drow[x] = d


@njit_noalias(cache=True, nogil=True)
def convert_to_image(rgba, out, y_first, box, packed):
    """Bottom-up RGBA8 words (rows y_first, y_first + 1, ... of the framebuffer) -> top-down
    (rows, W, 3) uint8; outside ``box`` the bytes of ``packed``."""
    h, width = rgba.shape[0], rgba.shape[1]
    r, g, b = np.uint8(packed & 255), np.uint8((packed >> 8) & 255), np.uint8((packed >> 16) & 255)
    for y in range(h):
        lo, hi = row_in_box(y_first + h - 1 - y, width, box)
        src = rgba[h - 1 - y, lo:hi]
        dst = out[y].reshape(-1)  # one row as 3 * width bytes
        # each part indexed from 0: numba adds no negative-index fix-up, and the loops run SIMD
        left, inside, right = dst[:3 * lo], dst[3 * lo:3 * hi], dst[3 * hi:]
        for x in range(lo):
            left[3 * x], left[3 * x + 1], left[3 * x + 2] = r, g, b
        for x in range(src.shape[0]):
            p = src[x]
            inside[3 * x] = np.uint8(p & np.uint32(255))
            inside[3 * x + 1] = np.uint8((p >> np.uint32(8)) & np.uint32(255))
            inside[3 * x + 2] = np.uint8((p >> np.uint32(16)) & np.uint32(255))
        for x in range(width - hi):
            right[3 * x], right[3 * x + 1], right[3 * x + 2] = r, g, b


@shader_function
def bgra(p):
    """An RGBA8 word with red and blue swapped: the byte order of an X11 window's pixels."""
    return (p & np.uint32(0xFF00FF00)) | ((p & np.uint32(0xFF)) << np.uint32(16)) | \
        ((p >> np.uint32(16)) & np.uint32(0xFF))


@njit_noalias(cache=True, nogil=True)
def convert_to_bgra(rgba, out, y_first, box, packed):
    """Bottom-up RGBA8 words -> top-down BGRA8 words (bgra); outside ``box``, ``packed``'s."""
    h, width = rgba.shape[0], rgba.shape[1]
    fill = bgra(np.uint32(packed))
    for y in range(h):
        lo, hi = row_in_box(y_first + h - 1 - y, width, box)
        src, dst = rgba[h - 1 - y, lo:hi], out[y]
        left, inside, right = dst[:lo], dst[lo:hi], dst[hi:]  # indexed from 0, as convert_to_image's
        for x in range(left.shape[0]):
            left[x] = fill
        for x in range(src.shape[0]):
            inside[x] = bgra(src[x])
        for x in range(right.shape[0]):
            right[x] = fill
