"""Buffer views: what the pipeline's buffers hold after a frame, as a picture and as values.

    depth      the depth buffer: window depth, white (nearest) to black (farthest pixel)
    normals    the world normal each pixel's fragment got, as colour N * 0.5 + 0.5
    uv         its uv: red = u, green = v (their fractions, as REPEAT samples them)
    mip        the level of detail the texture unit used, a heat map with a legend
    overdraw   how many fragments passed the depth test at each pixel when they were
               drawn (in draw order), a heat map with a legend
    triangles  the triangle that owns each pixel, one colour per triangle
    wireframe  the edges between those triangles, over the shaded image

Where the pipeline keeps a buffer, the view reads it from the same frame ``softxenon
render`` makes: the framebuffer's depth (depth), the tags of the visibility pass
(triangles, wireframe: ``ids``, each triangle's tag, rasterize.py), and pass 1's count
of depth-test passes (overdraw: rasterize_depth with an ``overdraw`` array, a kernel
numba compiles only when this view is asked for).  Normals, uv and the level of detail
are in no buffer: one frame of the debug program's CAPTURE mode (shaders/debug.py) writes
them, as floats, to the pixels its fragments own.

:func:`render_view` gives a :class:`View`: the picture (top-down RGB, as a PNG holds it)
and the values behind it, top row first too (``VALUES`` says what each holds).  Pixels
no fragment reached are BACKGROUND in every picture but the wireframe.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from softxenon.errors import SoftxenonError

# the values of each view (View.values), top row first: what ``softxenon render --raw`` writes
VALUES = {
    "depth": "float32 (H, W): window depth in [0, 1]; 1.0, the cleared value, where nothing was drawn",
    "normals": "float32 (H, W, 3): the unit world normal; NaN where no lit fragment was drawn",
    "uv": "float32 (H, W, 2): the interpolated uv; NaN where no lit fragment was drawn",
    "mip": "float32 (H, W): the level of detail used, lambda clamped to the mip chain (0 without one); NaN where "
           "no lit fragment was drawn",
    "overdraw": "int32 (H, W): fragments that passed the depth test when drawn; 0 where none",
    "triangles": "int32 (H, W): the frame's triangle that owns the pixel, numbered as the rasterizer got them "
                 "(draw by draw, each draw's set-up triangles in order); -1 where none",
    "wireframe": "bool (H, W): True on the edge pixels drawn over the shaded image",
}
NAMES = tuple(VALUES)
CYCLE = ("shaded",) + NAMES  # the viewer's V goes round these

BACKGROUND = (72, 20, 84)   # no fragment there: a dark purple, no view's colour
EDGE, EDGE_ALPHA = (255, 225, 40), 0.7  # the wireframe's lines, blended over the shading
LEGEND_BOX = (0, 0, 0, 170)


@dataclass
class View:
    name: str
    image: np.ndarray    # (H, W, 3) uint8, top row first
    values: np.ndarray   # the buffer behind it, top row first (VALUES)


def render_view(scene, name: str, renderer=None, program=None, cull_back=False, draws=None) -> View:
    """The view ``name`` of one frame of ``scene`` (a Scene at its size), drawn by
    ``renderer`` (a new Renderer if None) with ``program`` (default: the scene's shading;
    normals, uv and mip come from the debug program's own vertex shader, mvp * position)."""
    from softxenon import scene as scenes
    from softxenon.render import Renderer

    if name not in VALUES:
        raise SoftxenonError(f"unknown view {name!r}: use one of {', '.join(NAMES)}")
    renderer = renderer or Renderer()
    draws = scenes.prepare(scene, renderer.resources) if draws is None else draws
    return MAKERS[name](Frame(renderer, scene, program, cull_back, draws))


@dataclass
class Frame:
    """What a view draws: the frame ``softxenon render`` would, and how to draw it."""
    renderer: object
    scene: object
    program: object
    cull_back: bool
    draws: list

    @property
    def pipeline(self):
        """The renderer's pipeline, made or resized to the scene's size first (so that a
        framebuffer set up here is the one the frame is drawn into)."""
        return self.renderer.sized_pipeline(*self.scene.size)

    def shaded(self) -> np.ndarray:
        """The frame, shaded as softxenon render shades it."""
        return self.renderer.render(self.scene, program=self.program, cull_back=self.cull_back, draws=self.draws)

    @property
    def framebuffer(self):
        """The framebuffer the frame was drawn into."""
        return self.pipeline.framebuffer


# --- the views ----------------------------------------------------------------------------

def depth_view(frame: Frame) -> View:
    frame.shaded()
    depth = frame.framebuffer.depth[::-1].copy()
    covered = depth < 1.0  # LESS against the clear value 1.0: a drawn pixel is nearer
    lo, hi = (float(depth[covered].min()), float(depth[covered].max())) if covered.any() else (0.0, 1.0)
    grey = 1.0 - (depth - lo) / (hi - lo) if hi > lo else np.ones_like(depth)
    image = _paint(np.repeat(grey[..., None], 3, axis=2), covered)
    ramp = np.linspace(1.0, 0.0, 24)[:, None].repeat(3, axis=1)
    return View("depth", legend(image, "depth", ramp, {0: f"{lo:.4f}", 23: f"{hi:.4f}"}), depth)


def normals_view(frame: Frame) -> View:
    from softxenon.shaders.debug import CAPTURE_NORMAL
    normals = np.ascontiguousarray(captured(frame)[..., CAPTURE_NORMAL])
    drawn = ~np.isnan(normals[..., 0])
    return View("normals", _paint(normals * 0.5 + 0.5, drawn), normals)


def uv_view(frame: Frame) -> View:
    from softxenon.shaders.debug import CAPTURE_UV
    uv = np.ascontiguousarray(captured(frame)[..., CAPTURE_UV])
    drawn = ~np.isnan(uv[..., 0])
    rgb = np.zeros(uv.shape[:2] + (3,))
    rgb[..., :2] = uv - np.floor(uv)
    return View("uv", _paint(rgb, drawn), uv)


def mip_view(frame: Frame) -> View:
    from softxenon.shaders.debug import CAPTURE_LEVELS, CAPTURE_LOD, LEVEL_RGB
    values = captured(frame)
    lod, levels = values[..., CAPTURE_LOD].copy(), values[..., CAPTURE_LEVELS]
    drawn = ~np.isnan(lod)
    rgb = heat(np.nan_to_num(lod), LEVEL_RGB)
    rgb[levels <= 1] = 0.3  # grey: a texture with no mip chain (nearest or linear)
    top = len(LEVEL_RGB) - 1
    labels = {k: str(k) for k in range(top)} | {top: f"{top}+"}
    image = legend(_paint(rgb, drawn), "mip level (grey: none)", np.array(LEVEL_RGB), labels)
    return View("mip", image, lod)


def overdraw_view(frame: Frame) -> View:
    from softxenon.shaders.debug import LEVEL_RGB
    fb = frame.framebuffer
    fb.overdraw = np.zeros((fb.height, fb.width), np.int32)
    try:
        frame.shaded()  # pass 1 counts; the frame's own picture is not used
        counts = fb.overdraw[::-1].copy()
    finally:
        fb.overdraw = None  # the next frames are drawn without counting
    scale = max(int(counts.max()), len(LEVEL_RGB))  # the ramp's top: 6 and up, or the most
    steps = (len(LEVEL_RGB) - 1) / (scale - 1)
    image = _paint(heat((counts - 1) * steps, LEVEL_RGB), counts > 0)
    ticks = np.unique(np.linspace(1, scale, min(scale, 8)).round().astype(int))
    swatches = heat((ticks - 1) * steps, LEVEL_RGB)
    return View("overdraw", legend(image, "fragments passing", swatches, dict(enumerate(map(str, ticks)))), counts)


def triangles_view(frame: Frame) -> View:
    frame.shaded()
    ids = triangle_ids(frame.framebuffer.ids, [s for _, s in frame.renderer.last_stats])[::-1].copy()
    return View("triangles", _paint(triangle_colours(ids), ids >= 0), ids)


def wireframe_view(frame: Frame) -> View:
    image = frame.shaded()
    ids = triangle_ids(frame.framebuffer.ids, [s for _, s in frame.renderer.last_stats])[::-1]
    edges = np.zeros(ids.shape, bool)
    edges[:, :-1] |= ids[:, :-1] != ids[:, 1:]  # a pixel whose right or lower neighbour
    edges[:-1, :] |= ids[:-1, :] != ids[1:, :]  # has another owner
    image = image.copy()
    image[edges] = np.rint(image[edges] * (1.0 - EDGE_ALPHA) + np.array(EDGE) * EDGE_ALPHA).astype(np.uint8)
    return View("wireframe", image, edges)


MAKERS = {"depth": depth_view, "normals": normals_view, "uv": uv_view, "mip": mip_view,
          "overdraw": overdraw_view, "triangles": triangles_view, "wireframe": wireframe_view}


# --- reading the buffers ------------------------------------------------------------------

def triangle_ids(tags, stats) -> np.ndarray:
    """The frame's triangle number at each pixel of the ids buffer ``tags`` (bottom-up, as
    the framebuffer keeps it), from the frame's DrawStats in draw order: draw k's set-up
    triangle t is number sum(triangles_set_up of the draws before) + t.  -1 where no draw
    of the frame won the pixel (an older frame's tag, or none)."""
    drawn = [s for s in stats if s.triangles_set_up]
    out = np.full(tags.shape, -1, np.int32)
    if not drawn:
        return out
    first = drawn[0].first_tag  # the frame numbers its triangles on from there, draw after draw
    ends = first + np.cumsum([s.triangles_set_up for s in drawn])
    if [s.first_tag for s in drawn[1:]] != ends[:-1].tolist():
        raise ValueError("the draws are not of one frame")
    k = tags.astype(np.int64) - first
    ours = (k >= 0) & (k < ends[-1] - first)
    out[ours] = k[ours]
    return out


CAPTURED = ("normals", "uv", "mip")  # the views drawn with the debug program


def debug_ready(renderer, draws, wait=True) -> bool:
    """Whether the debug program's kernels for ``draws`` are compiled, or in the disk cache.
    If not, they start compiling in worker processes (softxenon.warmup, saying so), and
    with ``wait`` this returns when they are done."""
    from softxenon.shaders.debug import DEBUG

    renderer.warm_up([DEBUG], draws)  # nothing when the cache has them or a warm-up tried
    if wait:
        for w in renderer.warmups:
            w.wait([DEBUG.name])
    return renderer.ready(DEBUG, draws)


def captured(frame: Frame) -> np.ndarray:
    """One frame of the debug program in CAPTURE mode: float32 (H, W, CAPTURE_FLOATS), top
    row first, NaN where no fragment wrote.  The light's marker is drawn unlit, as in the
    shaded frame: it hides what is behind it and writes nothing."""
    from softxenon.raster.setup import CULL_BACK, CULL_NONE
    from softxenon.shaders import UNLIT, make_uniforms
    from softxenon.shaders.debug import CAPTURE, CAPTURE_FLOATS, DEBUG, debug_uniforms

    debug_ready(frame.renderer, frame.draws)
    scene, pipe = frame.scene, frame.pipeline
    w, h = scene.size
    values = np.full((h, w, CAPTURE_FLOATS), np.nan, np.float32)
    cam = scene.camera
    view, projection = cam.view_matrix(), cam.projection_matrix(w / h)
    pipe.clear(scene.background)
    for d in frame.draws:
        u = make_uniforms(d.model, view, projection, cam.position, scene.light, d.material, d.colour)
        program, u = (UNLIT, u) if d.unlit else (DEBUG, debug_uniforms(u, CAPTURE, values))
        pipe.queue(program, d.vertices, d.indices, u, frame.renderer.texture(d.texture, d.filter),
                   CULL_BACK if frame.cull_back else CULL_NONE)
    pipe.resolve()
    return values[::-1]


# --- in the viewer -------------------------------------------------------------------------

def next_view(name: str) -> str:
    """The view after ``name`` in the viewer's round (V): shaded, depth, ..., shaded."""
    return CYCLE[(CYCLE.index(name) + 1) % len(CYCLE)] if name in CYCLE else CYCLE[0]


class ViewerViews:
    """The views as the viewer shows them.  A view drawn with the debug program is shown
    once its kernels are compiled (in worker processes, the first time); until then the
    frames keep the view they had."""

    def __init__(self, renderer, draws):
        self.renderer, self.draws = renderer, draws
        self.shown = "shaded"   # the view the frames have
        self._ready = False     # the debug program is compiled
        self._since = None      # when the wanted view started to wait

    def choose(self, wanted: str, now: float) -> str | None:
        """Show ``wanted`` if it can be drawn now; else a readout line saying what compiles."""
        if wanted in CAPTURED and not self._ready:
            self._ready = debug_ready(self.renderer, self.draws, wait=False)
        if wanted not in CAPTURED or self._ready:
            self.shown, self._since = wanted, None
            return None
        self._since = self._since or now
        return f"compiling the {wanted} view... {now - self._since:.0f} s"

    def frame_bgra(self, scene, program) -> np.ndarray:
        """A frame of the shown view, as the window takes it (top-down BGRA rows)."""
        from softxenon.viewer.window import window_pixels

        if self.shown == "shaded":
            return self.renderer.render_bgra(scene, program=program, draws=self.draws)
        return window_pixels(render_view(scene, self.shown, self.renderer, program, draws=self.draws).image)


# --- colours ------------------------------------------------------------------------------

def heat(t, stops) -> np.ndarray:
    """Colours (..., 3) in [0, 1] along the ramp ``stops`` (K colours): t = 0 is the first,
    K - 1 the last (and beyond), blended linearly in between."""
    stops = np.asarray(stops, np.float64)
    at = np.arange(len(stops))
    t = np.asarray(t, np.float32)
    return np.stack([np.interp(t, at, stops[:, c]).astype(np.float32) for c in range(3)], axis=-1)


def triangle_colours(ids) -> np.ndarray:
    """One colour per triangle id, (..., 3) in [0, 1]: a multiplicative hash of the id, so
    neighbours (consecutive ids) differ; each channel in [0.25, 1], never dark."""
    h = (np.asarray(ids, np.int64) * 2654435761) & 0xFFFFFFFF
    rgb = np.stack([(h >> 24) & 255, (h >> 16) & 255, (h >> 8) & 255], axis=-1)
    return 0.25 + 0.75 * rgb / 255.0


def _paint(rgb, drawn) -> np.ndarray:
    """Colours in [0, 1] as a uint8 picture, BACKGROUND where not ``drawn``."""
    image = np.rint(np.clip(np.nan_to_num(rgb), 0.0, 1.0) * 255.0).astype(np.uint8)
    image[~drawn] = BACKGROUND
    return image


def legend(image, title, swatches, labels) -> np.ndarray:
    """``image`` with a legend in its top-right corner (clear of the viewer's readout, bottom
    left): ``title`` over a row of colour ``swatches`` (K, 3) in [0, 1], and under swatch k
    the text ``labels[k]``.  Left out of a picture too small to hold it in its top right
    (less than about 160x120): it would hide the picture."""
    from PIL import Image, ImageDraw

    from softxenon.stages.canvas import _font

    h, w = image.shape[:2]
    font = _font(max(8, min(13, round(h / 26))))
    k = len(swatches)
    size = max(3, min(18, (w // 3) // k))  # a swatch's width; as high as the text
    tall = round(font.size * 0.9)
    pad = 3
    im = Image.fromarray(image)
    d = ImageDraw.Draw(im, "RGBA")
    title_w = d.textlength(title, font=font)
    label_w = max(d.textlength(text, font=font) for text in labels.values())
    box_w, box_h = int(max(k * size + label_w, title_w)) + 2 * pad, 3 * tall + 3 * pad
    if box_w > 0.6 * w or box_h > 0.3 * h:
        return image
    x0, y0 = w - box_w - 4, 4
    d.rectangle([x0, y0, x0 + box_w, y0 + box_h], fill=LEGEND_BOX)
    d.text((x0 + pad, y0 + pad), title, fill=(240, 240, 240), font=font)
    bx, by = x0 + pad + label_w / 2, y0 + pad + tall + pad
    for i, c in enumerate(np.rint(np.asarray(swatches) * 255).astype(int)):
        d.rectangle([bx + i * size, by, bx + (i + 1) * size - 1, by + tall - 1], fill=tuple(c))
    for i, text in labels.items():
        d.text((bx + (i + 0.5) * size, by + tall + 1), text, fill=(240, 240, 240), font=font, anchor="ma")
    return np.asarray(im)
