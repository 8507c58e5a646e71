"""One shader program that shows one thing at a time, for ``softxenon stages``.

Its fragment shader picks a view by ``u.mode``, a field the ordinary Uniforms do not
have (:data:`DebugUniforms` is Uniforms plus ``mode``).  One program for every view means
one numba compile instead of nine.

    FLAT            the vertex's raw normal attribute as a colour: ``softxenon stages``
                    un-indexes a mesh and stores one colour per triangle there
    NORMALS         the interpolated world-space normal, N * 0.5 + 0.5
    TEXTURE         texture(tex, uv) alone, no lighting
    LOD             the mip level of detail lambda the texture unit computes, as a colour
    AMBIENT         ambient_term(u) alone               (shaders/lighting.py)
    DIFFUSE         diffuse_term(N, L, u) alone
    SPECULAR        specular_term(N, L, V, u) alone
    UV_PERSPECTIVE  a checkerboard of the perspective-correct uv
    UV_AFFINE       the same checkerboard of uv interpolated linearly in screen space
    CAPTURE         no colour (black): each fragment writes its normal, uv and level of
                    detail, as floats, to its pixel of ``u.capture`` (the buffer views,
                    softxenon/views.py), as GLSL's imageStore(image, gl_FragCoord.xy, ...)

The varyings: uv, world_pos, normal (world), uv_w = uv * w_clip, w = w_clip, flat, the
raw normal attribute, and clip_xy, the clip position's x and y.

The affine view uses the rasterizer as it is: it interpolates every varying a as
sum(l_k a_k / w_k) / sum(l_k / w_k).  For a = uv * w that is sum(l_k uv_k) / sum(l_k / w_k)
and for a = w it is 1 / sum(l_k / w_k), so their quotient is sum(l_k uv_k): uv
interpolated with the screen-space barycentrics, i.e. without perspective correction.
CAPTURE finds its pixel the same way: clip_xy / w is sum(l_k xy_k / w_k), the pixel
centre's normalised device coordinates (gl_FragCoord, up to the 1/256-pixel snapping).
"""

import math
from collections import namedtuple

import numpy as np

from softxenon.raster.texture import level_of_detail
from softxenon.shaders import ShaderProgram, Uniforms, varyings
from softxenon.shaders.glsl import (clamp, mat3_mul, mat4_mul, mix, normal_of, normalize, njit, position_of,
                                    texture, uv_of)
from softxenon.shaders.lighting import ambient_term, diffuse_term, light_direction, specular_term, view_direction

FLAT, NORMALS, TEXTURE, LOD, AMBIENT, DIFFUSE, SPECULAR, UV_PERSPECTIVE, UV_AFFINE, CAPTURE = range(10)
MODES = {"flat": FLAT, "normals": NORMALS, "texture": TEXTURE, "lod": LOD, "ambient": AMBIENT,
         "diffuse": DIFFUSE, "specular": SPECULAR, "uv_perspective": UV_PERSPECTIVE, "uv_affine": UV_AFFINE,
         "capture": CAPTURE}

DebugUniforms = namedtuple("DebugUniforms", Uniforms._fields + ("mode", "capture"))

Varyings = varyings(uv=2, world_pos=3, normal=3, uv_w=2, w=1, flat=3, clip_xy=2)
CHECKER = 8.0  # checkerboard cells per unit of uv

# what CAPTURE writes per pixel, float32: the unit world normal, the uv, the level of detail
# the texture unit uses (lod_fixed: lambda clamped to the mip chain), the chain's levels
CAPTURE_NORMAL, CAPTURE_UV, CAPTURE_LOD, CAPTURE_LEVELS = slice(0, 3), slice(3, 5), 5, 6
CAPTURE_FLOATS = 7
NO_CAPTURE = np.zeros((1, 1, CAPTURE_FLOATS), np.float32)  # for the other modes: never written


def debug_uniforms(u, mode, capture=None):
    """The Uniforms ``u`` with the view ``mode`` (one of the constants above) added and, for
    CAPTURE, the float32 (H, W, CAPTURE_FLOATS) array its fragments write, row 0 the bottom."""
    return DebugUniforms(*u, mode=int(mode), capture=NO_CAPTURE if capture is None else capture)


def debug_vertex(vertex, u):
    position = position_of(vertex)
    world = mat4_mul(u.model, position)
    clip = mat4_mul(u.mvp, position)
    s, t = uv_of(vertex)
    w = clip[3]
    out = Varyings(uv=(s, t),                       # perspective-correct (mip levels use it)
                   world_pos=(world[0], world[1], world[2]),
                   normal=mat3_mul(u.normal_matrix, normal_of(vertex)),
                   uv_w=(s * w, t * w), w=(w,),     # for the affine view, see above
                   flat=normal_of(vertex),          # FLAT: a colour stored in the attribute
                   clip_xy=(clip[0], clip[1]))      # CAPTURE: the fragment's pixel, see above
    return clip, out


