"""Stage 6, the framebuffer: a colour and a depth buffer, cleared, written by the
rasterizer, and read back as an image.

Rows are stored bottom-up, as OpenGL's window coordinates run (y up): row 0 is the
bottom of the picture.  :meth:`Framebuffer.to_image` is the one place that flips to the
top-down H x W x 3 uint8 image everything else uses, converting as GL does for an RGBA8
buffer: clamp to [0, 1], then round(x * 255).
"""

import numpy as np

from softxenon.raster.conventions import DEPTH_CLEAR
from softxenon.raster.jit import njit_noalias


class Framebuffer:
    def __init__(self, width: int, height: int):
        self.width, self.height = int(width), int(height)
        self.color = np.zeros((self.height, self.width, 3), dtype=np.float32)
        self.depth = np.full((self.height, self.width), DEPTH_CLEAR, dtype=np.float32)
        # which triangle of which draw won each pixel's depth test (see rasterize.py);
        # tags only grow, so an old frame's tag never matches and this needs no clearing
        self.ids = np.zeros((self.height, self.width), dtype=np.int64)

    def clear(self, background=(0.0, 0.0, 0.0), by_rows=None):
        """glClearColor + glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT).  ``by_rows``,
        if given, runs job(y0, y1) over row slices (the pipeline's threads)."""
        r, g, b = (float(c) for c in background)
        (by_rows or _all_rows)(self.height, lambda y0, y1: clear_buffers(
            self.color[y0:y1], self.depth[y0:y1], r, g, b, DEPTH_CLEAR))

    def to_image(self, out: np.ndarray | None = None, by_rows=None) -> np.ndarray:
        """The colour buffer as a top-down (H, W, 3) uint8 image (NaN becomes 0)."""
        if by_rows is None:
            return to_image(self.color, out)
        h = self.height
        out = np.empty((h, self.width, 3), dtype=np.uint8) if out is None else out
        # output rows [y0, y1) come from colour rows [h - y1, h - y0), flipped by the kernel
        by_rows(h, lambda y0, y1: convert_to_image(self.color[h - y1:h - y0], out[y0:y1]))
        return out


def _all_rows(height, job):
    job(0, height)


def to_image(color: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    if out is None:
        out = np.empty(color.shape, dtype=np.uint8)
    convert_to_image(color, out)  # no float temporaries: an 8192 x 8192 frame stays small
    return out


# noalias (the arrays never overlap) and no branches: both loops run 8 values at a time
@njit_noalias(cache=True, nogil=True)
def clear_buffers(color, depth, r, g, b, d):
    for y in range(color.shape[0]):
        row = color[y].reshape(-1)  # r g b r g b ...: rows indexed from 0
        for x in range(color.shape[1]):
            row[3 * x] = r
            row[3 * x + 1] = g
            row[3 * x + 2] = b
        drow = depth[y]
        for x in range(depth.shape[1]):
            drow[x] = d


@njit_noalias(cache=True, nogil=True)
def convert_to_image(color, out):
    """Bottom-up float colour -> top-down uint8: clamp to [0, 1], round(x * 255); NaN -> 0."""
    h = color.shape[0]
    for y in range(h):
        src = color[h - 1 - y].reshape(-1)  # one row as 3 * width floats, indexed from 0
        dst = out[y].reshape(-1)
        for i in range(src.shape[0]):
            v = src[i]  # float32 throughout, as GL rounds: 0.3 -> 76, not 77
            v = min(v, np.float32(1.0)) if v > 0.0 else np.float32(0.0)  # NaN -> 0 too
            dst[i] = np.uint8(np.rint(v * np.float32(255.0)))
