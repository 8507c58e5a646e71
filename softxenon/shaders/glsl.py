"""GLSL's built-in functions for shaders written in Python.

Vectors are plain tuples of floats, ``(x, y, z)``: numba keeps them in registers, so a
shader allocates nothing.  Python has no operators on tuples, hence ``add(a, b)`` for
GLSL's ``a + b``, ``mul(a, b)`` for the component-wise ``a * b`` and ``scale(a, s)`` for
``a * s``.  Every function here is jitted; a helper you write for your own shader must
be decorated too: ``@njit`` works, ``@shader_function`` (both importable from here) is
faster.  The fragment shader runs in a loop over a batch of fragments that LLVM turns
into SIMD code (kernel_template.shade_batch) as long as everything in it can be inlined and has
no data-dependent branch it cannot turn into a select: ``shader_function`` inlines a
helper and gives it IEEE division (x / 0 = inf, as in GLSL; numba's default raises, and
a possible exception keeps the loop scalar).  ``x ** y`` with a non-constant y calls
libm's pow per fragment; ``pow`` here is SIMD-friendly.

Precision, as in GLSL: the varyings and the uniforms' vectors are float32 (GLSL's
``float``), and these functions keep a float32 a float32: their constants are float32
(``ZERO``, ``ONE``, ...).  A bare ``0.0`` in a shader is a float64 to numba and widens all
it touches to float64: still right, only slower (float32 runs twice the lanes per
instruction, and divides and square-roots faster).  ``pow``,
``exp2`` and ``log2`` work in float32 whatever they are given.
"""

import math

import numpy as np

from softxenon.raster.jit import bits_float32, float32_bits, njit, shader_function
from softxenon.raster.texture import texture  # noqa: F401  (re-exported: GLSL's texture())

__all__ = ["njit", "shader_function", "texture", "vec3", "vec4", "add", "sub", "mul", "scale", "neg", "dot",
           "length", "normalize", "reflect", "clamp", "mix", "exp2", "log2", "pow", "mat4_mul", "mat3_mul",
           "position_of", "uv_of", "normal_of", "ZERO", "ONE", "TWO", "HALF"]

float32 = np.float32
ZERO, ONE, TWO, HALF = float32(0.0), float32(1.0), float32(2.0), float32(0.5)  # GLSL's 0.0, 1.0, ...


@njit(cache=True, inline="always")
def vec3(x, y, z):
    return (float32(x), float32(y), float32(z))


@njit(cache=True, inline="always")
def vec4(x, y, z, w):
    return (float32(x), float32(y), float32(z), float32(w))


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
        return (n, n, n)  # GLSL leaves this undefined; zero (n's own type) keeps images NaN-free
    r = ONE / n  # one division, three multiplications
    return (a[0] * r, a[1] * r, a[2] * r)


@njit(cache=True, inline="always")
def reflect(i, n):
    """GLSL reflect(I, N) = I - 2 dot(N, I) N, for a unit N."""
    return sub(i, scale(n, TWO * dot(n, i)))


@njit(cache=True, inline="always")
def clamp(x, lo, hi):
    return min(max(x, lo), hi)


@njit(cache=True, inline="always")
def mix(a, b, t):
    return (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t)


# exp2, log2 and pow as polynomials on the float's bits, not libm calls: the same
# formulas on every fragment, so the shading loop stays SIMD (kernel_template.shade_batch).
# GLSL defines pow(x, y) as exp2(y * log2(x)) and lets it be approximate (llvmpipe uses
# polynomials too); in float32, these are within 2e-5 (relative) of libm's float64 pow
# of the same inputs (exponents up to 1000; tests/test_glsl.py), far below an 8-bit step.
_LOG2_TERMS = tuple(float32(2.0 / (k * math.log(2.0))) for k in (1, 3, 5, 7))  # 2 atanh(z) / ln 2
_EXP2_TERMS = tuple(float32(math.log(2.0) ** k / math.factorial(k)) for k in range(9))  # e^(f ln 2)
_SQRT2 = float32(math.sqrt(2.0))


@shader_function
def log2(x):
    """log2(x) for x > 0 (GLSL leaves x <= 0 undefined; here it is -126 or NaN-free)."""
    x = max(float32(x), float32(1.1754943508222875e-38))  # the smallest normal float32: no denormal bits
    bits = float32_bits(x)
    e = (bits >> 23) - 127
    m = bits_float32(np.int32((bits & 0x7FFFFF) | 0x3F800000))  # mantissa in [1, 2)
    if m > _SQRT2:  # keep m in [sqrt(1/2), sqrt(2)): a short series
        m *= HALF
        e += 1
    z = (m - ONE) / (m + ONE)  # log2(m) = 2 atanh(z) / ln 2, |z| <= 0.172
    z2 = z * z
    c1, c3, c5, c7 = _LOG2_TERMS
    return float32(e) + z * (c1 + z2 * (c3 + z2 * (c5 + z2 * c7)))


@shader_function
def exp2(x):
    """2 ** x: 2 ** floor(x) from the exponent bits, 2 ** fraction by its Taylor series."""
    x = min(max(float32(x), float32(-126.0)), float32(127.0))  # beyond these float32 under- or overflows
    n = np.floor(x)
    f = x - n  # in [0, 1)
    t = _EXP2_TERMS
    p = t[0] + f * (t[1] + f * (t[2] + f * (t[3] + f * (t[4] + f * (t[5] + f * (t[6] + f * (t[7] + f * t[8])))))))
    return p * bits_float32(np.int32((np.int32(n) + 127) << 23))


@shader_function
def pow(x, y):
    """GLSL pow(x, y) = exp2(y * log2(x)), for x > 0; 0 for x == 0 and y > 0."""
    r = exp2(float32(y) * log2(x))
    if x <= 0.0:
        r = ZERO if y > 0.0 else ONE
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
