"""Stage 5 (called from the fragment shader), texture sampling as OpenGL does it.

A :class:`Texture` holds a mip chain built once per texture: every level's RGB texels as
8-bit values, like an RGBA8 GL texture (read as k / 255), packed into one int32 per
texel (r | g << 8 | b << 16) in one flat array, level L starting at ``offsets[L]`` and
measuring ``widths[L]`` x ``heights[L]``.  Bytes, not floats: a quarter of the memory
and of the cache traffic; one int32 per texel, so that the SIMD shading loop fetches a
texel for 8 fragments with one gather instruction.  Row 0 of level 0 is the image's
bottom row, so uv (0, 0) is its bottom-left corner.

The samplers are written without data-dependent branches (min/max and conditional
expressions, which become selects): every fragment of a batch runs the same
instructions, which is what lets LLVM shade 8 at a time (kernel_template.shade_batch).

Filters (``filter_of(tex)``), all with REPEAT wrapping on both axes:
    nearest  GL_NEAREST for both minification and magnification
    linear   GL_LINEAR for both
    mipmap   GL_LINEAR_MIPMAP_LINEAR to minify, GL_LINEAR to magnify (trilinear)

The level of detail is GL's (spec 8.14.1): with the screen-space derivatives of uv
scaled to level-0 texels, rho = max(|d(uv)/dx|, |d(uv)/dy|) and lambda = log2(rho);
lambda <= 0 magnifies (level 0, linear), otherwise levels floor(lambda) and the next
one are blended by its fraction.
"""

import math
from collections import namedtuple

import numpy as np

from softxenon.raster.conventions import FILTER_CODES, FILTER_LINEAR, FILTER_NEAREST
from softxenon.raster.jit import float_bits, njit, shader_function

Texture = namedtuple("Texture", ["texels", "offsets", "widths", "heights", "filter"])
INV_255 = 1.0 / 255.0  # an 8-bit texel k reads as k / 255


# --- building (numpy, once per texture) ----------------------------------------------------

