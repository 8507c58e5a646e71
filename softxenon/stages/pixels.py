"""The pixel pictures: depth, interpolation, normals, texture, lighting, the final image, and
the buffer views of the final frame."""

from __future__ import annotations

import math

import numpy as np

from softxenon.stages.canvas import label
from softxenon.stages.context import object_points, stage_image

VISIBLE = 8  # levels by which two pictures differ visibly


def depth_buffer(ctx, shared):
    """The final frame's depth buffer, stretched between its nearest and farthest values."""
    _, depth = _final(ctx, shared)
    d = depth[::-1]
    covered = d < 1.0
    lo = float(d[covered].min()) if covered.any() else 0.0
    hi = float(d[covered].max()) if covered.any() else 1.0
    g = np.zeros_like(d)
    if hi > lo:
        g = 1.0 - (d - lo) / (hi - lo)
    g[~covered] = 0.0
    img = np.repeat(np.rint(np.clip(g, 0, 1) * 255).astype(np.uint8)[..., None], 3, axis=2)
    img = label(img, f"depth {lo:.4f} (white) .. {hi:.4f} (black)", "bl")
    cam = ctx.scene.camera
    return stage_image("depth_buffer", img, extra=dict(lo=lo, hi=hi), lo=lo, hi=hi, near=cam.near, far=cam.far)


def _difference(a, b):
    """The largest difference between two images, and how many pixels differ visibly."""
    d = np.abs(a.astype(np.int64) - b.astype(np.int64)).max(axis=2)
    return int(d.max()), int((d > VISIBLE).sum())


def _compared(ctx, name, render_pair, labels, **values):
    """Picture ``name``: two renders of the scene, ``render_pair(size)``, zoomed in on the
    object where they differ most, with how much they differ over the whole frame."""
    a, b = render_pair(ctx.scene.size)
    peak, differ = _difference(a, b)
    img, info = zoom_pair(ctx, render_pair, labels, focus_by_difference(ctx, a, b))
    return stage_image(name, img, extra=dict(differ=differ, peak=peak, **info), focus=info["focus"] or "the scene",
                       scale=info["scale"], differ=differ, peak=peak, threshold=VISIBLE, **values)


def perspective_vs_affine(ctx, shared):
    """A uv checkerboard interpolated perspective-correctly and affinely."""
    from softxenon.shaders.debug import CHECKER, UV_AFFINE, UV_PERSPECTIVE

    def pair(size):
        return debug_render(ctx, UV_PERSPECTIVE, size), debug_render(ctx, UV_AFFINE, size)

    return _compared(ctx, "perspective_vs_affine", pair, ["perspective-correct uv", "affine uv"], cells=CHECKER)


def _debug_stage(ctx, name, mode, transform_image=None, corner=None):
    """Picture ``name``: the scene through one mode of the debug program."""
    from softxenon.shaders.debug import MODES
    img = debug_render(ctx, MODES[mode])
    extra = {}
    if transform_image is not None:
        img, extra = transform_image(img)
    if corner:
        img = label(img, corner)
    return stage_image(name, img, extra=extra)


def normals(ctx, shared):
    return _debug_stage(ctx, "normals", "normals", corner="N * 0.5 + 0.5")


def texture_alone(ctx, shared):
    return _debug_stage(ctx, "texture", "texture")


def mip_levels(ctx, shared):
    return _debug_stage(ctx, "mip_levels", "lod")


def ambient(ctx, shared):
    return _debug_stage(ctx, "ambient", "ambient")


def diffuse(ctx, shared):
    return _debug_stage(ctx, "diffuse", "diffuse")


def specular(ctx, shared):
    def gamma(img):
        peak = int(img.max())
        out = np.rint(np.sqrt(img.astype(np.float64) / 255.0) * 255).astype(np.uint8)
        return out, dict(peak=peak)
    return _debug_stage(ctx, "specular", "specular", transform_image=gamma, corner="sqrt(specular)")


def gouraud_vs_phong(ctx, shared):
    """The scene lit per vertex and per pixel."""
    from softxenon.shaders import GOURAUD, PHONG

    def pair(size):
        s = ctx.scene.with_options(size=size)
        return ctx.renderer.render(s, program=GOURAUD), ctx.renderer.render(s, program=PHONG)

    return _compared(ctx, "gouraud_vs_phong", pair, ["Gouraud: lit per vertex", "Phong: lit per pixel"])


def _final(ctx, shared):
    """The final frame, rendered once: its image and its depth buffer."""
    if "final" not in shared:
        image = ctx.renderer.render(ctx.scene)
        shared["final"] = (image, ctx.renderer.pipeline.framebuffer.depth.copy())
    return shared["final"]


def final(ctx, shared):
    """Exactly what softxenon render makes."""
    image, _ = _final(ctx, shared)
    shading = ctx.scene.shading
    return stage_image("final", image, shading=shading, shading_title=shading.capitalize())


