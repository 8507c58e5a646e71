"""Stage 5 (called from the fragment shader), texture sampling as OpenGL does it.

A :class:`Texture` holds a mip chain built once per texture: every level's RGB texels as
8-bit values, like an RGBA8 GL texture (read as k / 255), packed into one int32 per
texel (r | g << 8 | b << 16) in one flat array.  Bytes, not floats: a quarter of the
memory and of the cache traffic; one int32 per texel, so that the SIMD shading loop
fetches a texel for 16 fragments with one gather instruction.  Row 0 of level 0 is the
image's bottom row, so uv (0, 0) is its bottom-left corner.

Each level (``widths[L]`` x ``heights[L]``) is stored with a one-texel border all round
that repeats the opposite edge (REPEAT): rows of w + 2 texels, texel (x, y) for
-1 <= x <= w, -1 <= y <= h at ``offsets[L] + y * (w + 2) + x``.  A bilinear footprint
(x0..x0 + 1, y0..y0 + 1) is then always four stored neighbours, with no wrapping to
work out per texel.

The samplers are written without data-dependent branches (min/max and conditional
expressions, which become selects): every fragment of a batch runs the same
instructions, which is what lets LLVM shade 16 at a time (kernel_template.shade_batch).

Filters (``filter_of(tex)``), all with REPEAT wrapping on both axes:
    nearest  GL_NEAREST for both minification and magnification
    linear   GL_LINEAR for both
    mipmap   GL_LINEAR_MIPMAP_LINEAR to minify, GL_LINEAR to magnify (trilinear)

The level of detail is GL's (spec 8.14.1): with the screen-space derivatives of uv
scaled to level-0 texels, rho = max(|d(uv)/dx|, |d(uv)/dy|) and lambda = log2(rho);
lambda <= 0 magnifies (level 0, linear), otherwise levels floor(lambda) and the next
one are blended by its fraction."""

import math
from collections import namedtuple

import numpy as np

from softxenon.raster.conventions import FILTER_CODES, FILTER_LINEAR, FILTER_NEAREST
from softxenon.raster.jit import bits_float32, float32_bits, shader_function

