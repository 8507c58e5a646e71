"""The pixel pictures: depth, interpolation, normals, texture, lighting, the final image."""

from __future__ import annotations

import numpy as np

from softxenon.stages.canvas import label
from softxenon.stages.context import StageImage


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
    img = label(img, f"depth {lo:.4f} (white) .. {hi:.4f} (black)", "bl")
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


def _debug_stage(ctx, mode_name, filename, title, code, caption, transform_image=None, corner=None):
    from softxenon.shaders.debug import MODES
    img = ctx.debug_render(MODES[mode_name])
    extra = {}
    if transform_image is not None:
        img, extra = transform_image(img)
    if corner:
        img = label(img, corner)
    return StageImage(filename, title, code, caption, img, extra=extra)


def normals(ctx, shared):
    return _debug_stage(
        ctx, "normals", "normals.png", "Normals",
        ["softxenon/transforms.py: normal_matrix", "softxenon/shaders/debug.py: debug_fragment (NORMALS)"],
        "The world-space normal each fragment gets: the vertex normal times the normal matrix (the "
        "inverse-transpose of the model's 3x3, so non-uniform scale keeps it perpendicular), "
        "interpolated perspective-correctly and normalised per pixel, shown as colour N * 0.5 + 0.5: "
        "red +x, green +y (up), blue +z.  Smooth shading comes from these: a crease is a jump in colour.",
        corner="N * 0.5 + 0.5")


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
        transform_image=gamma, corner="sqrt(specular)")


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
