"""Stage 6, the framebuffer: a colour and a depth buffer, cleared, written by the
rasterizer, and read back as an image.

The colour buffer is RGBA8, like the reference's GL renderbuffer: one uint32 per pixel,
r | g << 8 | b << 16 | 255 << 24.  A fragment's colour is converted when it is written,
as GL does for an RGBA8 buffer (:func:`rgba8`: clamp to [0, 1], round(x * 255), in
float32); the shading loop does that for 8 fragments at a time, and the write-back then
stores one word per pixel, not three floats.

Rows are stored bottom-up, as OpenGL's window coordinates run (y up): row 0 is the
bottom of the picture.  :meth:`Framebuffer.to_image` is the one place that flips to the
top-down H x W x 3 uint8 image everything else uses.
"""

import numpy as np

from softxenon.raster.conventions import DEPTH_CLEAR
from softxenon.raster.jit import njit, njit_noalias, shader_function
from softxenon.raster.texture import unpack_texels


@shader_function
def unorm8(v):
    """One channel as GL stores it in an 8-bit buffer: clamp to [0, 1], round(v * 255),
    in float32 (0.3 -> 76, not 77); NaN -> 0."""
    v = np.float32(v)
    v = min(v, np.float32(1.0)) if v > 0.0 else np.float32(0.0)  # NaN -> 0 too
    return np.uint32(np.rint(v * np.float32(255.0)))


@shader_function
def rgba8(r, g, b):
    """A colour as the RGBA8 colour buffer holds it: r | g << 8 | b << 16 | 255 << 24."""
    return unorm8(r) | (unorm8(g) << np.uint32(8)) | (unorm8(b) << np.uint32(16)) | np.uint32(0xFF000000)


class Framebuffer:
    def __init__(self, width: int, height: int):
        self.width, self.height = int(width), int(height)
        self.rgba = np.zeros((self.height, self.width), dtype=np.uint32)  # RGBA8, see above
        self.depth = np.full((self.height, self.width), DEPTH_CLEAR, dtype=np.float32)
        # which triangle of which draw won each pixel's depth test (see rasterize.py);
        # tags only grow, so an old frame's tag never matches and this needs no clearing
        self.ids = np.zeros((self.height, self.width), dtype=np.int64)

    def clear(self, packed, by_rows=None):
        """glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT) to the RGBA8 word ``packed``
        (rgba8 of glClearColor's colour) and depth 1.  ``by_rows``, if given, runs
        job(y0, y1) over row slices (the pipeline's threads)."""
        (by_rows or _all_rows)(self.height, lambda y0, y1: clear_buffers(
            self.rgba[y0:y1], self.depth[y0:y1], packed, DEPTH_CLEAR))

    @property
    def color(self) -> np.ndarray:
        """The colour buffer as floats, (H, W, 3) bottom-up rows, k / 255 (a copy: for
        tests and the teaching pictures; the pipeline writes ``rgba``).  Its words are
        packed as texels are (r | g << 8 | b << 16, the 4th byte aside)."""
        bytes_ = unpack_texels(self.rgba.reshape(-1)).reshape(self.height, self.width, 3)
        return bytes_ / np.float32(255.0)

    def to_image(self, out: np.ndarray | None = None, by_rows=None) -> np.ndarray:
        """The colour buffer as a top-down (H, W, 3) uint8 image."""
        h = self.height
        out = np.empty((h, self.width, 3), dtype=np.uint8) if out is None else out
        # output rows [y0, y1) come from colour rows [h - y1, h - y0), flipped by the kernel
        (by_rows or _all_rows)(h, lambda y0, y1: convert_to_image(self.rgba[h - y1:h - y0], out[y0:y1]))
        return out


def _all_rows(height, job):
    job(0, height)


# noalias (the arrays never overlap) and no branches: both loops run 8 values at a time
@njit_noalias(cache=True, nogil=True)
def clear_buffers(rgba, depth, packed, d):
    for y in range(rgba.shape[0]):
        row = rgba[y]
        for x in range(rgba.shape[1]):
            row[x] = packed
        drow = depth[y]
        for x in range(depth.shape[1]):
            drow[x] = d


@njit_noalias(cache=True, nogil=True)
def convert_to_image(rgba, out):
    """Bottom-up RGBA8 words -> top-down (rows, W, 3) uint8."""
    h = rgba.shape[0]
    for y in range(h):
        src = rgba[h - 1 - y]
        dst = out[y].reshape(-1)  # one row as 3 * width bytes, indexed from 0
        for x in range(src.shape[0]):
            p = src[x]
            dst[3 * x] = np.uint8(p & np.uint32(255))
            dst[3 * x + 1] = np.uint8((p >> np.uint32(8)) & np.uint32(255))
            dst[3 * x + 2] = np.uint8((p >> np.uint32(16)) & np.uint32(255))
