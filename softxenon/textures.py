"""Image files -> texture arrays for the sampler.

A texture is a C-contiguous uint8 array of shape (H, W, 4), RGBA, whose ROW 0 IS THE
IMAGE'S BOTTOM ROW.  That is OpenGL's convention (texture coordinate v = 0 is the first
row uploaded by glTexImage2D, and OBJ files put v = 0 at the bottom of the picture), which
OpenGL programs get by flipping the image vertically while loading it.  The flip happens in
exactly one place, :func:`image_to_texture`; nothing else in softxenon flips images.

Pillow already reads a TGA's origin bit (bottom-up or top-down files) and hands us the
picture top row first, so a TGA needs no special case here.
"""

from __future__ import annotations

import pathlib

import numpy as np
from PIL import Image, UnidentifiedImageError

from softxenon.errors import TextureError

# A 1x1 white texel for objects without a texture (multiplying by it changes nothing).
# Read-only, because it is shared by every untextured object.
WHITE_TEXTURE = np.full((1, 1, 4), 255, dtype=np.uint8)
WHITE_TEXTURE.flags.writeable = False


def image_to_texture(img: Image.Image) -> np.ndarray:
    """Convert a Pillow image (any mode) to the sampler's array: uint8 (H, W, 4) RGBA,
    C-contiguous, row 0 = the image's bottom row.

    16-bit and 32-bit integer greyscale ("I;16*", "I": what Pillow gives for 16-bit PNGs)
    keep their top 8 bits (values are taken as 0..65535); float images ("F") are taken as
    0..255 and clipped.  Every other mode (1, L, LA, P with or without transparency, RGB,
    RGBA, CMYK, YCbCr, ...) goes through Pillow's own conversion to RGBA.
    """
    mode = img.mode
    if mode == "I" or mode.startswith("I;16"):
        grey = np.asarray(img).astype(np.int64)
        grey = (np.clip(grey, 0, 65535) >> 8).astype(np.uint8)
        rgba = _grey_to_rgba(grey)
    elif mode == "F":
        grey = np.clip(np.nan_to_num(np.asarray(img, dtype=np.float64)), 0, 255)
        rgba = _grey_to_rgba(np.round(grey).astype(np.uint8))
    else:
        rgba = np.asarray(img.convert("RGBA"), dtype=np.uint8)
    # The flip: Pillow's row 0 is the top of the picture, the sampler's is the bottom.
    return np.ascontiguousarray(rgba[::-1])


def _grey_to_rgba(grey: np.ndarray) -> np.ndarray:
    rgba = np.empty(grey.shape + (4,), dtype=np.uint8)
    rgba[..., :3] = grey[..., None]
    rgba[..., 3] = 255
    return rgba


def load_texture(path) -> np.ndarray:
    """Read an image file (PNG, JPEG, TGA, BMP, anything Pillow reads) as a texture.

    Raises :class:`TextureError` ("path: reason") when the file is missing, is not an
    image, or is truncated.
    """
    path = pathlib.Path(path)
    try:
        is_dir = path.is_dir()
    except OSError:  # e.g. a name longer than NAME_MAX: Image.open below reports it
        is_dir = False
    if is_dir:
        raise TextureError(f"{path}: is a directory, not an image")
    try:
        with Image.open(path) as img:
            img.load()  # decode now, inside the try, so truncated files are caught here
            return image_to_texture(img)
    except FileNotFoundError:
        raise TextureError(f"{path}: no such file") from None
    except UnidentifiedImageError:
        raise TextureError(f"{path}: not an image file Pillow can read") from None
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise TextureError(f"{path}: cannot read image: {reason or type(exc).__name__}") from None


def checker_texture(size: int = 256, cells: int = 8) -> np.ndarray:
    """A size x size black/white checkerboard with cells x cells squares, uint8 RGBA.
    Texel (row 0, col 0), i.e. uv (0, 0), is in a white cell."""
    if size < 1 or cells < 1:
        raise ValueError("size and cells must be positive")
    cell = (np.arange(size) * cells) // size  # which cell each row/column falls in
    white = (cell[:, None] + cell[None, :]) % 2 == 0
    tex = np.zeros((size, size, 4), dtype=np.uint8)
    tex[white, :3] = 255
    tex[..., 3] = 255
    return tex


__all__ = ["WHITE_TEXTURE", "checker_texture", "image_to_texture", "load_texture"]
