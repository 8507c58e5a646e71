"""Stage 3, triangle setup: perspective divide, viewport transform, culling, bounding box.

in   tris      int32 (T, 3)        vertex indices from the clip stage
     clip      float64 (cap, 4)    clip-space positions
     width, height                 the viewport (the whole framebuffer)
     cull      0 none, 1 back faces (counter-clockwise in window space is the front)
out  a Triangles (below) whose arrays it fills; returns kept, the triangles kept

The divide and the viewport transform run once per vertex (a mesh's triangles share
their vertices) and the rasterizer reads them through ``vid``: a triangle costs 28 bytes
here, whatever the size of the mesh.  For a big draw the pipeline runs the two halves,
``viewport_transform`` and ``set_up``, on one part of the vertices and of the triangles
per thread (pipeline.py).  Degenerate triangles (zero area after snapping)
and triangles whose box holds no pixel centre are rejected, so the rasterizer never
sees them.
"""

from typing import NamedTuple

import numpy as np

from softxenon.raster.conventions import HALF_PIXEL, SUBPIXEL, SUBPIXEL_BITS
from softxenon.raster.jit import njit

CULL_NONE = 0
CULL_BACK = 1


class Triangles(NamedTuple):
    """The set-up triangles, what the rasterizer reads (numba takes it as one argument)."""
    kept: int               # triangles kept: rows [0, kept) of vid and bbox
    vid: np.ndarray         # int32 (T, 3): vertex indices, every triangle counter-clockwise
    bbox: np.ndarray        # int32 (T, 4): x0, y0, x1, y1, the pixels whose centres may be inside
    win_xy: np.ndarray      # int32 (cap, 2): window coordinates per vertex, 1/256 pixel, y up
    win_z: np.ndarray       # float64 (cap,): window depth in [0, 1]
    win_iw: np.ndarray      # float64 (cap,): 1 / w_clip, for perspective correction
    varyings: np.ndarray    # float32 (cap, V): the vertices' varyings (vertex and clip stages)


def triangle_buffers(n_vertices, n_triangles, varyings=None) -> Triangles:
    """Zeroed output arrays for setup_triangles, in the dtypes the pipeline uses (for
    running the stage on its own: the tests, the teaching pictures)."""
    n_vertices, n_triangles = max(n_vertices, 1), max(n_triangles, 1)
    return Triangles(0, np.zeros((n_triangles, 3), np.int32), np.zeros((n_triangles, 4), np.int32),
                     np.zeros((n_vertices, 2), np.int32), np.zeros(n_vertices), np.zeros(n_vertices),
                     np.zeros((n_vertices, 0), np.float32) if varyings is None else varyings)


@njit(cache=True, nogil=True)
def viewport_transform(clip, lo, hi, width, height, win_xy, win_z, win_iw):
    """Perspective divide and viewport transform of clip rows [lo, hi)."""
    for i in range(lo, hi):
        w = clip[i, 3]
        iw = 1.0 / w if w != 0.0 else 0.0
        # NDC [-1, 1] -> [0, width] x [0, height], y up, snapped to the sub-pixel grid
        xw = (clip[i, 0] * iw + 1.0) * 0.5 * width * SUBPIXEL
        yw = (clip[i, 1] * iw + 1.0) * 0.5 * height * SUBPIXEL
        if not (abs(xw) < 2.0 ** 30 and abs(yw) < 2.0 ** 30):
            xw = yw = 0.0  # a vertex the clip stage dropped (behind the eye, NaN): unused
        win_xy[i, 0] = round(xw)
        win_xy[i, 1] = round(yw)
        win_z[i] = min(max(clip[i, 2] * iw * 0.5 + 0.5, 0.0), 1.0)
        win_iw[i] = iw


@njit(cache=True, nogil=True)
def setup_triangles(tris, n_tris, clip, width, height, cull, out):
    """Set up rows [0, n_tris) of ``tris`` into ``out`` (a Triangles; its ``kept`` is not
    read, and its ``vid`` may be ``tris`` itself: rows only move forward).  Returns kept."""
    n_used = np.int64(0)  # not a literal 0: viewport_transform would be compiled for it too
    for t in range(n_tris):
        for k in range(3):
            n_used = max(n_used, tris[t, k] + 1)
    viewport_transform(clip, np.int64(0), n_used, width, height, out.win_xy, out.win_z, out.win_iw)
    return set_up(tris, n_tris, width, height, cull, out)


@njit(cache=True, nogil=True)
def set_up(tris, n_tris, width, height, cull, out):
    """setup_triangles once its vertices are in window space (out.win_xy): rows [0, n_tris)
    of ``tris`` culled, boxed and compacted into rows [0, kept) of out.vid and out.bbox."""
    vid, bbox, win_xy = out.vid, out.bbox, out.win_xy
    kept = 0
    for t in range(n_tris):
        i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]  # read before vid (maybe tris) is written
        x0, y0 = np.int64(win_xy[i0, 0]), np.int64(win_xy[i0, 1])
        x1, y1 = np.int64(win_xy[i1, 0]), np.int64(win_xy[i1, 1])
        x2, y2 = np.int64(win_xy[i2, 0]), np.int64(win_xy[i2, 1])
        area2 = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)  # > 0: counter-clockwise
        if area2 == 0:
            continue
        if area2 < 0:
            if cull == CULL_BACK:
                continue
            i1, i2 = i2, i1  # make it counter-clockwise: swap vertices 1 and 2
        # pixels px with a centre px*256+128 inside [min, max], clamped to the framebuffer
        lo_x = min(x0, min(x1, x2))
        hi_x = max(x0, max(x1, x2))
        lo_y = min(y0, min(y1, y2))
        hi_y = max(y0, max(y1, y2))
        px0 = max((lo_x - HALF_PIXEL + SUBPIXEL - 1) >> SUBPIXEL_BITS, 0)
        px1 = min((hi_x - HALF_PIXEL) >> SUBPIXEL_BITS, width - 1)
        py0 = max((lo_y - HALF_PIXEL + SUBPIXEL - 1) >> SUBPIXEL_BITS, 0)
        py1 = min((hi_y - HALF_PIXEL) >> SUBPIXEL_BITS, height - 1)
        if px0 > px1 or py0 > py1:
            continue
        vid[kept, 0] = i0
        vid[kept, 1] = i1
        vid[kept, 2] = i2
        bbox[kept, 0] = px0
        bbox[kept, 1] = py0
        bbox[kept, 2] = px1
        bbox[kept, 3] = py1
        kept += 1
    return kept
