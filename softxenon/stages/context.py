"""The scene prepared once for every picture, and the stage calls the pictures share."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from softxenon.stages.canvas import PALETTE, label
from softxenon.stages.captions import CAPTIONS


@dataclass
class StageImage:
    filename: str        # e.g. "04_clip_space.png"
    title: str
    code: list           # where it was computed, e.g. ["softxenon/raster/clip.py: clip_triangles"]
    caption: str         # plain text
    image: np.ndarray    # (H, W, 3) uint8, top row first
    extra: dict = field(default_factory=dict)  # numbers the caption quotes, for tests


def stage_image(name, image, extra=None, text=None, **values) -> StageImage:
    """The picture ``name`` with its title, code and caption from captions.CAPTIONS, the
    placeholders filled from ``values``; ``text`` replaces the caption's own text."""
    words = CAPTIONS[name]
    caption = words.caption(**values) if text is None else text
    return StageImage(name + ".png", words.title, words.code_names(**values), caption, image,
                      extra={} if extra is None else extra)


def transform(matrix, points) -> np.ndarray:
    """vertex.transform_points on (N, 3) points: (N, 4) homogeneous results."""
    from softxenon.raster.vertex import transform_points
    out = np.empty((len(points), 4), dtype=np.float64)
    transform_points(np.ascontiguousarray(matrix, dtype=np.float64),
                     np.ascontiguousarray(points, dtype=np.float64), out)
    return out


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


class Context:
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
        crops = [label(im[top:top + ph, left:left + pw], text) for im, text in zip((a, b), labels)]
        out = np.zeros((H, W, 3), np.uint8)
        if layout == "side":
            out[:, :pw], out[:, pw:2 * pw] = crops
            out[:, pw - 1:pw + 1] = 255
        else:
            out[:ph], out[ph:2 * ph] = crops
            out[ph - 1:ph + 1] = 255
        return out, dict(focus=name, scale=s, layout=layout)

