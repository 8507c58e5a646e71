"""Stage 6, the framebuffer: a colour and a depth buffer, cleared, written by the
rasterizer, and read back as an image.

Rows are stored bottom-up, as OpenGL's window coordinates run (y up): row 0 is the
bottom of the picture.  :meth:`Framebuffer.to_image` is the one place that flips to the
top-down H x W x 3 uint8 image everything else uses, converting as GL does for an RGBA8
buffer: clamp to [0, 1], then round(x * 255).
"""

import numpy as np

from softxenon.raster.conventions import DEPTH_CLEAR


class Framebuffer:
    def __init__(self, width: int, height: int):
        self.width, self.height = int(width), int(height)
        self.color = np.zeros((self.height, self.width, 3), dtype=np.float32)
        self.depth = np.full((self.height, self.width), DEPTH_CLEAR, dtype=np.float32)

    def clear(self, background=(0.0, 0.0, 0.0)):
        """glClearColor + glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT)."""
        self.color[...] = np.asarray(background, dtype=np.float32)
        self.depth.fill(DEPTH_CLEAR)

    def to_image(self, out: np.ndarray | None = None) -> np.ndarray:
        """The colour buffer as a top-down (H, W, 3) uint8 image (NaN becomes 0)."""
        return to_image(self.color, out)


def to_image(color: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    if out is None:
        out = np.empty(color.shape, np.uint8)
    flipped = color[::-1]
    # 256 rows at a time: whole-image float temporaries would triple the memory of a
    # large frame (an 8192 x 8192 colour buffer alone is 768 MiB)
    for y in range(0, flipped.shape[0], 256):
        c = np.nan_to_num(flipped[y:y + 256], nan=0.0, posinf=1.0, neginf=0.0)
        out[y:y + 256] = np.rint(np.clip(c, 0.0, 1.0) * 255.0)
    return out
