"""``softxenon stages``: one picture per pipeline stage, tied together by an HTML page.

    softxenon stages [SCENE_OR_OBJ] -o DIR [--size WxH] [--shading phong|gouraud]

writes ``DIR/01_model_wireframe.png`` ... ``DIR/17_final.png`` and ``DIR/index.html``.
From Python, :func:`make_stage_images` returns the same pictures as arrays (with their
titles and captions) and :func:`write_stages` writes them.

Every picture is made by the stage functions themselves, never by a copy of them: the
geometry pictures run ``vertex.transform_points``, ``clip.clip_triangles`` and
``setup.setup_triangles`` and draw what they return with Pillow; the pixel pictures run
:class:`softxenon.raster.pipeline.Pipeline` with the one debug shader program of
:mod:`softxenon.shaders.debug` (or the built-in Phong and Gouraud programs), and the
final picture is exactly what ``softxenon render`` makes.
"""

from __future__ import annotations

import html
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from softxenon.errors import SoftxenonError


def configure(parser):
    from softxenon.commands import add_scene_arguments

    add_scene_arguments(parser, output_default="stages")
    for action in parser._actions:  # the shared -o help says "PNG"; here it is a folder
        if action.dest == "output":
            action.metavar = "DIR"
            action.help = "the folder to write the pictures and index.html into (default: stages)"
    parser.add_argument("--quiet", "-q", action="store_true", help="print nothing on success")


def run(args) -> int:
    from softxenon import progress
    from softxenon.commands import scene_from_args

    progress.show_on_terminal(not args.quiet)  # long loads say how far they got
    scene = scene_from_args(args)
    start = time.perf_counter()
    paths = write_stages(scene, args.output)
    if not args.quiet:
        w, h = scene.size
        print(f"wrote {len(paths) - 1} stage pictures and {paths[-1]} ({w}x{h}, "
              f"{time.perf_counter() - start:.1f} s)", file=sys.stderr)
    return 0


# --- what the command makes --------------------------------------------------------------

@dataclass
class StageImage:
    filename: str        # e.g. "04_clip_space.png"
    title: str
    code: list           # where it was computed, e.g. ["softxenon/raster/clip.py: clip_triangles"]
    caption: str         # plain text
    image: np.ndarray    # (H, W, 3) uint8, top row first
    extra: dict = field(default_factory=dict)  # numbers the caption quotes, for tests


def write_stages(scene, directory) -> list[Path]:
    """Write every stage picture and ``index.html`` into ``directory`` (created if its
    parent exists).  Returns the paths written, index.html last."""
    from softxenon.commands import save_png

    directory = Path(directory)
    if not directory.is_dir():
        parent = directory.parent if str(directory.parent) else Path(".")
        if not parent.is_dir():
            raise SoftxenonError(f"{directory}: the folder {parent} does not exist")
        try:
            directory.mkdir()
        except OSError as exc:
            raise SoftxenonError(f"{directory}: cannot create the folder ({exc.strerror})") from None
    stages = make_stage_images(scene)
    paths = [save_png(s.image, directory / s.filename) for s in stages]
    paths.append(_write_text(directory / "index.html", stage_html(stages, scene)))
    return paths


def _write_text(path: Path, text: str) -> Path:
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        raise SoftxenonError(f"{path}: cannot write ({exc.strerror or exc})") from None
    return path