@njit(cache=True)
def uv_checker(s, t):
    """A checkerboard of CHECKER x CHECKER cells per uv unit, tinted red by u, green by v."""
    # np.floor stays a float; numba's math.floor is an int64 and overflows for a huge uv
    cell = (np.floor(s * CHECKER) + np.floor(t * CHECKER)) % 2.0
    fs = s - np.floor(s)
    ft = t - np.floor(t)
    base = 0.3 + 0.7 * cell
    return (base * (0.35 + 0.65 * fs), base * (0.35 + 0.65 * ft), base * 0.55)


# one colour per mip level: 0 blue, 1 cyan, 2 green, 3 yellow, 4 orange, 5 and up red (the
# buffer views, softxenon/views.py, use them as the ramp of their heat maps)
LEVEL_RGB = ((0.15, 0.3, 0.95), (0.1, 0.8, 0.9), (0.2, 0.85, 0.25), (0.95, 0.9, 0.2), (1.0, 0.55, 0.1),
             (0.9, 0.15, 0.15))


@njit(cache=True)
def level_rgb(level):
    """The colour of mip level ``level`` (LEVEL_RGB)."""
    return LEVEL_RGB[min(max(level, 0), len(LEVEL_RGB) - 1)]


@njit(cache=True)
def lod_colour(lod, levels):
    """The level of detail as colour: level floor(lod) blended towards the next by its
    fraction, as trilinear filtering blends them; grey for a texture with no mip chain."""
    if levels <= 1.0:
        return (0.3, 0.3, 0.3)
    lod = clamp(lod, 0.0, levels - 1.0)
    level = int(math.floor(lod))
    return mix(level_rgb(level), level_rgb(level + 1), lod - level)


@njit(cache=True)
def store_fragment(capture, x_ndc, y_ndc, N, s, t, lod, levels):
    """CAPTURE: one fragment's values into its pixel of ``capture``, the pixel whose centre
    is at (x_ndc, y_ndc); nothing outside the array (a NaN position included)."""
    h, w = capture.shape[0], capture.shape[1]
    x = (x_ndc + 1.0) * 0.5 * w
    y = (y_ndc + 1.0) * 0.5 * h
    if not (0.0 <= x < w and 0.0 <= y < h):
        return
    pixel = capture[int(y), int(x)]
    pixel[0], pixel[1], pixel[2] = N[0], N[1], N[2]
    pixel[3], pixel[4] = s, t
    pixel[5], pixel[6] = lod, levels


def debug_fragment(v, duv, u, tex):
    mode = u.mode
    if mode == FLAT:
        return (float(v.flat[0]), float(v.flat[1]), float(v.flat[2]))
    if mode == TEXTURE:
        r, g, b = texture(tex, v.uv, duv)
        return (float(r), float(g), float(b))
    if mode == LOD:
        return lod_colour(level_of_detail(tex, duv), float(tex.offsets.shape[0]))
    if mode == UV_PERSPECTIVE:
        return uv_checker(float(v.uv[0]), float(v.uv[1]))
    if mode == UV_AFFINE:
        return uv_checker(float(v.uv_w[0] / v.w[0]), float(v.uv_w[1] / v.w[0]))
    N = normalize((float(v.normal[0]), float(v.normal[1]), float(v.normal[2])))
    P = (float(v.world_pos[0]), float(v.world_pos[1]), float(v.world_pos[2]))
    if mode == NORMALS:
        return (N[0] * 0.5 + 0.5, N[1] * 0.5 + 0.5, N[2] * 0.5 + 0.5)
    if mode == CAPTURE:
        iw = 1.0 / float(v.w[0])
        store_fragment(u.capture, float(v.clip_xy[0]) * iw, float(v.clip_xy[1]) * iw, N, float(v.uv[0]),
                       float(v.uv[1]), float(level_of_detail(tex, duv)), float(tex.offsets.shape[0]))
        return (0.0, 0.0, 0.0)
    if mode == AMBIENT:
        return ambient_term(u)
    L = light_direction(P, u)
    if mode == DIFFUSE:
        return diffuse_term(N, L, u)
    return specular_term(N, L, view_direction(P, u), u)


DEBUG = ShaderProgram("debug", debug_vertex, debug_fragment, Varyings)