def _downsample(level: np.ndarray) -> np.ndarray:
    """One glGenerateMipmap step, as Mesa does it: a bilinear blit to half size, clamped at
    the edges, stored back as 8-bit.  For an even side that is a plain 2x2 box."""
    h, w = level.shape[:2]
    nh, nw = max(h // 2, 1), max(w // 2, 1)
    if h % 2 == 0 and w % 2 == 0:  # the common case, in integers: no big float copies
        s = level.reshape(nh, 2, nw, 2, -1).sum(axis=(1, 3), dtype=np.uint16)
        return np.rint(s / np.float32(4.0)).astype(np.uint8)

    def taps(n_src, n_dst):
        s = (np.arange(n_dst) + 0.5) * (n_src / n_dst) - 0.5
        i0 = np.floor(s).astype(np.int64)
        f = (s - i0).astype(np.float32)
        return np.clip(i0, 0, n_src - 1), np.clip(i0 + 1, 0, n_src - 1), f

    y0, y1, fy = taps(h, nh)
    x0, x1, fx = taps(w, nw)
    src = level.astype(np.float32)
    rows = src[y0] * (1 - fy)[:, None, None] + src[y1] * fy[:, None, None]
    out = rows[:, x0] * (1 - fx)[None, :, None] + rows[:, x1] * fx[None, :, None]
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def build_texture(rgba: np.ndarray, filter: str = "mipmap") -> Texture:
    """From an (H, W, 4) uint8 texture (row 0 = v 0) to a sampler-ready :class:`Texture`."""
    rgb = np.ascontiguousarray(rgba[..., :3])
    levels = [rgb]
    if filter == "mipmap":
        while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
            levels.append(_downsample(levels[-1]))
    offsets, widths, heights, flat = [], [], [], []
    total = 0
    for lv in levels:
        offsets.append(total)
        heights.append(lv.shape[0])
        widths.append(lv.shape[1])
        flat.append(lv.reshape(-1, 3))
        total += lv.shape[0] * lv.shape[1]
    return Texture(
        texels=pack_texels(np.concatenate(flat)),
        offsets=np.array(offsets, dtype=np.int64),
        widths=np.array(widths, dtype=np.int64),
        heights=np.array(heights, dtype=np.int64),
        filter=(0,) * FILTER_CODES[filter],
    )


# The filter is stored as a tuple of that many zeros, so that it is part of the texture's
# numba *type*: every kernel is compiled once per filter, and the sampler's choice of
# filter is settled at compile time.  Were it a number, the SIMD shading loop would
# carry all three filters and pick one per fragment (a nearest texture paid for trilinear).
@shader_function
def filter_of(tex):
    """FILTER_NEAREST, FILTER_LINEAR or FILTER_MIPMAP: a compile-time constant in numba."""
    return len(tex.filter)


def pack_texels(rgb: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 -> (N,) int32 r | g << 8 | b << 16."""
    rgb = rgb.astype(np.int32)
    return np.ascontiguousarray(rgb[:, 0] | (rgb[:, 1] << 8) | (rgb[:, 2] << 16))


def unpack_texels(packed: np.ndarray) -> np.ndarray:
    """(N,) int32 -> (N, 3) uint8, the inverse of pack_texels."""
    return np.stack([(packed >> s) & 255 for s in (0, 8, 16)], axis=-1).astype(np.uint8)


# --- sampling (jitted, per fragment) -------------------------------------------------------
# (np.floor, not math.floor: in numba math.floor returns an int64, which overflows for a
# huge uv and then indexes out of bounds)

# forceinline: LLVM inlines these into the shading loop (numba's own inline="always"
# would too, but inlining a function that takes arrays at numba's level leaves
# reference-count calls in the loop, and those keep LLVM from vectorising it)
@shader_function
def texel_bytes(tex, level, x, y):
    """Texel (x, y) of a level as its three bytes (0..255, as floats); x and y must
    already be wrapped into the level.  The callers scale by 1 / 255 once, after
    filtering, not once per texel and channel."""
    # unsigned: the index is never negative, and numba then leaves out its check for a
    # negative index (4 instructions per texel in the SIMD loop)
    w, _ = level_size(tex, level)
    t = tex.texels[np.uint64(tex.offsets[np.uint64(level)] + y * w + x)]
    return float(t & 255), float((t >> 8) & 255), float(t >> 16)  # packed with no 4th byte


@shader_function
def level_size(tex, level):
    """A level's width and height: GL's max(1, size >> level), as glGenerateMipmap (and
    build_texture) made them.  Worked out, not looked up: in the SIMD loop a look-up per
    level is a gather instruction, two of them per sample."""
    return max(tex.widths[0] >> level, 1), max(tex.heights[0] >> level, 1)


@shader_function
def sample_nearest(tex, level, u, v):
    # REPEAT first (fract), so that huge uv never overflow an integer
    w, h = level_size(tex, level)
    x = min(int(np.floor((u - np.floor(u)) * w)), w - 1)
    y = min(int(np.floor((v - np.floor(v)) * h)), h - 1)
    r, g, b = texel_bytes(tex, level, x, y)
    return r * INV_255, g * INV_255, b * INV_255


@shader_function
def sample_linear(tex, level, u, v):
    w, h = level_size(tex, level)
    s = (u - np.floor(u)) * w - 0.5  # REPEAT first; texel centres at +0.5
    t = (v - np.floor(v)) * h - 0.5
    fs = np.floor(s)
    ft = np.floor(t)
    fx = s - fs
    fy = t - ft
    # s is in [-0.5, w - 0.5), so the left texel is -1..w-1: wrap with a compare, not a %
    x0 = int(fs)
    y0 = int(ft)
    x0 = min(x0 + w if x0 < 0 else x0, w - 1)
    y0 = min(y0 + h if y0 < 0 else y0, h - 1)
    x1 = x0 + 1 if x0 + 1 < w else 0
    y1 = y0 + 1 if y0 + 1 < h else 0
    r00, g00, b00 = texel_bytes(tex, level, x0, y0)
    r10, g10, b10 = texel_bytes(tex, level, x1, y0)
    r01, g01, b01 = texel_bytes(tex, level, x0, y1)
    r11, g11, b11 = texel_bytes(tex, level, x1, y1)
    w00 = (1 - fx) * (1 - fy) * INV_255  # the weights carry the bytes' 1 / 255
    w10 = fx * (1 - fy) * INV_255
    w01 = (1 - fx) * fy * INV_255
    w11 = fx * fy * INV_255
    return (w00 * r00 + w10 * r10 + w01 * r01 + w11 * r11,
            w00 * g00 + w10 * g10 + w01 * g01 + w11 * g11,
            w00 * b00 + w10 * b10 + w01 * b01 + w11 * b11)


@shader_function
def level_of_detail(tex, duv):
    """lambda = log2(rho), rho the larger screen-space footprint of uv in level-0 texels.

    The log2 is the piecewise-linear one Mesa's llvmpipe uses (exponent + mantissa - 1,
    at most 0.043 below the exact value; the GL spec allows approximations), read off
    the float's bits: with it the mip blend matches the OpenGL reference to within a
    level (reference/README.md)."""
    w = tex.widths[0]
    h = tex.heights[0]
    dudx, dvdx, dudy, dvdy = duv
    rx2 = (dudx * w) ** 2 + (dvdx * h) ** 2
    ry2 = (dudy * w) ** 2 + (dvdy * h) ** 2
    rho2 = max(rx2, ry2)
    bits = float_bits(rho2)  # rho2 = m * 2**e with m in [1, 2): e and m - 1 are its bits
    e = (bits >> 52) - 1023
    m1 = (bits & 0xFFFFFFFFFFFFF) * 2.220446049250313e-16  # the mantissa's fraction, / 2**52
    lod = 0.5 * (e + m1)  # lambda = log2(sqrt(rho2)) = log2(rho2) / 2; inf -> 512: smallest level
    return lod if rho2 > 0.0 else -1.0  # zero, or NaN from a degenerate footprint


@shader_function
def trilinear(tex, u, v, lod):
    """GL_LINEAR_MIPMAP_LINEAR: levels floor(lod) and the next, blended by lod's fraction;
    lod <= 0 (magnification) is GL_LINEAR on level 0, beyond the chain its last level.
    Both samples are always taken (with a blend of 0 where one is enough): no branch."""
    top = tex.offsets.shape[0] - 1
    d = min(max(np.floor(lod), 0.0), float(top))
    f = lod - d if 0.0 < lod and d < top else 0.0
    d0 = int(d)
    r0, g0, b0 = sample_linear(tex, d0, u, v)
    r1, g1, b1 = sample_linear(tex, min(d0 + 1, top), u, v)
    return r0 + f * (r1 - r0), g0 + f * (g1 - g0), b0 + f * (b1 - b0)


@shader_function
def texture(tex, uv, duv):
    """GLSL's texture(sampler, uv): ``duv`` = (du/dx, dv/dx, du/dy, dv/dy), the screen-space
    derivatives of uv that a GPU takes from the 2x2 pixel quad; the rasterizer supplies them.
    A uv that is not finite samples black."""
    u, v = uv
    finite = math.isfinite(u) and math.isfinite(v)
    u = u if finite else 0.0
    v = v if finite else 0.0
    r, g, b = sample(tex, tex.filter, u, v, duv)
    return (r, g, b) if finite else (0.0, 0.0, 0.0)


@shader_function
def sample(tex, filter, u, v, duv):
    """The texture's filter at (u, v).  ``filter`` is ``tex.filter`` (see filter_of), an
    argument of its own so that numba settles the branch before compiling: it folds the
    length of a tuple argument and drops the branches not taken, so a kernel compiles only
    the sampler its texture uses (not all three, for LLVM to throw two away)."""
    if len(filter) == FILTER_NEAREST:
        return sample_nearest(tex, 0, u, v)
    if len(filter) == FILTER_LINEAR:
        return sample_linear(tex, 0, u, v)
    return trilinear(tex, u, v, level_of_detail(tex, duv))