def stage_html(stages, scene) -> str:
    w, h = scene.size
    name = html.escape(str(scene.path.name if scene.path else "scene"))
    parts = [f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>softxenon pipeline stages: {name}</title>
<style>
body {{ font-family: sans-serif; max-width: 60em; margin: 2em auto; padding: 0 1em; background: #f6f6f4; color: #222; }}
figure {{ margin: 2.5em 0; }}
img {{ max-width: 100%; image-rendering: pixelated; border: 1px solid #999; background: #000; }}
figcaption {{ margin-top: .5em; line-height: 1.45; }}
code {{ background: #e6e6e0; padding: 0 .25em; }}
nav a {{ margin-right: .8em; white-space: nowrap; }}
</style></head><body>
<h1>The pipeline, stage by stage</h1>
<p>{name} at {w}x{h}, {html.escape(scene.shading)} shading, drawn by <code>softxenon stages</code>:
one picture per stage, in the order the data flows.  Each caption names the module and
function that computed it; <code>docs/pipeline.md</code> has the math.</p>
<nav>"""]
    for i, s in enumerate(stages, 1):
        parts.append(f'<a href="#{s.filename[:-4]}">{i}. {html.escape(s.title)}</a>')
    parts.append("</nav>")
    for i, s in enumerate(stages, 1):
        code = ", ".join(f"<code>{html.escape(c)}</code>" for c in s.code)
        parts.append(f"""<figure id="{s.filename[:-4]}">
<h2>{i}. {html.escape(s.title)}</h2>
<img src="{s.filename}" alt="{html.escape(s.title)}" width="{s.image.shape[1]}" height="{s.image.shape[0]}">
<figcaption>{html.escape(s.caption)}<br>Computed by {code}.</figcaption>
</figure>""")
    parts.append("</body></html>\n")
    return "\n".join(parts)


# --- drawing helpers ---------------------------------------------------------------------

PALETTE = [(255, 196, 92), (110, 200, 255), (255, 120, 170), (150, 235, 120), (200, 160, 255),
           (255, 150, 90), (120, 240, 220), (240, 240, 140), (255, 110, 110), (170, 190, 255)]
BACKGROUND = (14, 16, 24)
SS = 2  # wireframes are drawn at twice the size and scaled down: smooth lines for free


def _font(size):
    from PIL import ImageFont
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the small bitmap font
        return ImageFont.load_default()


class Canvas:
    """A Pillow image drawn at SS times the size, in output pixel coordinates."""

    def __init__(self, width, height, background=BACKGROUND, image=None):
        from PIL import Image, ImageDraw
        self.width, self.height = width, height
        if image is not None:
            self.img = Image.fromarray(image).resize((width * SS, height * SS), Image.NEAREST)
        else:
            self.img = Image.new("RGB", (width * SS, height * SS), background)
        self.draw = ImageDraw.Draw(self.img, "RGBA")
        self.text_size = max(7, min(14, round(height / 24)))

    def lines(self, segments, colours, width=1.0):
        """segments (K, 2, 2) in pixels; colours (K, 3) or one (r, g, b)."""
        seg = np.asarray(segments, dtype=np.float64) * SS
        one = np.ndim(colours) == 1
        wpx = max(1, round(width * SS))
        for k in range(len(seg)):
            c = colours if one else colours[k]
            self.draw.line([tuple(seg[k, 0]), tuple(seg[k, 1])], fill=tuple(int(x) for x in c), width=wpx)

    def line(self, p, q, colour, width=1.0):
        self.lines([[p, q]], colour, width)

    def polygon(self, points, fill=None, outline=None):
        pts = [(float(x) * SS, float(y) * SS) for x, y in points]
        self.draw.polygon(pts, fill=fill, outline=outline)

    def rect(self, x0, y0, x1, y1, outline, width=1.0):
        self.draw.rectangle([x0 * SS, y0 * SS, x1 * SS, y1 * SS], outline=outline, width=max(1, round(width * SS)))

    def dot(self, p, radius, fill):
        x, y = p[0] * SS, p[1] * SS
        r = radius * SS
        self.draw.ellipse([x - r, y - r, x + r, y + r], fill=fill)

    def text(self, p, s, colour=(235, 235, 235), size=None, anchor="la", box=False):
        font = _font((size or self.text_size) * SS)
        xy = (p[0] * SS, p[1] * SS)
        if box:
            l, t, r, b = self.draw.textbbox(xy, s, font=font, anchor=anchor)
            pad = 2 * SS
            self.draw.rectangle([l - pad, t - pad, r + pad, b + pad], fill=(0, 0, 0, 170))
        self.draw.text(xy, s, fill=colour, font=font, anchor=anchor)

    def image(self) -> np.ndarray:
        return np.asarray(self.img.reduce(SS).convert("RGB"))


def _label(img: np.ndarray, text: str, where="tl") -> np.ndarray:
    """A boxed label in a corner of a rendered picture (drawn at full resolution)."""
    from PIL import Image, ImageDraw
    im = Image.fromarray(img)
    d = ImageDraw.Draw(im, "RGBA")
    font = _font(max(7, min(13, round(max(img.shape[:2]) / 30))))
    x = 4 if where[1] == "l" else img.shape[1] - 4
    y = 4 if where[0] == "t" else img.shape[0] - 4
    anchor = ("l" if where[1] == "l" else "r") + ("a" if where[0] == "t" else "d")
    l, t, r, b = d.textbbox((x, y), text, font=font, anchor=anchor)
    d.rectangle([l - 2, t - 2, r + 2, b + 2], fill=(0, 0, 0, 175))
    d.text((x, y), text, fill=(240, 240, 240), font=font, anchor=anchor)
    return np.asarray(im)


def mesh_edges(indices) -> np.ndarray:
    """The unique undirected edges (E, 2) of a triangle index buffer."""
    tri = np.asarray(indices, dtype=np.int64).reshape(-1, 3)
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    e.sort(axis=1)
    return np.unique(e, axis=0)


def transform(matrix, points) -> np.ndarray:
    """vertex.transform_points on (N, 3) points: (N, 4) homogeneous results."""
    from softxenon.raster.vertex import transform_points
    out = np.empty((len(points), 4), dtype=np.float64)
    transform_points(np.ascontiguousarray(matrix, dtype=np.float64),
                     np.ascontiguousarray(points, dtype=np.float64), out)
    return out


def _shade(base, t):
    """base colour dimmed by t in [0, 1] (1 = full): depth cueing for wireframes."""
    return (np.asarray(base, dtype=np.float64)[None, :] * (0.3 + 0.7 * np.asarray(t)[:, None])).astype(np.int64)


class Fit:
    """An orthographic map from 2-D points to a rectangle of the picture (y up)."""

    def __init__(self, points2d, x0, y0, w, h, margin=0.08):
        p = np.asarray(points2d, dtype=np.float64)
        lo, hi = p.min(axis=0), p.max(axis=0)
        span = np.maximum(hi - lo, 1e-9)
        self.s = min(w * (1 - 2 * margin) / span[0], h * (1 - 2 * margin) / span[1])
        self.sx = self.sy = self.s
        self.c = (lo + hi) / 2
        self.o = np.array([x0 + w / 2, y0 + h / 2])

    def __call__(self, p):
        p = np.asarray(p, dtype=np.float64)
        return np.stack([self.o[0] + (p[..., 0] - self.c[0]) * self.sx,
                         self.o[1] - (p[..., 1] - self.c[1]) * self.sy], axis=-1)


def _wire(canvas, fit, p2, depth, edges, colour):
    """Draw a mesh's edges, far ones first and dimmer; depth: larger = nearer."""
    if len(edges) == 0:
        return
    d = depth[edges].mean(axis=1)
    lo, hi = float(depth.min()), float(depth.max())
    t = (d - lo) / (hi - lo) if hi > lo else np.ones_like(d)
    order = np.argsort(d)
    seg = fit(p2[edges[order]])
    canvas.lines(seg, _shade(colour, t[order]), width=0.5)


def setup_buffers(n_vertices, n_triangles):
    """Output arrays for raster/setup.py: setup_triangles (per vertex, then per triangle)."""
    n_vertices, n_triangles = max(n_vertices, 1), max(n_triangles, 1)
    return [np.zeros((n_vertices, 2), np.int32), np.zeros(n_vertices), np.zeros(n_vertices),
            np.zeros((n_triangles, 3), np.int64), np.zeros((n_triangles, 4), np.int32)]


def clip_draw(mvp, d):
    """The vertex and clip stages on one draw's positions: (clip positions with the new
    vertices appended, the triangles that leave the clip stage, the count of original
    vertices).  Grows the buffers and retries as Pipeline.draw does."""
    from softxenon.raster.clip import clip_triangles

    n = len(d.vertices)
    t = len(d.indices) // 3
    positions = transform(mvp, d.vertices[:, :3])
    cap_v, cap_t = n + 64, t + 64
    while True:
        clip = np.zeros((cap_v, 4))
        clip[:n] = positions
        var = np.zeros((cap_v, 1), np.float32)
        tris = np.zeros((cap_t, 3), np.int64)
        n_tris, _ = clip_triangles(d.indices, n, clip, var, tris)
        if n_tris >= 0:
            return clip, tris[:n_tris], n
        cap_v, cap_t = 2 * cap_v, 2 * cap_t


# --- the scene, prepared once --------------------------------------------------------------

class _Context:
    def __init__(self, scene):
        from softxenon import scene as scenes
        from softxenon.render import Renderer

        self.scene = scene
        self.width, self.height = scene.size
        self.renderer = Renderer()
        self.draws = scenes.prepare(scene, self.renderer.resources)
        cam = scene.camera
        self.view = cam.view_matrix()
        self.projection = cam.projection_matrix(self.width / self.height)
        self.objects = []   # object name -> draws, in order
        names = {}
        for d in self.draws:
            key = d.name.split("/")[0]
            if key not in names:
                names[key] = len(self.objects)
                self.objects.append((key, []))
            self.objects[names[key]][1].append(d)

    def colour_of(self, name):
        for i, (key, _) in enumerate(self.objects):
            if key == name:
                return PALETTE[i % len(PALETTE)]
        return PALETTE[0]

    def uniforms(self, d, projection=None):
        from softxenon.shaders import make_uniforms
        return make_uniforms(d.model, self.view, self.projection if projection is None else projection,
                             self.scene.camera.position, self.scene.light, d.material, d.colour)

    def texture(self, d):
        return self.renderer.texture(d.texture, d.filter)

    def debug_render(self, mode, size=None, marker_unlit=True):
        """The scene through the debug program in one of its modes: an image."""
        from softxenon.raster.pipeline import Pipeline
        from softxenon.shaders import UNLIT
        from softxenon.shaders.debug import DEBUG, debug_uniforms

        w, h = size or (self.width, self.height)
        projection = self.scene.camera.projection_matrix(w / h)
        pipe = Pipeline(w, h)
        pipe.clear(self.scene.background)
        for d in self.draws:
            u = self.uniforms(d, projection)
            if d.unlit and marker_unlit:
                pipe.draw(UNLIT, d.vertices, d.indices, u, self.texture(d))
            else:
                pipe.draw(DEBUG, d.vertices, d.indices, debug_uniforms(u, mode), self.texture(d))
        return pipe.framebuffer.to_image()

    def screen_boxes(self):
        """Each lit object's on-screen box (x0, y0, x1, y1) in image pixels (top-down),
        from its clip coordinates, or None when it is not in front of the camera."""
        boxes = {}
        for name, draws in self.objects:
            if draws[0].unlit:
                continue
            d = draws[0]
            c = transform(self.projection @ self.view @ d.model, d.vertices[:, :3])
            c = c[c[:, 3] > 1e-9]
            if len(c) == 0:
                continue
            x = (c[:, 0] / c[:, 3] + 1) * 0.5 * self.width
            y = (1 - (c[:, 1] / c[:, 3] + 1) * 0.5) * self.height
            box = (max(x.min(), 0), max(y.min(), 0), min(x.max(), self.width), min(y.max(), self.height))
            if box[2] > box[0] and box[3] > box[1]:
                boxes[name] = box
        return boxes

    def focus(self):
        """The object to zoom in on: the largest on-screen area times its specular
        strength (where Gouraud and Phong differ), ignoring backdrops that fill the view."""
        best, best_score = None, 0.0
        for name, (x0, y0, x1, y1) in self.screen_boxes().items():
            area = (x1 - x0) * (y1 - y0)
            if area > 0.5 * self.width * self.height:
                continue
            ks = max(max(d.material.specular) for d in dict(self.objects)[name])
            score = area * (0.05 + ks)
            if score > best_score:
                best, best_score = name, score
        return best

    def focus_by_difference(self, a, b):
        """The object whose on-screen box holds the most pixels that differ visibly (by more
        than 12 levels) between images a and b."""
        d = np.abs(a.astype(np.int64) - b.astype(np.int64)).max(axis=2) > 12
        best, best_sum = None, 0
        for name, (x0, y0, x1, y1) in self.screen_boxes().items():
            if (x1 - x0) * (y1 - y0) > 0.5 * self.width * self.height:
                continue
            total = int(d[int(y0):int(math.ceil(y1)), int(x0):int(math.ceil(x1))].sum())
            if total > best_sum:
                best, best_sum = name, total
        return best or self.focus()

    def zoom_pair(self, render_pair, labels, name=None):
        """Two renders of one object (``name``, default :meth:`focus`), side by side or one
        above the other (whichever shows it larger), rendered at a larger size and cropped
        rather than scaled up.  ``render_pair(size)`` returns two images of that size."""
        W, H = self.width, self.height
        name = name or self.focus()
        boxes = self.screen_boxes()
        x0, y0, x1, y1 = boxes[name] if name else (0, 0, W, H)
        bw, bh = max(x1 - x0, 1.0), max(y1 - y0, 1.0)
        layouts = [((W // 2, H), "side"), ((W, H // 2), "stacked")]
        (pw, ph), layout = max(layouts, key=lambda L: min(L[0][0] / bw, L[0][1] / bh))
        s = min(max(min(pw / bw, ph / bh) * 0.9, 1.0), 4.0)
        size = (max(round(W * s), pw), max(round(H * s), ph))
        a, b = render_pair(size)
        cx, cy = (x0 + x1) / 2 * size[0] / W, (y0 + y1) / 2 * size[1] / H
        left = int(min(max(round(cx - pw / 2), 0), size[0] - pw))
        top = int(min(max(round(cy - ph / 2), 0), size[1] - ph))
        crops = [_label(im[top:top + ph, left:left + pw], text) for im, text in zip((a, b), labels)]
        out = np.zeros((H, W, 3), np.uint8)
        if layout == "side":
            out[:, :pw], out[:, pw:2 * pw] = crops
            out[:, pw - 1:pw + 1] = 255
        else:
            out[:ph], out[ph:2 * ph] = crops
            out[ph - 1:ph + 1] = 255
        return out, dict(focus=name, scale=s, layout=layout)


# --- the stages ------------------------------------------------------------------------------

def make_stage_images(scene) -> list[StageImage]:
    """Every stage picture of ``scene`` (a Scene, at its size and shading), in pipeline order."""
    ctx = _Context(scene)
    makers = [model_space, world_space, view_space, clip_space, screen_triangles, depth_buffer,
              perspective_vs_affine, normals, texture_alone, mip_levels, ambient, diffuse, specular,
              gouraud_vs_phong, final]
    out = []
    shared = {}
    for maker in makers:
        result = maker(ctx, shared)
        out.extend(result if isinstance(result, list) else [result])
    for i, s in enumerate(out, 1):
        s.filename = f"{i:02d}_{s.filename}"
    return out


def model_space(ctx, shared):
    from softxenon.transforms import look_at

    scene, res = ctx.scene, ctx.renderer.resources
    paths = []
    for obj in scene.objects:
        if obj.mesh not in paths:
            paths.append(obj.mesh)
    if scene.light.marker is not None and scene.light.marker not in paths:
        paths.append(scene.light.marker)
    W, H = ctx.width, ctx.height
    n = max(len(paths), 1)
    cols = max(range(1, n + 1), key=lambda c: (min(W / c, H / math.ceil(n / c)), -(math.ceil(n / c) * c - n)))
    rows = math.ceil(n / cols)
    cw, ch = W / cols, H / rows
    canvas = Canvas(W, H)
    inspect = look_at((0.55, 0.45, 1.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))  # an orthographic 3/4 view
    for i, path in enumerate(paths):
        mesh = res.mesh(path)
        pos = mesh.vertices[:, :3].astype(np.float64)
        v = transform(inspect, pos)                     # the mesh's own coordinates, turned
        radius = float(np.linalg.norm(pos, axis=1).max()) if len(pos) else 1.0
        axes = transform(inspect, np.eye(3) * radius * 0.6)
        pts = np.vstack([v[:, :2], [[0.0, 0.0]], axes[:, :2]])
        x0, y0 = (i % cols) * cw, (i // cols) * ch
        fit = Fit(pts, x0, y0 + ch * 0.1, cw, ch * 0.9, margin=0.1)
        _wire(canvas, fit, v[:, :2], v[:, 2], mesh_edges(mesh.indices), (200, 205, 215))
        origin = fit(np.zeros(2))
        for k, (col, name) in enumerate([((255, 80, 80), "x"), ((90, 230, 90), "y"), ((90, 140, 255), "z")]):
            tip = fit(axes[k, :2])
            canvas.line(origin, tip, col, width=1.5)
            canvas.text(tip, name, col, anchor="mm")
        canvas.text((x0 + cw / 2, y0 + 3), path.name, anchor="ma", size=max(9, round(ch / 14)))
        canvas.text((x0 + cw / 2, y0 + ch - 3), f"{len(pos)} v, {len(mesh.indices) // 3} t, r {radius:.2g}",
                    (160, 160, 170), anchor="md", size=max(8, round(ch / 17)))
        if i % cols:
            canvas.line((x0, y0), (x0, y0 + ch), (60, 62, 75))
        if i >= cols:
            canvas.line((x0, y0), (x0 + cw, y0), (60, 62, 75))
    return StageImage(
        "model_wireframe.png", "Model space",
        ["softxenon/obj.py: load_obj", "softxenon/raster/vertex.py: transform_points"],
        f"Every mesh of the scene as its OBJ file stores it, in its own coordinates, before any "
        f"placement: the vertex positions (x y z of the indexed VBO) with the model's own axes at its "
        f"origin, each mesh scaled to fit its cell (r is its radius in model units; v unique vertices, "
        f"t triangles).  Seen from a fixed orthographic 3/4 view; nearer edges are brighter.",
        canvas.image())


def _frustum_world(ctx, depth):
    """The camera's frustum cut at eye distance ``depth``: 8 world-space corners (near 4, far 4),
    from the corners of the NDC cube through the inverse of projection * view."""
    cam = ctx.scene.camera
    from softxenon.transforms import perspective
    P = perspective(cam.fov, ctx.width / ctx.height, cam.near, depth)
    corners = np.array([[x, y, z] for z in (-1, 1) for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1))], np.float64)
    h = transform(np.linalg.inv(P @ ctx.view), corners)
    return h[:, :3] / h[:, 3:4]


FRUSTUM_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]


def _fit_set(ctx, world):
    """Which objects the world and view pictures are framed on: not the backdrops (an object
    more than 4 times the median size, like a starfield quad, is drawn but not framed on)."""
    radii = {name: float(np.ptp(p, axis=0).max()) for name, p in world.items()}
    med = float(np.median(list(radii.values()))) if radii else 1.0
    return [name for name, r in radii.items() if r <= 4 * med] or list(radii)


def _world_points(ctx):
    world, edges = {}, {}
    for name, draws in ctx.objects:
        d = draws[0]
        world[name] = transform(d.model, d.vertices[:, :3])[:, :3]
        edges[name] = mesh_edges(np.concatenate([x.indices for x in draws]))
    return world, edges


def world_space(ctx, shared):
    from softxenon.transforms import look_at

    W, H = ctx.width, ctx.height
    cam = ctx.scene.camera
    world, edges = _world_points(ctx)
    framed = _fit_set(ctx, world)
    # eye distance of the farthest framed object: the frustum is drawn that deep
    fwd = np.subtract(cam.target, cam.position)
    fwd /= np.linalg.norm(fwd)
    depth = max(float(((world[n] - cam.position) @ fwd).max()) for n in framed) * 1.1 if framed else cam.far
    depth = min(max(depth, cam.near * 2), cam.far)
    frustum = _frustum_world(ctx, depth)
    pts = np.vstack([world[n] for n in framed] + [frustum, [cam.position]])
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
    # an observer above, to the right of and behind the camera, looking at the middle
    right = np.cross(fwd, cam.up)
    right /= np.linalg.norm(right)
    eye = centre + right * 1.0 + np.array([0.0, 1.0, 0.0]) * 0.9 - fwd * 0.55
    observer = look_at(eye, centre, (0.0, 1.0, 0.0))
    allv = transform(observer, pts)
    fit = Fit(allv[:, :2], 0, 0, W, H, margin=0.06)
    canvas = Canvas(W, H)
    # the world axes at the origin
    o = transform(observer, np.zeros((1, 3)))[0, :2]
    unit = 0.12 * float(np.ptp(pts, axis=0).max())
    ax = transform(observer, np.eye(3) * unit)
    for k, (col, label) in enumerate([((255, 80, 80), "x"), ((90, 230, 90), "y"), ((90, 140, 255), "z")]):
        canvas.line(fit(o), fit(ax[k, :2]), col, width=1.5)
        canvas.text(fit(ax[k, :2]), label, col, anchor="mm")
    for name, p in world.items():
        v = transform(observer, p)
        _wire(canvas, fit, v[:, :2], v[:, 2], edges[name], ctx.colour_of(name))
    f2 = fit(transform(observer, frustum)[:, :2])
    for a, b in FRUSTUM_EDGES:
        canvas.line(f2[a], f2[b], (255, 255, 255), width=1.0)
    camp = fit(transform(observer, np.array([cam.position]))[0, :2])
    canvas.dot(camp, 3, (255, 255, 255))
    canvas.text((camp[0] + 5, camp[1] + 4), "camera", box=True)
    lp = fit(transform(observer, np.array([ctx.scene.light.position]))[0, :2])
    canvas.dot(lp, 3, (255, 240, 120))
    canvas.text((lp[0] + 5, lp[1] - 4), "light", (255, 240, 120), anchor="ld", box=True)
    for i, name in enumerate(framed[:8]):
        canvas.text((4, 4 + i * (canvas.text_size + 2)), name, ctx.colour_of(name), box=True)
    shared["frustum_depth"] = depth
    return StageImage(
        "world_wireframe.png", "World space",
        ["softxenon/transforms.py: model_matrix", "softxenon/raster/vertex.py: transform_points"],
        f"Every object after its model matrix (model = T * Rz * Ry * Rx * S): one shared world, "
        f"seen by an observer above and behind the scene's camera.  White: the camera's view frustum, "
        f"drawn from the near plane ({cam.near:g}) to {depth:.3g} units (the far plane is at {cam.far:g}); "
        f"the yellow dot is the light; red, green, blue are the world's x, y, z axes.  Framed on the "
        f"objects listed top left; larger backdrops run off the picture.",
        canvas.image())


def view_space(ctx, shared):
    W, H = ctx.width, ctx.height
    cam = ctx.scene.camera
    world, edges = _world_points(ctx)
    view = {name: transform(ctx.view, p)[:, :3] for name, p in world.items()}
    framed = _fit_set(ctx, world)
    depth = shared.get("frustum_depth") or max(-float(view[n][:, 2].min()) for n in framed)
    tan_x = math.tan(math.radians(cam.fov) / 2) * W / H
    # top-down plan: x to the right, -z (the view direction) up the picture
    wedge = np.array([[0.0, 0.0], [-tan_x * depth, depth], [tan_x * depth, depth]])
    pts = np.vstack([np.c_[view[n][:, 0], -view[n][:, 2]] for n in framed] + [wedge])
    fit = Fit(pts, 0, 0, W, H, margin=0.06)
    canvas = Canvas(W, H)
    for name, p in view.items():
        _wire(canvas, fit, np.c_[p[:, 0], -p[:, 2]], p[:, 1], edges[name], ctx.colour_of(name))
    w2 = fit(wedge)
    canvas.line(w2[0], w2[1], (255, 255, 255))
    canvas.line(w2[0], w2[2], (255, 255, 255))
    near = fit(np.array([[-tan_x * cam.near, cam.near], [tan_x * cam.near, cam.near]]))
    canvas.line(near[0], near[1], (255, 255, 255), width=1.5)
    o = w2[0]
    unit = 0.12 * float(np.ptp(pts, axis=0).max()) * fit.s
    canvas.line(o, (o[0] + unit, o[1]), (255, 80, 80), width=1.5)
    canvas.text((o[0] + unit + 3, o[1]), "x", (255, 80, 80), anchor="lm")
    canvas.line(o, (o[0], o[1] - unit), (90, 140, 255), width=1.5)
    canvas.text((o[0] + 3, o[1] - unit), "-z (looking)", (90, 140, 255), anchor="lm")
    canvas.dot(o, 3, (255, 255, 255))
    canvas.text((o[0] - 5, o[1]), "camera (0, 0, 0)", anchor="rm", box=True)
    lv = transform(ctx.view, np.array([ctx.scene.light.position]))[0]
    lp = fit(np.array([lv[0], -lv[2]]))
    canvas.dot(lp, 3, (255, 240, 120))
    canvas.text((lp[0] + 5, lp[1]), "light", (255, 240, 120), anchor="lm", box=True)
    canvas.text((W - 4, 4), "view space, from above (y towards you)", anchor="ra", box=True)
    return StageImage(
        "view_wireframe.png", "View (eye) space",
        ["softxenon/transforms.py: look_at", "softxenon/raster/vertex.py: transform_points"],
        "The same objects after the view matrix (glm's lookAt): now the camera sits at the origin and "
        "looks down its -z axis, with x to its right and y up, so the frustum (white wedge; the short "
        "line near the camera is the near plane) is symmetric about the view direction.  Seen from "
        "above: x across, -z up the picture; brighter edges are higher (larger y).",
        canvas.image())


def clip_space(ctx, shared):
    """Clip stage on the real scene (counts) and, with the near plane pushed through the nearest
    object, a picture of what the stage does when something does cross a plane."""
    from softxenon.raster.clip import outcode
    from softxenon.transforms import perspective

    W, H = ctx.width, ctx.height
    cam = ctx.scene.camera

    def run_clip(projection, d):
        return clip_draw(projection @ ctx.view @ d.model, d)

    real = dict(tris=0, out=0, cut=0, made=0)
    lit = [d for d in ctx.draws if not d.unlit]
    for d in ctx.draws:
        clip, tris, n = run_clip(ctx.projection, d)
        real["tris"] += len(d.indices) // 3
        made = (tris >= n).any(axis=1)
        real["made"] += int(made.sum())
        real["out"] += len(tris)
    # the demonstration near plane: through the middle (in w) of the nearest lit object
    best_w = None
    for d in lit:
        c = transform(ctx.projection @ ctx.view @ d.model, d.vertices[:, :3])
        wv = c[:, 3][c[:, 3] > 0]
        if len(wv) and (best_w is None or np.median(wv) < best_w):
            best_w = float(np.median(wv))
    demo_near = best_w if best_w and best_w > cam.near else cam.near
    P = perspective(cam.fov, W / H, demo_near, cam.far)
    canvas = Canvas(W, H, background=(8, 9, 14))
    span = 1.3  # the picture shows NDC x, y in [-span, span]
    fit = Fit(np.array([[-span, -span], [span, span]]), 0, 0, W, H, margin=0.0)
    fit.sx, fit.sy = W / (2 * span), H / (2 * span)  # NDC's square is the screen's rectangle
    counts = dict(whole=0, cut=0, pieces=0, dropped=0)
    fills, outlines, dropped_lines = [], [], []
    for d in ctx.draws:
        clip, tris, n = run_clip(P, d)
        ndc = clip[:, :2] / np.where(np.abs(clip[:, 3:4]) > 1e-12, clip[:, 3:4], 1e-12)
        tri_in = np.asarray(d.indices, np.int64).reshape(-1, 3)
        codes = np.array([outcode(clip, i) for i in range(n)], np.int64)
        c = codes[tri_in]
        wholly_out = (c[:, 0] & c[:, 1] & c[:, 2]) != 0
        crossing = ((c[:, 0] | c[:, 1] | c[:, 2]) != 0) & ~wholly_out
        counts["dropped"] += int(wholly_out.sum())
        counts["cut"] += int(crossing.sum())
        counts["whole"] += int(((c[:, 0] | c[:, 1] | c[:, 2]) == 0).sum())
        made = (tris >= n).any(axis=1)
        counts["pieces"] += int(made.sum())
        infront = (clip[:n, 3] > 0)
        for t in tri_in[wholly_out]:
            if infront[t].all():
                dropped_lines.append(ndc[t])
        for k, t in enumerate(tris):
            (fills if made[k] else outlines).append(ndc[t])
    grey = (150, 155, 165)
    for tri in outlines:
        p = fit(tri)
        canvas.lines([[p[0], p[1]], [p[1], p[2]], [p[2], p[0]]], grey, width=0.4)
    for tri in dropped_lines:
        p = fit(tri)
        canvas.lines([[p[0], p[1]], [p[1], p[2]], [p[2], p[0]]], (70, 110, 255), width=0.4)
    for tri in fills:
        p = fit(tri)
        canvas.polygon(p, fill=(255, 60, 60, 120), outline=(255, 90, 90, 255))
    box = fit(np.array([[-1.0, 1.0], [1.0, -1.0]]))
    canvas.rect(box[0][0], box[0][1], box[1][0], box[1][1], (255, 255, 255), width=1.5)
    canvas.text((box[0][0] + 3, box[0][1] + 3), "|x|, |y| <= w: the viewport", box=True)
    legend = [((150, 155, 165), f"passed whole: {counts['whole']}"),
              ((255, 110, 110), f"cut by a plane: {counts['cut']} -> {counts['pieces']} new"),
              ((110, 140, 255), f"dropped (all outside one plane): {counts['dropped']}")]
    for i, (col, s) in enumerate(legend):
        canvas.text((4, H - 4 - (len(legend) - 1 - i) * (canvas.text_size + 3)), s, col, anchor="ld", box=True)
    canvas.text((W - 4, 4), f"NDC x/w, y/w; near plane moved to w = {demo_near:.3g}", anchor="ra", box=True)
    shared["clip_counts"] = counts
    return StageImage(
        "clip_space.png", "Clip space and clipping",
        ["softxenon/raster/vertex.py: transform_points", "softxenon/raster/clip.py: clip_triangles",
         "softxenon/raster/clip.py: outcode"],
        f"Clip space after projection * view * model, shown divided by w (NDC): the white box is the "
        f"frustum's side planes, |x| <= w and |y| <= w.  In this scene clip_triangles passes "
        f"{real['out']} of {real['tris']} triangles on and makes {real['made']} by cutting: nothing crosses "
        f"the near plane (w = {cam.near:g}), and the side planes are a guard band {4:g} times the viewport "
        f"(conventions.GUARD_BAND), so triangles poking out sideways are left for the rasterizer's "
        f"bounding box.  To show the stage at work, this picture moves the near plane to w = "
        f"{demo_near:.3g}, through the nearest object: red are the triangles clip_triangles makes from "
        f"the {counts['cut']} it cuts (the open edge is the near plane), blue outlines the "
        f"{counts['dropped']} it drops whole (all in front of the near plane), grey the "
        f"{counts['whole']} it passes on untouched.",
        canvas.image(), extra=dict(real=real, demo=counts, demo_near=demo_near))


def screen_triangles(ctx, shared):
    """Setup: each triangle a flat random colour, through the debug program's FLAT mode,
    plus a zoomed crop that shows the top-left fill rule on a shared edge."""
    from softxenon.raster.pipeline import DrawStats, Pipeline
    from softxenon.raster.setup import CULL_BACK, CULL_NONE, setup_triangles
    from softxenon.shaders.debug import DEBUG, FLAT, debug_uniforms

    W, H = ctx.width, ctx.height
    rng = np.random.default_rng(7)
    total = sum(len(d.indices) // 3 for d in ctx.draws)
    keys = np.unique(rng.integers(0, 1 << 24, size=3 * total + 64))  # unique colours, one per triangle
    keys = keys[(((keys >> 16) & 255) + ((keys >> 8) & 255) + (keys & 255)) > 180]
    keys = rng.permutation(keys)[:total]
    if len(keys) < total:
        raise SoftxenonError("too many triangles for one colour each")
    rgb = np.stack([(keys >> 16) & 255, (keys >> 8) & 255, keys & 255], axis=1).astype(np.float32) / 255
    pipe = Pipeline(W, H)
    pipe.clear(ctx.scene.background)
    first = 0
    stats = DrawStats()
    setup_counts = dict(kept=0, back=0)
    flat = {}  # draw index -> (first triangle id, un-indexed vertices)
    for di, d in enumerate(ctx.draws):
        t = len(d.indices) // 3
        verts = np.ascontiguousarray(d.vertices[d.indices])   # un-indexed: 3 vertices per triangle
        verts[:, 5:8] = np.repeat(rgb[first:first + t], 3, axis=0)  # FLAT reads the colour here
        idx = np.arange(3 * t, dtype=np.uint32)
        s = pipe.draw(DEBUG, verts, idx, debug_uniforms(ctx.uniforms(d), FLAT), ctx.texture(d))
        for f in ("vertices", "triangles_in", "triangles_clipped", "triangles_set_up", "fragments"):
            setattr(stats, f, getattr(stats, f) + getattr(s, f))
        # the same stages by hand, once more with back faces culled, to count them
        clip, tris, n = clip_draw(ctx.projection @ ctx.view @ d.model, d)
        n_tris = len(tris)
        bufs = setup_buffers(len(clip), n_tris)
        kept = setup_triangles(tris, n_tris, clip, W, H, CULL_NONE, *bufs)
        front = setup_triangles(tris, n_tris, clip, W, H, CULL_BACK, *bufs)
        setup_counts["kept"] += kept
        setup_counts["back"] += kept - front
        flat[di] = (first, clip[:n])
        first += t
    image = pipe.framebuffer.to_image()
    # which triangle drew each pixel (framebuffer rows, bottom-up)
    fb = np.rint(pipe.framebuffer.color * 255).astype(np.int64)
    key_img = (fb[..., 0] << 16) | (fb[..., 1] << 8) | fb[..., 2]
    order = np.argsort(keys)
    pos = np.clip(np.searchsorted(keys[order], key_img), 0, len(keys) - 1)
    ids = np.where(keys[order][pos] == key_img, order[pos], -1)

    zoom = max(3, W // 20)
    cw, ch = math.ceil(W / zoom), math.ceil(H / zoom)
    choice = _pick_shared_edge(ctx, flat, ids, cw, ch)
    crop_img, crop_info = _fill_rule_zoom(ctx, choice, ids, image, zoom, cw, ch, rgb, pipe)
    canvas = Canvas(W, H, image=image)
    if choice is not None:
        x0, y0 = choice["crop"]
        canvas.rect(x0 - 0.5, H - y0 - ch - 0.5, x0 + cw + 0.5, H - y0 + 0.5, (255, 255, 255), width=1.5)
        canvas.text((x0 + cw + 3, H - y0 - ch / 2), "zoomed next", anchor="lm", box=True)
    main = StageImage(
        "screen_triangles.png", "Screen space: triangle setup",
        ["softxenon/raster/setup.py: setup_triangles", "softxenon/raster/rasterize.py: draw_triangles",
         "softxenon/shaders/debug.py: debug_fragment (FLAT)"],
        f"Every triangle in one flat random colour, after the perspective divide (x/w, y/w, z/w) and "
        f"the viewport transform to window pixels, snapped to 1/256 pixel.  setup_triangles took "
        f"{stats.triangles_clipped} triangles from the clip stage and set up {stats.triangles_set_up} "
        f"(the rest have zero area after snapping or cover no pixel centre); {setup_counts['back']} of "
        f"them face away from the camera (clockwise on screen) and would be culled with --cull.  "
        f"{stats.fragments} fragments passed the depth test.  The white box is the crop of the next picture.",
        canvas.image(), extra=dict(stats=stats, setup=setup_counts))
    zoomed = StageImage(
        "fill_rule_zoom.png", "Rasterization: the fill rule on a shared edge",
        ["softxenon/raster/rasterize.py: draw_triangles", "softxenon/raster/rasterize.py: top_left_bias"],
        crop_info.pop("caption"), crop_img, extra=crop_info)
    return [main, zoomed]


def _pick_shared_edge(ctx, flat, ids, cw, ch):
    """A long edge shared by two visible triangles, with a crop around its middle that the
    two fill as much as possible."""
    W, H = ctx.width, ctx.height
    best, best_score = None, -1.0
    for di, d in enumerate(ctx.draws):
        if d.unlit:
            continue
        first, clip = flat[di]
        tri = np.asarray(d.indices, np.int64).reshape(-1, 3)
        e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
        owner = np.tile(np.arange(len(tri)), 3)
        e.sort(axis=1)
        key = e[:, 0] * (len(clip) + 1) + e[:, 1]
        o = np.argsort(key, kind="stable")
        same = key[o][1:] == key[o][:-1]
        i1, i2 = o[:-1][same], o[1:][same]
        if len(i1) == 0:
            continue
        a, b = e[i1, 0], e[i1, 1]
        w = clip[:, 3]
        ok = (w[a] > 0) & (w[b] > 0)
        win = np.c_[(clip[:, 0] / np.where(w > 0, w, 1) + 1) * 0.5 * W, (clip[:, 1] / np.where(w > 0, w, 1) + 1) * 0.5 * H]
        length = np.linalg.norm(win[a] - win[b], axis=1) * ok
        cand = np.nonzero(length > 2)[0]
        cand = cand[np.argsort(-length[cand])][:150]
        for k in cand:
            ta, tb = first + owner[i1[k]], first + owner[i2[k]]
            for f in (0.5, 0.35, 0.65, 0.2, 0.8):  # crops centred at points along the edge
                cx, cy = win[a[k]] + f * (win[b[k]] - win[a[k]])
                x0, y0 = int(round(cx - cw / 2)), int(round(cy - ch / 2))
                if x0 < 0 or y0 < 0 or x0 + cw > W or y0 + ch > H:
                    continue
                region = ids[y0:y0 + ch, x0:x0 + cw]
                fa, fb_ = (region == ta).mean(), (region == tb).mean()
                score = min(fa, fb_) * 2 + min(length[k] / math.hypot(cw, ch), 1.0) * 0.5
                if min(fa, fb_) > 0.15 and score > best_score:
                    best_score = score
                    best = dict(draw=di, tris=(owner[i1[k]], owner[i2[k]]), ids=(ta, tb), crop=(x0, y0),
                                edge=(a[k], b[k]))
    return best


def _fill_rule_zoom(ctx, choice, ids, image, zoom, cw, ch, rgb, pipe):
    from softxenon.raster.pipeline import Pipeline
    from softxenon.raster.setup import CULL_NONE, setup_triangles
    from softxenon.shaders.debug import DEBUG, FLAT, debug_uniforms

    W, H = ctx.width, ctx.height
    if choice is None:
        img = np.zeros((H, W, 3), np.uint8)
        return _label(img, "no shared edge big enough on screen"), dict(
            caption="No two visible triangles share an edge long enough to zoom in on at this size.")
    x0, y0 = choice["crop"]
    d = ctx.draws[choice["draw"]]
    tri = np.asarray(d.indices, np.int64).reshape(-1, 3)
    pair = tri[list(choice["tris"])]
    # the two triangles through the real setup stage: their snapped window coordinates
    n = len(d.vertices)
    clip = np.zeros((n, 4))
    clip[:] = transform(ctx.projection @ ctx.view @ d.model, d.vertices[:, :3])
    bufs = setup_buffers(n, 2)
    kept = setup_triangles(pair, 2, clip, W, H, CULL_NONE, *bufs)
    win_xy, vid = bufs[0], bufs[3]
    xy = win_xy[vid[:kept]] / 256.0  # (kept, 3, 2): each triangle's snapped corners
    # each of the two drawn alone, as rasterkit.coverage does: who covers which pixel centre
    alone = Pipeline(W, H)
    masks = []
    for k in range(2):
        alone.clear((0.0, 0.0, 0.0))
        verts = np.ascontiguousarray(d.vertices[pair[k]])
        verts[:, 5:8] = 1.0
        alone.draw(DEBUG, verts, np.arange(3, dtype=np.uint32), debug_uniforms(ctx.uniforms(d), FLAT),
                   ctx.texture(d))
        masks.append(alone.framebuffer.color[..., 0] > 0.5)
    both = int((masks[0] & masks[1]).sum())
    ca, cb = int(masks[0].sum()), int(masks[1].sum())
    crop = image[H - y0 - ch:H - y0, x0:x0 + cw]
    big = np.repeat(np.repeat(crop, zoom, axis=0), zoom, axis=1)
    cv = Canvas(cw * zoom, ch * zoom, image=big)

    def to_px(p):  # window (x, y up) -> zoomed picture
        return ((p[0] - x0) * zoom, (y0 + ch - p[1]) * zoom)

    for i in range(1, cw):
        cv.line((i * zoom, 0), (i * zoom, ch * zoom), (0, 0, 0), width=0.5)
    for j in range(1, ch):
        cv.line((0, j * zoom), (cw * zoom, j * zoom), (0, 0, 0), width=0.5)
    for j in range(ch):
        for i in range(cw):
            px, py = x0 + i, y0 + j
            owner = ids[py, px]
            colour = (255, 255, 255) if owner in choice["ids"] else (110, 110, 110)
            cv.dot(to_px((px + 0.5, py + 0.5)), max(1.0, zoom / 10), colour)
    for k in range(kept):
        p = [to_px(xy[k, m]) for m in range(3)]
        cv.lines([[p[0], p[1]], [p[1], p[2]], [p[2], p[0]]], (0, 0, 0), width=2.5)
        cv.lines([[p[0], p[1]], [p[1], p[2]], [p[2], p[0]]], (255, 255, 255), width=1.0)
    cv.text((4, 4), f"{zoom}x: pixel grid, centres (dots), exact edges (white)", box=True)
    cv.text((4, ch * zoom - 4), f"drawn alone, A covers {ca} and B {cb} pixels: {both} by both",
            anchor="ld", box=True)
    img = cv.image()[:H, :W]
    if img.shape[:2] != (H, W):
        pad = np.zeros((H, W, 3), np.uint8)
        pad[:img.shape[0], :img.shape[1]] = img
        img = pad
    caption = (f"A {cw}x{ch} pixel crop of the previous picture, {zoom} times larger, around an edge two "
               f"triangles (A and B) share.  The rasterizer tests each pixel centre (x + 0.5, y + 0.5) with "
               f"three edge functions computed exactly in integers on the 1/256-pixel grid; a centre "
               f"exactly on an edge belongs to the triangle only if that is a left edge or, in GL's "
               f"y-up window coordinates, a bottom edge (top_left_bias: llvmpipe's rule).  So along the shared edge every centre goes to exactly one of the two: "
               f"drawn alone, A covers {ca} pixels and B {cb}, and {both} pixels are drawn by both - no "
               f"pixel twice, no gap.  White dots are centres A or B drew in the full picture.")
    return img, dict(caption=caption, covered=(ca, cb), overlap=both, crop=(x0, y0, cw, ch), zoom=zoom)


def depth_buffer(ctx, shared):
    final_image, depth = _final(ctx, shared)
    d = depth[::-1]
    covered = d < 1.0
    lo = float(d[covered].min()) if covered.any() else 0.0
    hi = float(d[covered].max()) if covered.any() else 1.0
    g = np.zeros_like(d)
    if hi > lo:
        g = 1.0 - (d - lo) / (hi - lo)
    g[~covered] = 0.0
    img = np.repeat(np.rint(np.clip(g, 0, 1) * 255).astype(np.uint8)[..., None], 3, axis=2)
    img = _label(img, f"depth {lo:.4f} (white) .. {hi:.4f} (black)", "bl")
    cam = ctx.scene.camera
    return StageImage(
        "depth_buffer.png", "The depth buffer",
        ["softxenon/raster/rasterize.py: draw_triangles (depth test)", "softxenon/raster/framebuffer.py: Framebuffer"],
        f"The depth buffer after the final frame: window depth z = z_ndc / 2 + 1/2, interpolated "
        f"linearly in screen space, tested with LESS before the fragment shader runs (early z) and "
        f"written where the fragment wins.  Stretched from the nearest value {lo:.4f} (white) to the "
        f"farthest {hi:.4f} (black); the buffer is cleared to 1.0.  With near = {cam.near:g} and far = "
        f"{cam.far:g}, z_ndc = (f + n)/(f - n) - 2fn / ((f - n) d) crowds everything beyond a few units "
        f"towards 1: depth precision is spent close to the camera.",
        img, extra=dict(lo=lo, hi=hi))


def _difference(a, b, threshold=8):
    d = np.abs(a.astype(np.int64) - b.astype(np.int64)).max(axis=2)
    return int(d.max()), int((d > threshold).sum())


def perspective_vs_affine(ctx, shared):
    from softxenon.shaders.debug import UV_AFFINE, UV_PERSPECTIVE

    a = ctx.debug_render(UV_PERSPECTIVE)
    b = ctx.debug_render(UV_AFFINE)
    peak, differ = _difference(a, b)
    img, info = ctx.zoom_pair(
        lambda size: (ctx.debug_render(UV_PERSPECTIVE, size), ctx.debug_render(UV_AFFINE, size)),
        ["perspective-correct uv", "affine uv"], name=ctx.focus_by_difference(a, b))
    return StageImage(
        "perspective_vs_affine.png", "Perspective-correct against affine interpolation",
        ["softxenon/raster/rasterize.py: draw_triangles", "softxenon/shaders/debug.py: debug_fragment (UV_*)"],
        f"A checkerboard of the interpolated uv ({8} cells per unit), on {info['focus'] or 'the scene'} "
        f"(where the two differ most; rendered {info['scale']:.2g} times larger and cropped).  First: the "
        f"rasterizer's perspective-correct interpolation, a = sum(l_k a_k / w_k) / sum(l_k / w_k).  "
        f"Second: the same uv interpolated with the screen-space barycentrics alone, sum(l_k a_k), as a "
        f"rasterizer without the 1/w terms would: checker lines that are straight on the model bend where "
        f"two triangles meet, most on large triangles that span a range of depths.  Over the whole frame "
        f"{differ} pixels differ by more than 8 levels.",
        img, extra=dict(differ=differ, peak=peak, **info))


def _debug_stage(ctx, mode_name, filename, title, code, caption, transform_image=None, label=None):
    from softxenon.shaders.debug import MODES
    img = ctx.debug_render(MODES[mode_name])
    extra = {}
    if transform_image is not None:
        img, extra = transform_image(img)
    if label:
        img = _label(img, label)
    return StageImage(filename, title, code, caption, img, extra=extra)


def normals(ctx, shared):
    return _debug_stage(
        ctx, "normals", "normals.png", "Normals",
        ["softxenon/transforms.py: normal_matrix", "softxenon/shaders/debug.py: debug_fragment (NORMALS)"],
        "The world-space normal each fragment gets: the vertex normal times the normal matrix (the "
        "inverse-transpose of the model's 3x3, so non-uniform scale keeps it perpendicular), "
        "interpolated perspective-correctly and normalised per pixel, shown as colour N * 0.5 + 0.5: "
        "red +x, green +y (up), blue +z.  Smooth shading comes from these: a crease is a jump in colour.",
        label="N * 0.5 + 0.5")


def texture_alone(ctx, shared):
    return _debug_stage(
        ctx, "texture", "texture.png", "The texture alone",
        ["softxenon/raster/texture.py: texture"],
        "texture(tex, uv) with no lighting: the perspective-correct uv, REPEAT wrapping, and each "
        "object's filter - nearest, bilinear, or trilinear between two mip levels (the default), the "
        "level chosen from the uv derivatives the rasterizer takes across each 2x2 pixel quad.")


def mip_levels(ctx, shared):
    return _debug_stage(
        ctx, "lod", "mip_levels.png", "Texture level of detail",
        ["softxenon/raster/texture.py: level_of_detail", "softxenon/shaders/debug.py: lod_colour"],
        "The mip level each fragment samples: lambda = log2(rho), rho = max(|d(uv)/dx|, |d(uv)/dy|) in "
        "level-0 texels.  Blue is level 0 (also magnification, lambda <= 0), then cyan 1, green 2, yellow 3, "
        "orange 4, red 5 and up, blended by lambda's fraction as trilinear filtering blends the two "
        "levels; grey objects have no mip chain (filter nearest or linear).  Far and steep surfaces "
        "take the smaller levels.")


def ambient(ctx, shared):
    return _debug_stage(
        ctx, "ambient", "ambient.png", "Ambient term alone",
        ["softxenon/shaders/lighting.py: ambient_term"],
        "ambient = La * Ka: the light's ambient colour times the material's ambient coefficient, the "
        "same for every pixel of an object (no direction involved), not multiplied by the texture here. "
        "A backdrop lit only by ambient light (Ka = 1, Kd = Ks = 0) shows as its full colour.")


def diffuse(ctx, shared):
    return _debug_stage(
        ctx, "diffuse", "diffuse.png", "Diffuse term alone",
        ["softxenon/shaders/lighting.py: diffuse_term"],
        "diffuse = Ld * Kd * max(N . L, 0), per pixel: N the interpolated normal, L the unit vector "
        "from the surface to the point light; brightest where the light hits face-on, black where it "
        "comes from behind.  Not multiplied by the texture here.")


def specular(ctx, shared):
    def gamma(img):
        peak = int(img.max())
        out = np.rint(np.sqrt(img.astype(np.float64) / 255.0) * 255).astype(np.uint8)
        return out, dict(peak=peak)
    return _debug_stage(
        ctx, "specular", "specular.png", "Specular term alone",
        ["softxenon/shaders/lighting.py: specular_term"],
        "specular = Ls * Ks * max(R . V, 0)^shininess, R = reflect(-L, N), V towards the camera: a "
        "highlight where the mirrored light direction points at the eye, tighter for a larger "
        "shininess.  Highlights are small, so this picture shows the square root of the term (a gamma "
        "of 2) to make their soft edges visible.",
        transform_image=gamma, label="sqrt(specular)")


def gouraud_vs_phong(ctx, shared):
    from softxenon.shaders import GOURAUD, PHONG

    def pair(size):
        s = ctx.scene.with_options(size=size)
        return ctx.renderer.render(s, program=GOURAUD), ctx.renderer.render(s, program=PHONG)

    g, p = pair(ctx.scene.size)
    peak, differ = _difference(g, p)
    img, info = ctx.zoom_pair(pair, ["Gouraud: lit per vertex", "Phong: lit per pixel"],
                              name=ctx.focus_by_difference(g, p))
    return StageImage(
        "gouraud_vs_phong.png", "Gouraud against Phong",
        ["softxenon/shaders/gouraud.py: gouraud_vertex", "softxenon/shaders/phong.py: phong_fragment",
         "softxenon/shaders/lighting.py: illuminate"],
        f"The same illumination model evaluated in two places, on {info['focus'] or 'the scene'} (where "
        f"the two differ most; rendered {info['scale']:.2g} times larger and cropped).  Gouraud runs it in "
        f"the vertex shader and interpolates the colour, so a highlight that falls between vertices is "
        f"smeared or lost; Phong interpolates the world position and normal and runs it per pixel.  Both "
        f"multiply by the texture per pixel.  The finer a mesh, the closer the two: over the whole frame "
        f"{differ} pixels differ by more than 8 levels (at most {peak}).",
        img, extra=dict(differ=differ, peak=peak, **info))


def _final(ctx, shared):
    if "final" not in shared:
        image = ctx.renderer.render(ctx.scene)
        shared["final"] = (image, ctx.renderer.pipeline.framebuffer.depth.copy())
    return shared["final"]


def final(ctx, shared):
    image, _ = _final(ctx, shared)
    return StageImage(
        "final.png", "The final image",
        ["softxenon/render.py: Renderer.render", f"softxenon/shaders/{ctx.scene.shading}.py",
         "softxenon/raster/framebuffer.py: to_image"],
        f"Everything together, exactly what softxenon render makes at this size: colour = (ambient + "
        f"diffuse + specular) * texture with {ctx.scene.shading.capitalize()} shading, the light's marker "
        f"drawn unlit, the framebuffer clamped to [0, 1], rounded to 8 bits and flipped to top-down rows.",
        image)
