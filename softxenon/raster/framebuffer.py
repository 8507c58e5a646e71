"""Stage 6, the framebuffer: a colour and a depth buffer, cleared, written by the
rasterizer, and read back as an image.

The colour buffer is RGBA8, like the reference's GL renderbuffer: one uint32 per pixel,
r | g << 8 | b << 16 | 255 << 24.  A fragment's colour is converted when it is written,
as GL does for an RGBA8 buffer (:func:`rgba8`: clamp to [0, 1], round(x * 255), in
float32); the shading loop does that for 8 fragments at a time, and the write-back then
stores one word per pixel, not three floats.

Rows are stored bottom-up, as OpenGL's window coordinates run (y up): row 0 is the
bottom of the picture.  :meth:`Framebuffer.to_image` is the one place that flips to the
top-down H x W x 3 uint8 image everything else uses (and :meth:`Framebuffer.to_bgra` to
the viewer's window pixels).
"""

from typing import NamedTuple

import numpy as np

from softxenon.raster.bands import ALL_BANDS, EMPTY_EXTENT, bands_to_bgra, bands_to_image, clear_bands
from softxenon.raster.conventions import DEPTH_CLEAR
from softxenon.raster.jit import shader_function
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


# the tags of the ids buffer (uint32): a frame's are TAGS_END at most, and a frame starts
# below TAGS_RESTART (Framebuffer.frame_tags), so it has 2**31 of them at least
TAGS_RESTART = 1 << 31
TAGS_END = (1 << 32) - 1


class Planes(NamedTuple):
    """The framebuffer's planes, as the raster kernels take them (one argument)."""
    rgba: np.ndarray        # uint32 (H, W): RGBA8, see above; row 0 is the bottom row
    depth: np.ndarray       # float32 (H, W): window depth, tested with LESS
    ids: np.ndarray         # uint32 (H, W): the tag of the triangle that won the pixel (rasterize.py)


class Framebuffer:
    def __init__(self, width: int, height: int):
        self.width, self.height = int(width), int(height)
        self.rgba = np.zeros((self.height, self.width), dtype=np.uint32)  # RGBA8, see above
        self.depth = np.full((self.height, self.width), DEPTH_CLEAR, dtype=np.float32)
        # which triangle won each pixel's depth test: its tag (see rasterize.py), 0 for none;
        # tags only grow (frame_tags), so an old frame's never matches: no clearing
        self.ids = np.zeros((self.height, self.width), dtype=np.uint32)
        self.planes = Planes(self.rgba, self.depth, self.ids)
        self.next_tag = 1  # the first tag the next frame gives out
        # int32 (H, W) or None: with an array, pass 1 counts each pixel's fragments that pass
        # the depth test, from the clear on (the overdraw view, softxenon/views.py)
        self.overdraw = None
        # (word, box) once cleared: outside box = (x0, y0, x1, y1), inclusive, every pixel
        # still holds the clear to the RGBA8 word and depth 1 (clear_box, drawn)
        self._clean = None

    def frame_tags(self) -> int:
        """The first tag of a new frame's triangles (they are numbered on from it, draw
        after draw).  Past TAGS_RESTART the ids buffer is zeroed and the tags start at 1
        again: a frame, far smaller than the 2**31 tags left, never runs out."""
        if self.next_tag >= TAGS_RESTART:
            self.ids[:] = 0
            self.next_tag = 1
        return self.next_tag

    def clear_box(self, packed) -> np.ndarray:
        """The box a clear to the RGBA8 word ``packed`` has to write: what was drawn since
        the last clear if that was to the same word, else the whole framebuffer."""
        box = self._clean[1] if self._clean is not None and self._clean[0] == packed else self._whole()
        self._clean = (packed, np.array(EMPTY_EXTENT, dtype=np.int64))
        return box

    def drawn(self, extent):
        """Pixels in ``extent`` = (x0, y0, x1, y1) may have been written since the clear."""
        if self._clean is not None:
            box = self._clean[1]
            box[:2] = np.minimum(box[:2], extent[:2])
            box[2:] = np.maximum(box[2:], extent[2:])

    def clean_region(self):
        """(box, word): outside box every pixel holds the RGBA8 word (the whole framebuffer
        and 0 when that is not known).  For the read-back, which writes the word there."""
        if self._clean is not None:
            return self._clean[1], self._clean[0]
        return self._whole(), 0

    def _whole(self) -> np.ndarray:
        """The box (x0, y0, x1, y1) of the whole framebuffer."""
        return np.array([0, 0, self.width - 1, self.height - 1], dtype=np.int64)

    def forget_clear(self):
        """The planes may have been written from outside the pipeline: the next clear is whole."""
        self._clean = None

    def clear(self, packed, in_bands=None):
        """glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT) to the RGBA8 word ``packed``
        (rgba8 of glClearColor's colour) and depth 1, of what needs it (clear_box).
        ``in_bands``, if given, runs job(share) on each of the pipeline's threads (bands.py)."""
        box = self.clear_box(packed)
        (in_bands or _all_bands)(lambda share: clear_bands(self.rgba, self.depth, packed, DEPTH_CLEAR, share, box))
        if self.overdraw is not None:
            self.overdraw[:] = 0

    @property
    def color(self) -> np.ndarray:
        """The colour buffer as floats, (H, W, 3) bottom-up rows, k / 255 (a copy: for
        tests and the teaching pictures; the pipeline writes ``rgba``).  Its words are
        packed as texels are (r | g << 8 | b << 16, the 4th byte aside)."""
        bytes_ = unpack_texels(self.rgba.reshape(-1)).reshape(self.height, self.width, 3)
        return bytes_ / np.float32(255.0)

    def to_image(self, out: np.ndarray | None = None, in_bands=None) -> np.ndarray:
        """The colour buffer as a top-down (H, W, 3) uint8 image."""
        out = np.empty((self.height, self.width, 3), dtype=np.uint8) if out is None else out
        (in_bands or _all_bands)(lambda share: bands_to_image(self.rgba, out, share, *self.clean_region()))
        return out

    def to_bgra(self, out: np.ndarray, in_bands=None) -> np.ndarray:
        """The colour buffer as a window holds it: top-down rows of BGRA8 words, (H, W) uint32."""
        (in_bands or _all_bands)(lambda share: bands_to_bgra(self.rgba, out, share, *self.clean_region()))
        return out


def _all_bands(job):
    job(ALL_BANDS)
