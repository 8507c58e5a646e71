"""Text drawn over a frame: the readout (FPS, shading, the selected component, shininess),
the help screen, and a clicked pixel's history beside it with the pixel marked.  Pillow draws each block of text once into a small RGBA patch (with a
dark translucent box behind it); the patch is cached by its text and alpha-blended into
a copy of the frame (a small jitted loop: numpy's took 0.6 ms a frame of the display
thread's time), so the CPU frame itself is never touched."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from softxenon.raster.jit import njit
from softxenon.viewer import controls
from softxenon.viewer.window import rgb_view  # numpy only: no GLFW

PAD = 4
LINE = 13  # pixels per line
BOX_ALPHA = 160
GAP = 8  # pixels between an inspected pixel and its history
MARK = ((255, 230, 0), (0, 0, 0))  # the inspected pixel's two rings, inner and outer


@lru_cache(maxsize=4)
def _font(size: int = 11):
    from PIL import ImageFont
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: a fixed bitmap font
        return ImageFont.load_default()


@lru_cache(maxsize=32)
def text_patch(text: str, colour=(235, 235, 235)) -> np.ndarray:
    """A (h, w, 4) uint8 RGBA patch with ``text`` on a translucent dark box."""
    from PIL import Image, ImageDraw

    font = _font()
    lines = [line.split("\t") for line in text.split("\n")]
    col = max((int(font.getlength(parts[0])) for parts in lines if len(parts) > 1), default=0) + 12
    width = max(int(font.getlength(p[0])) if len(p) == 1 else col + int(font.getlength(p[1]))
                for p in lines) + 2 * PAD
    height = LINE * len(lines) + 2 * PAD
    img = Image.new("RGBA", (width, height), (0, 0, 0, BOX_ALPHA))
    draw = ImageDraw.Draw(img)
    for i, parts in enumerate(lines):
        for j, part in enumerate(parts[:2]):
            draw.text((PAD + j * col, PAD + i * LINE), part, font=font, fill=colour + (255,))
    return np.asarray(img)


def blend(frame: np.ndarray, patch: np.ndarray, x: int, y: int) -> None:
    """Alpha-blend ``patch`` into ``frame`` (in place) with its top-left at (x, y), cropped."""
    h, w = frame.shape[:2]
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + patch.shape[1], w), min(y + patch.shape[0], h)
    if x1 <= x0 or y1 <= y0:
        return
    _blend_into(frame[y0:y1, x0:x1], patch[y0 - y: y1 - y, x0 - x: x1 - x])


@njit(cache=True, nogil=True)
def _blend_into(region, patch):
    """region = (patch * a + region * (255 - a)) / 255, rounded, per channel."""
    for y in range(region.shape[0]):
        for x in range(region.shape[1]):
            a = np.uint32(patch[y, x, 3])
            for c in range(3):
                region[y, x, c] = (patch[y, x, c] * a + region[y, x, c] * (255 - a) + 127) // 255


def _rgb(v) -> str:
    return " ".join(f"{x:.2f}" for x in v)


def _signed(v) -> str:
    return " ".join(f"{x:+.2f}" for x in v)


SHADING_NAMES = {"phong": "Phong", "gouraud": "Gouraud"}


def readout_text(state: controls.ViewerState, fps: float | None, shown: str | None = None,
                 compiling: str | None = None, view: str = "shaded") -> str:
    """The readout: ``shown`` is the shading the frame has (default: the state's) or the
    name of the program drawing it, ``compiling`` a line (or lines) saying what is being
    compiled meanwhile, or how a --shader reload went, if anything, and ``view`` the
    buffer view the frame shows (named unless it is the shaded image)."""
    fps_text = f"{fps:5.1f} fps" if fps else "  --- fps"
    shown = shown or state.shading
    name = f"{SHADING_NAMES[shown]} [F]" if shown in SHADING_NAMES else shown  # or a --shader program
    lines = [f"{fps_text}  {name}   H: help"]
    if view != "shaded":
        lines.append(f"view: {view} [V]")
    if compiling:
        lines.append(compiling)
    sel = state.selected
    if sel == "shininess":
        lines.append("selected: shininess [KP0]")
    else:
        key = controls.COMPONENTS.index(sel) + 1
        held = "".join(ch for ch in controls.CHANNELS if ch in state.held) or "-"
        lines.append(f"selected: {sel} [KP{key}]  channels: {held}")
        lines.append(f"light {sel}: {_rgb(state.light_colour(sel))}")
        lines.append(f"coefficient: object's {_signed(state.offset(sel))}")
    lines.append(f"shininess: object's x{state.shininess_factor:.3g}")
    return "\n".join(lines)


def help_text() -> str:
    return "\n".join(["Controls (the course report's scheme)"] + [f"{k}\t{v}" for k, v in controls.HELP])


def overlaid(frame: np.ndarray, readout: str | None, help_visible: bool, inspection=None) -> np.ndarray:
    """A window frame (top-down BGRA rows) with the readout in the bottom-left corner (the
    bundled scene's light marker sits top-left), when it is on, the help screen in the
    top-left, and ``inspection`` = (x, y, text), a pixel's history, beside that pixel:
    drawn on a copy (P saves the frame without), or ``frame`` itself when there is
    nothing to draw."""
    if readout is None and not help_visible and inspection is None:
        return frame
    shown = frame.copy()
    draw_texts(rgb_view(shown), readout, help_visible, inspection)
    return shown


def draw_texts(image: np.ndarray, readout: str | None, help_visible: bool, inspection=None) -> None:
    """The texts drawn in place: ``image`` is any top-down (H, W, 3) view,
    e.g. ``frame[..., 2::-1]`` (rgb_view) of a frame in the window's BGRA rows (the viewer's
    display thread draws them so; it must not read the state, which the main thread goes
    on changing)."""
    if readout is not None:
        patch = text_patch(readout)
        blend(image, patch, 6, max(image.shape[0] - patch.shape[0] - 6, 0))
    if help_visible:
        blend(image, text_patch(help_text()), 6, 6)
    if inspection is not None:
        draw_inspection(image, *inspection)


def draw_inspection(image: np.ndarray, x: int, y: int, text: str) -> None:
    """Pixel (x, y)'s history ``text`` beside it, and the pixel marked by two square rings
    round it (the pixel itself left as it is)."""
    for radius, colour in zip((2, 3), MARK):
        ring(image, x, y, radius, colour)
    patch = text_patch(text)
    blend(image, patch, *beside(patch.shape, x, y, image.shape))


def beside(patch_shape, x, y, image_shape) -> tuple:
    """Where a patch beside pixel (x, y) goes: its top-left corner below and right of the
    pixel, or above or left of it where the image has no room."""
    (ph, pw), (h, w) = patch_shape[:2], image_shape[:2]
    left = x + GAP if x + GAP + pw <= w else max(x - GAP - pw, 0)
    top = y + GAP if y + GAP + ph <= h else max(y - GAP - ph, 0)
    return left, top


def ring(image: np.ndarray, x: int, y: int, radius: int, colour) -> None:
    """The square of pixels ``radius`` away from (x, y) (Chebyshev), cropped to the image."""
    h, w = image.shape[:2]
    x0, x1, y0, y1 = max(x - radius, 0), min(x + radius, w - 1), max(y - radius, 0), min(y + radius, h - 1)
    for row in (y - radius, y + radius):
        if 0 <= row < h and x0 <= x1:
            image[row, x0:x1 + 1] = colour
    for col in (x - radius, x + radius):
        if 0 <= col < w and y0 <= y1:
            image[y0:y1 + 1, col] = colour
