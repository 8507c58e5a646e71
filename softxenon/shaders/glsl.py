"""GLSL's built-in functions for shaders written in Python.

Vectors are plain tuples of floats, ``(x, y, z)``: numba keeps them in registers, so a
shader allocates nothing.  Python has no operators on tuples, hence ``add(a, b)`` for
GLSL's ``a + b``, ``mul(a, b)`` for the component-wise ``a * b`` and ``scale(a, s)`` for
``a * s``.  Every function here is jitted; a helper you write for your own shader must
be decorated too: ``@njit`` works, ``@shader_function`` (both importable from here) is
faster.  The fragment shader runs in a loop over a batch of fragments that LLVM turns
into SIMD code (rasterize.shade_batch) as long as everything in it can be inlined and has
no data-dependent branch it cannot turn into a select: ``shader_function`` inlines a
helper and gives it IEEE division (x / 0 = inf, as in GLSL; numba's default raises, and
a possible exception keeps the loop scalar).  ``x ** y`` with a non-constant y calls
libm's pow per fragment; ``pow`` here is SIMD-friendly.
"""

import math

import numpy as np

from softxenon.raster.jit import bits_float, float_bits, njit, shader_function
from softxenon.raster.texture import texture  # noqa: F401  (re-exported: GLSL's texture())

__all__ = ["njit", "shader_function", "texture", "vec3", "vec4", "add", "sub", "mul", "scale", "neg", "dot",
           "length", "normalize", "reflect", "clamp", "mix", "exp2", "log2", "pow", "mat4_mul", "mat3_mul",
           "position_of", "uv_of", "normal_of"]


@njit(cache=True, inline="always")
def vec3(x, y, z):
    return (float(x), float(y), float(z))


@njit(cache=True, inline="always")
def vec4(x, y, z, w):
    return (float(x), float(y), float(z), float(w))


@njit(cache=True, inline="always")
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True, inline="always")
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, inline="always")
def mul(a, b):
    return (a[0] * b[0], a[1] * b[1], a[2] * b[2])


@njit(cache=True, inline="always")
def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@njit(cache=True, inline="always")
def neg(a):
    return (-a[0], -a[1], -a[2])


@njit(cache=True, inline="always")
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, inline="always")
def length(a):
    return math.sqrt(dot(a, a))


@njit(cache=True, inline="always")
def normalize(a):
    n = length(a)
    if n == 0.0:
        return (0.0, 0.0, 0.0)  # GLSL leaves this undefined; zero keeps images NaN-free
    r = 1.0 / n  # one division, three multiplications
    return (a[0] * r, a[1] * r, a[2] * r)


@njit(cache=True, inline="always")
def reflect(i, n):
    """GLSL reflect(I, N) = I - 2 dot(N, I) N, for a unit N."""
    return sub(i, scale(n, 2.0 * dot(n, i)))


@njit(cache=True, inline="always")
def clamp(x, lo, hi):
    return min(max(x, lo), hi)


@njit(cache=True, inline="always")
def mix(a, b, t):
    return (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t)


# exp2, log2 and pow as polynomials on the float's bits, not libm calls: the same
# formulas on every fragment, so the shading loop stays SIMD (rasterize.shade_batch).
# GLSL defines pow(x, y) as exp2(y * log2(x)) and lets it be approximate (llvmpipe uses
# polynomials too); these are within 1e-9 of libm, far below an 8-bit step.
_LOG2_TERMS = tuple(2.0 / (k * math.log(2.0)) for k in (1, 3, 5, 7, 9))  # 2 atanh(z) / ln 2
_EXP2_TERMS = tuple(math.log(2.0) ** k / math.factorial(k) for k in range(12))  # e^(f ln 2)


@shader_function
def log2(x):
    """log2(x) for x > 0 (GLSL leaves x <= 0 undefined; here it is -1022 or NaN-free)."""
    x = max(x, 2.2250738585072014e-308)  # the smallest normal float64: no denormal bits
    bits = float_bits(x)
    e = (bits >> 52) - 1023
    m = bits_float((bits & 0xFFFFFFFFFFFFF) | 0x3FF0000000000000)  # mantissa in [1, 2)
    if m > 1.4142135623730951:  # keep m in [sqrt(1/2), sqrt(2)): a short series
        m *= 0.5
        e += 1
    z = (m - 1.0) / (m + 1.0)  # log2(m) = 2 atanh(z) / ln 2, |z| <= 0.172
    z2 = z * z
    c1, c3, c5, c7, c9 = _LOG2_TERMS
    return e + z * (c1 + z2 * (c3 + z2 * (c5 + z2 * (c7 + z2 * c9))))


@shader_function
def exp2(x):
    """2 ** x: 2 ** floor(x) from the exponent bits, 2 ** fraction by its Taylor series."""
    x = min(max(x, -1022.0), 1023.0)  # beyond these float64 under- or overflows anyway
    n = np.floor(x)
    f = x - n  # in [0, 1)
    t = _EXP2_TERMS
    p = t[0] + f * (t[1] + f * (t[2] + f * (t[3] + f * (t[4] + f * (t[5] + f * (
        t[6] + f * (t[7] + f * (t[8] + f * (t[9] + f * (t[10] + f * t[11]))))))))))
    return p * bits_float((np.int64(n) + 1023) << 52)


@shader_function
def pow(x, y):
    """GLSL pow(x, y) = exp2(y * log2(x)), for x > 0; 0 for x == 0 and y > 0."""
    r = exp2(y * log2(x))
    if x <= 0.0:
        r = 0.0 if y > 0.0 else 1.0
    return r


@njit(cache=True, inline="always")
def mat4_mul(m, p):
    """m * vec4(p.xyz, 1.0) for a 4x4 matrix and a 3-component point: a vec4."""
    x, y, z = p[0], p[1], p[2]
    return (m[0, 0] * x + m[0, 1] * y + m[0, 2] * z + m[0, 3],
            m[1, 0] * x + m[1, 1] * y + m[1, 2] * z + m[1, 3],
            m[2, 0] * x + m[2, 1] * y + m[2, 2] * z + m[2, 3],
            m[3, 0] * x + m[3, 1] * y + m[3, 2] * z + m[3, 3])


@njit(cache=True, inline="always")
def mat3_mul(m, v):
    return (m[0, 0] * v[0] + m[0, 1] * v[1] + m[0, 2] * v[2],
            m[1, 0] * v[0] + m[1, 1] * v[1] + m[1, 2] * v[2],
            m[2, 0] * v[0] + m[2, 1] * v[1] + m[2, 2] * v[2])


# the vertex attributes, as the VBO lays them out: x y z, u v, nx ny nz
@njit(cache=True, inline="always")
def position_of(vertex):
    return (float(vertex[0]), float(vertex[1]), float(vertex[2]))


@njit(cache=True, inline="always")
def uv_of(vertex):
    return (float(vertex[3]), float(vertex[4]))


@njit(cache=True, inline="always")
def normal_of(vertex):
    return (float(vertex[5]), float(vertex[6]), float(vertex[7]))
