"""Stage 3, triangle setup: perspective divide, viewport transform, culling, bounding box.

in   tris      int64 (T, 3)        vertex indices from the clip stage
     clip      float64 (cap, 4)    clip-space positions
     width, height                 the viewport (the whole framebuffer)
     cull      0 none, 1 back faces (counter-clockwise in window space is the front)
out  (rows [0, kept) of each; returns kept)
     vid       int64 (T, 3)        vertex indices, re-ordered so every triangle is CCW
     xy        int64 (T, 3, 2)     window coordinates in 1/256 pixel (y up)
     z         float64 (T, 3)      window depth in [0, 1]
     inv_w     float64 (T, 3)      1 / w_clip, for perspective-correct interpolation
     bbox      int64 (T, 4)        x0, y0, x1, y1: the pixels whose centres may be inside

Degenerate triangles (zero area after snapping) and triangles that cover no pixel
centre's bounding box are rejected here, so the rasterizer never sees them.
"""

import numpy as np

from softxenon.raster.conventions import HALF_PIXEL, SUBPIXEL, SUBPIXEL_BITS
from softxenon.raster.jit import njit

CULL_NONE = 0
CULL_BACK = 1


@njit(cache=True)
def setup_triangles(tris, n_tris, clip, width, height, cull, vid, xy, z, inv_w, bbox):
    # the perspective divide and viewport transform, once per vertex (the triangles of a
    # mesh share their vertices); rows up to the largest index used are all written
    n_used = 0
    for t in range(n_tris):
        for k in range(3):
            n_used = max(n_used, tris[t, k] + 1)
    win_x = np.empty(n_used, dtype=np.int64)
    win_y = np.empty(n_used, dtype=np.int64)
    win_z = np.empty(n_used, dtype=np.float64)
    win_iw = np.empty(n_used, dtype=np.float64)
    for i in range(n_used):
        w = clip[i, 3]
        iw = 1.0 / w if w != 0.0 else 0.0
        # viewport transform: NDC [-1, 1] -> [0, width] x [0, height], y up
        xw = (clip[i, 0] * iw + 1.0) * 0.5 * width * SUBPIXEL
        yw = (clip[i, 1] * iw + 1.0) * 0.5 * height * SUBPIXEL
        if not (abs(xw) < 1e15 and abs(yw) < 1e15):
            xw = yw = 0.0  # a vertex the clip stage dropped (behind the eye, NaN): unused
        win_x[i] = round(xw)  # snap to the sub-pixel grid
        win_y[i] = round(yw)
        win_z[i] = min(max(clip[i, 2] * iw * 0.5 + 0.5, 0.0), 1.0)
        win_iw[i] = iw
    kept = 0
    for t in range(n_tris):
        for k in range(3):
            i = tris[t, k]
            vid[kept, k] = i
            xy[kept, k, 0] = win_x[i]
            xy[kept, k, 1] = win_y[i]
            z[kept, k] = win_z[i]
            inv_w[kept, k] = win_iw[i]
        x0, y0 = xy[kept, 0, 0], xy[kept, 0, 1]
        x1, y1 = xy[kept, 1, 0], xy[kept, 1, 1]
        x2, y2 = xy[kept, 2, 0], xy[kept, 2, 1]
        area2 = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)  # > 0: counter-clockwise
        if area2 == 0:
            continue
        if area2 < 0:
            if cull == CULL_BACK:
                continue
            # make it counter-clockwise: swap vertices 1 and 2
            for a in range(2):
                xy[kept, 1, a], xy[kept, 2, a] = xy[kept, 2, a], xy[kept, 1, a]
            vid[kept, 1], vid[kept, 2] = vid[kept, 2], vid[kept, 1]
            z[kept, 1], z[kept, 2] = z[kept, 2], z[kept, 1]
            inv_w[kept, 1], inv_w[kept, 2] = inv_w[kept, 2], inv_w[kept, 1]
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
        bbox[kept, 0] = px0
        bbox[kept, 1] = py0
        bbox[kept, 2] = px1
        bbox[kept, 3] = py1
        kept += 1
    return kept
