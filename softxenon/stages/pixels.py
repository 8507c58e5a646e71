"""The pixel pictures: depth, interpolation, normals, texture, lighting, the final image."""

from __future__ import annotations

import numpy as np

from softxenon.stages.canvas import label
from softxenon.stages.context import stage_image

VISIBLE = 8  # levels by which two pictures differ visibly


def depth_buffer(ctx, shared):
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


def perspective_vs_affine(ctx, shared):
    from softxenon.shaders.debug import CHECKER, UV_AFFINE, UV_PERSPECTIVE

    a = ctx.debug_render(UV_PERSPECTIVE)
    b = ctx.debug_render(UV_AFFINE)
    peak, differ = _difference(a, b)
    img, info = ctx.zoom_pair(
        lambda size: (ctx.debug_render(UV_PERSPECTIVE, size), ctx.debug_render(UV_AFFINE, size)),
        ["perspective-correct uv", "affine uv"], name=ctx.focus_by_difference(a, b))
    return stage_image("perspective_vs_affine", img, extra=dict(differ=differ, peak=peak, **info),
                       cells=CHECKER, focus=info["focus"] or "the scene", scale=info["scale"], differ=differ,
                       threshold=VISIBLE)


def _debug_stage(ctx, name, mode, transform_image=None, corner=None):
    """Picture ``name``: the scene through one mode of the debug program."""
    from softxenon.shaders.debug import MODES
    img = ctx.debug_render(MODES[mode])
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
    from softxenon.shaders import GOURAUD, PHONG

    def pair(size):
        s = ctx.scene.with_options(size=size)
        return ctx.renderer.render(s, program=GOURAUD), ctx.renderer.render(s, program=PHONG)

    g, p = pair(ctx.scene.size)
    peak, differ = _difference(g, p)
    img, info = ctx.zoom_pair(pair, ["Gouraud: lit per vertex", "Phong: lit per pixel"],
                              name=ctx.focus_by_difference(g, p))
    return stage_image("gouraud_vs_phong", img, extra=dict(differ=differ, peak=peak, **info),
                       focus=info["focus"] or "the scene", scale=info["scale"], differ=differ,
                       threshold=VISIBLE, peak=peak)


def _final(ctx, shared):
    if "final" not in shared:
        image = ctx.renderer.render(ctx.scene)
        shared["final"] = (image, ctx.renderer.pipeline.framebuffer.depth.copy())
    return shared["final"]


def final(ctx, shared):
    image, _ = _final(ctx, shared)
    shading = ctx.scene.shading
    return stage_image("final", image, shading=shading, shading_title=shading.capitalize())