Texture = namedtuple("Texture", ["texels", "offsets", "widths", "heights", "filter"])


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
        h, w = lv.shape[:2]
        offsets.append(total + (w + 2) + 1)  # texel (0, 0): inside the border
        heights.append(h)
        widths.append(w)
        flat.append(np.pad(lv, ((1, 1), (1, 1), (0, 0)), mode="wrap").reshape(-1, 3))
        total += (w + 2) * (h + 2)
    return Texture(
        texels=pack_texels(np.concatenate(flat)),
        offsets=np.array(offsets, dtype=np.int32),  # 32-bit: the sampler's index arithmetic
        widths=np.array(widths, dtype=np.int32),
        heights=np.array(heights, dtype=np.int32),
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


def level_texels(tex: Texture, level: int) -> np.ndarray:
    """Level ``level`` as stored, its border included: an (h + 2, w + 2) view of the
    packed texels (row 1, column 1 is texel (0, 0))."""
    w, h = int(tex.widths[level]), int(tex.heights[level])
    start = int(tex.offsets[level]) - (w + 2) - 1
    return tex.texels[start:start + (w + 2) * (h + 2)].reshape(h + 2, w + 2)


def unpack_texels(packed: np.ndarray) -> np.ndarray:
    """(N,) int32 -> (N, 3) uint8, the inverse of pack_texels."""
    return np.stack([(packed >> s) & 255 for s in (0, 8, 16)], axis=-1).astype(np.uint8)


# --- sampling (jitted, per fragment) -------------------------------------------------------
# In float32, as GLSL, llvmpipe and GPUs filter: a float32 takes half the SIMD register of a
# float64, so the shading loop runs twice the fragments per instruction.  Integers are cut
# to 32 bits (np.int32 / np.uint32) wherever they meet a float or an array: numba widens
# integer arithmetic to int64, and a 64-bit conversion or gather index takes twice the
# instructions.  A texel index is a uint32 with its top bit clear: numba adds no
# negative-index fix-up, and the gathers take 32-bit indices.
#
# AVX2 kernels load texels one lane at a time (gathers are slow there), and LLVM then
# computes everything a texel index depends on (uv, level, coordinates) one lane at a
# time too.  That work is kept short and free of selects, each of which would become a
# branch per lane: the level's border saves the wrapping, max() clamps a NaN coordinate
# to a texel (one instruction), the level of detail is clamped as a float and its level
# read off its bits.

float32 = np.float32
ZERO, HALF, ONE = float32(0.0), float32(0.5), float32(1.0)
BYTE = float32(1.0 / 255.0)  # an 8-bit texel k reads as k / 255
LOD_ONE = 1 << 24  # lambda 1.0 in lod_fixed's fixed point
INV_LOD_ONE = float32(1.0 / LOD_ONE)
LOW_31 = np.uint32(0x7FFFFFFF)  # an index below 2**31: its top bit known clear


# forceinline: LLVM inlines these into the shading loop (numba's own inline="always"
# would too, but inlining a function that takes arrays at numba's level leaves
# reference-count calls in the loop, and those keep LLVM from vectorising it)
@shader_function
def level_size(tex, level):
    """A level's width and height: GL's max(1, size >> level), as glGenerateMipmap (and
    build_texture) made them.  Worked out, not looked up: in the SIMD loop a look-up per
    level is a gather instruction, two of them per sample."""
    return np.int32(max(tex.widths[0] >> level, 1)), np.int32(max(tex.heights[0] >> level, 1))


@shader_function
def repeat(u):
    """GL_REPEAT: u's fraction, in [0, 1]; exact for every finite float32 (a huge one is
    an integer: 0), so no integer overflows however large the uv."""
    return u - np.floor(u)


@shader_function
def fetch(array, i):
    """array[i] for an index 0 <= i < 2**31, kept to 32 bits: unsigned, so numba adds no
    negative-index fix-up, and with its top bit known clear, so that LLVM's gathers take
    32-bit indices (16 lanes per AVX-512 instruction instead of 8)."""
    return array[np.uint32(i) & LOW_31]


@shader_function
def texel_index(tex, level, w, x, y):
    """Where texel (x, y), -1 <= x <= w and -1 <= y <= h, of a level ``w`` wide is stored
    (rows of w + 2: the REPEAT border), cut to 31 bits as fetch() does."""
    return np.uint32(fetch(tex.offsets, level) + y * (w + 2) + x) & LOW_31


@shader_function
def texel_bytes(t):
    """A packed texel's three bytes, 0..255, as float32s.  The callers scale by 1 / 255
    once, after filtering, not once per texel and channel."""
    return (float32(np.int32(t & 255)), float32(np.int32((t >> 8) & 255)),
            float32(np.int32(t >> 16)))  # packed with no 4th byte


@shader_function
def sample_nearest(tex, level, u, v):
    w, h = level_size(tex, level)
    x = min(np.int32(max(ZERO, repeat(u)) * float32(w)), w - 1)  # NaN -> 0
    y = min(np.int32(max(ZERO, repeat(v)) * float32(h)), h - 1)
    r, g, b = texel_bytes(tex.texels[texel_index(tex, level, w, x, y)])
    return r * BYTE, g * BYTE, b * BYTE


@shader_function
def footprint(tex, level, x0, y0):
    """The texels (x0, y0), (x0 + 1, y0), (x0, y0 + 1), (x0 + 1, y0 + 1) of a level, for
    -1 <= x0 < w and -1 <= y0 < h (its border holds the wrapped ones): two stored rows
    of two neighbours."""
    w, _ = level_size(tex, level)
    i = texel_index(tex, level, w, x0, y0)
    j = np.uint32(i + w + 2) & LOW_31  # the row above
    t = tex.texels
    return t[i], t[i + np.uint32(1)], t[j], t[j + np.uint32(1)]


@shader_function
def sample_linear(tex, level, u, v):
    w, h = level_size(tex, level)
    # s + 1 for the sample point s = u * w - 0.5 (texel centres at +0.5): positive, so
    # that the int conversion is the floor; NaN -> 0.5
    s1 = max(HALF, repeat(u) * float32(w) + HALF)
    t1 = max(HALF, repeat(v) * float32(h) + HALF)
    fx = s1 - np.floor(s1)
    fy = t1 - np.floor(t1)
    # the bottom-left texel, -1..w-1 and -1..h-1: the level's border holds the wrapped ones
    t00, t10, t01, t11 = footprint(tex, level, np.int32(s1) - 1, np.int32(t1) - 1)
    r00, g00, b00 = texel_bytes(t00)
    r10, g10, b10 = texel_bytes(t10)
    r01, g01, b01 = texel_bytes(t01)
    r11, g11, b11 = texel_bytes(t11)
    w00 = (ONE - fx) * (ONE - fy) * BYTE  # the weights carry the bytes' 1 / 255
    w10 = fx * (ONE - fy) * BYTE
    w01 = (ONE - fx) * fy * BYTE
    w11 = fx * fy * BYTE
    return (w00 * r00 + w10 * r10 + w01 * r01 + w11 * r11,
            w00 * g00 + w10 * g10 + w01 * g01 + w11 * g11,
            w00 * b00 + w10 * b10 + w01 * b01 + w11 * b11)


@shader_function
def lod_fixed(tex, duv):
    """lambda = log2(rho), rho the larger screen-space footprint of uv in level-0 texels,
    clamped to the chain's levels [0, top], as a fixed-point int32 with 24 fraction bits
    (LOD_ONE is 1.0).

    The log2 is the piecewise-linear one Mesa's llvmpipe uses (exponent + mantissa - 1,
    at most 0.043 below the exact value; the GL spec allows approximations), read off
    the float32's bits: with it the mip blend matches the OpenGL reference to within a
    level (reference/README.md).  rho2 = m * 2**e with m in [1, 2) has the bits
    (e + 127 + (m - 1)) * 2**23, so bits - 127 * 2**23 is that log2 of rho2 with 23
    fraction bits, and the same integer is lambda = log2(rho2) / 2 with 24.  The clamp
    is on rho2, to [1, 4**top]: two float instructions, no integer select."""
    w = float32(np.int32(tex.widths[0]))
    h = float32(np.int32(tex.heights[0]))
    dsdx, dtdx = float32(duv[0]) * w, float32(duv[1]) * h
    dsdy, dtdy = float32(duv[2]) * w, float32(duv[3]) * h
    rho2 = max(dsdx * dsdx + dtdx * dtdx, dsdy * dsdy + dtdy * dtdy)
    top = np.int32(tex.offsets.shape[0] - 1)
    four_to_top = bits_float32(np.int32((127 + 2 * top) << 23))
    rho2 = min(four_to_top, max(ONE, rho2))  # (in this order, NaN -> 1: level 0)
    return np.int32(float32_bits(rho2) - 0x3F800000)


@shader_function
def level_of_detail(tex, duv):
    """lambda (lod_fixed) as a float32."""
    return float32(lod_fixed(tex, duv)) * INV_LOD_ONE


@shader_function
def trilinear(tex, u, v, lam):
    """GL_LINEAR_MIPMAP_LINEAR at lambda ``lam`` (lod_fixed, in [0, top]): levels
    floor(lambda) and the next, blended by lambda's fraction; lambda 0 (magnification
    too) is level 0 alone, top the last level alone.  Both samples are always taken
    (with a blend of 0 where one is enough): no branch."""
    top = np.int32(tex.offsets.shape[0] - 1)
    d0 = np.int32(lam >> 24)  # floor(lambda)
    d1 = np.int32(d0 + (d0 < top))  # the next level, if there is one
    f = float32(np.int32(lam & (LOD_ONE - 1))) * INV_LOD_ONE
    r0, g0, b0 = sample_linear(tex, d0, u, v)
    r1, g1, b1 = sample_linear(tex, d1, u, v)
    return r0 + f * (r1 - r0), g0 + f * (g1 - g0), b0 + f * (b1 - b0)


@shader_function
def texture(tex, uv, duv):
    """GLSL's texture(sampler, uv): ``duv`` = (du/dx, dv/dx, du/dy, dv/dy), the screen-space
    derivatives of uv that a GPU takes from the 2x2 pixel quad; the rasterizer supplies them.
    In float32, as GLSL's vec2.  A uv that is not finite samples black (the samplers read
    some texel for it, their NaN clamped, and the colour is replaced here)."""
    u, v = float32(uv[0]), float32(uv[1])
    finite = math.isfinite(u) & math.isfinite(v)
    r, g, b = sample(tex, tex.filter, u, v, duv)
    return (r, g, b) if finite else (ZERO, ZERO, ZERO)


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
    return trilinear(tex, u, v, lod_fixed(tex, duv))