# --- the scene through the debug program, and zooming in on one object --------------------

def debug_render(ctx, mode, size=None):
    """The scene through the debug program in one of its modes (the light's marker unlit):
    an image of ``size``, default the scene's."""
    from softxenon.raster.pipeline import Pipeline
    from softxenon.shaders import UNLIT
    from softxenon.shaders.debug import DEBUG, debug_uniforms

    w, h = size or (ctx.width, ctx.height)
    projection = ctx.scene.camera.projection_matrix(w / h)
    pipe = Pipeline(w, h)
    pipe.clear(ctx.scene.background)
    for d in ctx.draws:
        u = ctx.uniforms(d, projection)
        if d.unlit:
            pipe.draw(UNLIT, d.vertices, d.indices, u, ctx.texture(d))
        else:
            pipe.draw(DEBUG, d.vertices, d.indices, debug_uniforms(u, mode), ctx.texture(d))
    return pipe.framebuffer.to_image()


def screen_boxes(ctx):
    """Each lit object's on-screen box (x0, y0, x1, y1) in image pixels (top-down), from its
    clip coordinates; not the objects behind the camera, nor backdrops that fill half the view."""
    W, H = ctx.width, ctx.height
    boxes = {}
    for name, draws in ctx.objects:
        if draws[0].unlit:
            continue
        c = object_points(draws, ctx.projection @ ctx.view)
        c = c[c[:, 3] > 1e-9]
        if len(c) == 0:
            continue
        x = (c[:, 0] / c[:, 3] + 1) * 0.5 * W
        y = (1 - (c[:, 1] / c[:, 3] + 1) * 0.5) * H
        x0, y0, x1, y1 = max(x.min(), 0), max(y.min(), 0), min(x.max(), W), min(y.max(), H)
        if x1 > x0 and y1 > y0 and (x1 - x0) * (y1 - y0) <= 0.5 * W * H:
            boxes[name] = (x0, y0, x1, y1)
    return boxes


def focus(ctx):
    """The object to zoom in on: the largest on-screen area times its specular strength
    (where Gouraud and Phong differ)."""
    best, best_score = None, 0.0
    for name, (x0, y0, x1, y1) in screen_boxes(ctx).items():
        ks = max(max(d.material.specular) for d in dict(ctx.objects)[name])
        score = (x1 - x0) * (y1 - y0) * (0.05 + ks)
        if score > best_score:
            best, best_score = name, score
    return best


def focus_by_difference(ctx, a, b):
    """The object whose on-screen box holds the most pixels that differ clearly (by more
    than 12 levels) between images a and b; :func:`focus` where none do."""
    d = np.abs(a.astype(np.int64) - b.astype(np.int64)).max(axis=2) > 12
    best, best_sum = None, 0
    for name, (x0, y0, x1, y1) in screen_boxes(ctx).items():
        total = int(d[int(y0):int(math.ceil(y1)), int(x0):int(math.ceil(x1))].sum())
        if total > best_sum:
            best, best_sum = name, total
    return best or focus(ctx)


def zoom_pair(ctx, render_pair, labels, name):
    """Two renders of object ``name`` (None: the whole frame), side by side or one above the
    other (whichever shows it larger), rendered at a larger size and cropped rather than
    scaled up.  ``render_pair(size)`` returns two images of that size."""
    W, H = ctx.width, ctx.height
    x0, y0, x1, y1 = screen_boxes(ctx)[name] if name else (0, 0, W, H)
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


# --- the buffer views (softxenon/views.py) ------------------------------------------------

def buffer_views(ctx, shared):
    """Every buffer view of the frame, as softxenon render --view draws it."""
    from softxenon import views

    out = []
    for name in views.NAMES:
        v = views.render_view(ctx.scene, name, ctx.renderer, draws=ctx.draws)
        out.append(stage_image(f"buffer_{name}", v.image, extra={"values": v.values}, **_view_numbers(ctx, v)))
    return out


def _view_numbers(ctx, v) -> dict:
    """The numbers a view's caption quotes."""
    values = v.values
    if v.name == "depth":
        covered = values[values < 1.0]
        return dict(lo=float(covered.min()), hi=float(covered.max())) if covered.size else dict(lo=0.0, hi=1.0)
    if v.name == "mip":
        return dict(top=float(np.max(values[~np.isnan(values)], initial=0.0)))
    if v.name == "overdraw":
        covered = values[values > 0]
        return dict(most=int(values.max()), mean=float(covered.mean()) if covered.size else 0.0)
    if v.name == "triangles":
        return dict(owners=len(np.unique(values[values >= 0])),
                    set_up=sum(s.triangles_set_up for _, s in ctx.renderer.last_stats))
    return {}
