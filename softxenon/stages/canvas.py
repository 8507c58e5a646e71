"""Drawing on the pictures: a supersampled Pillow canvas, corner labels, wireframes."""

from __future__ import annotations

import numpy as np

# one colour per object, in the order the scene lists them
PALETTE = [(255, 196, 92), (110, 200, 255), (255, 120, 170), (150, 235, 120), (200, 160, 255),
           (255, 150, 90), (120, 240, 220), (240, 240, 140), (255, 110, 110), (170, 190, 255)]
BACKGROUND = (14, 16, 24)  # of the wireframe pictures
# the axes x, y, z: red, green, blue
AXES = [((255, 80, 80), "x"), ((90, 230, 90), "y"), ((90, 140, 255), "z")]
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

    def triangle(self, p, colour, width=1.0):
        """The outline of a triangle's three corners ``p``."""
        self.lines([[p[0], p[1]], [p[1], p[2]], [p[2], p[0]]], colour, width)

    def axes(self, origin, tips):
        """Red, green and blue arrows from ``origin`` to ``tips`` (3, 2), named x, y, z."""
        for tip, (colour, name) in zip(tips, AXES):
            self.line(origin, tip, colour, width=1.5)
            self.text(tip, name, colour, anchor="mm")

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


def label(img: np.ndarray, text: str, where="tl") -> np.ndarray:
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


def triangle_edges(indices) -> np.ndarray:
    """The three edges of every triangle of an index buffer, (3T, 2), each with its smaller
    vertex first: row k is an edge of triangle k % T."""
    tri = np.asarray(indices, dtype=np.int64).reshape(-1, 3)
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    e.sort(axis=1)
    return e


def mesh_edges(indices) -> np.ndarray:
    """The unique undirected edges (E, 2) of a triangle index buffer."""
    return np.unique(triangle_edges(indices), axis=0)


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


def wire(canvas, fit, p2, depth, edges, colour):
    """Draw a mesh's edges, far ones first and dimmer; depth: larger = nearer."""
    if len(edges) == 0:
        return
    d = depth[edges].mean(axis=1)
    lo, hi = float(depth.min()), float(depth.max())
    t = (d - lo) / (hi - lo) if hi > lo else np.ones_like(d)
    order = np.argsort(d)
    seg = fit(p2[edges[order]])
    canvas.lines(seg, _shade(colour, t[order]), width=0.5)


