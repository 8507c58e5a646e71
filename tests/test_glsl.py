"""glsl.py: GLSL's built-ins in float32, as GLSL computes, and pow's accuracy."""

import numpy as np
from numba import types

from softxenon.shaders import make_uniforms
from softxenon.shaders.glsl import njit, normalize, pow
from softxenon.shaders.lighting import illuminate


@njit
def _pow(x, y):
    return pow(x, y)


@njit
def _normalize(a):
    return normalize(a)


@njit
def _illuminate(N, P, u):
    return illuminate(N, P, u)


def test_pow_is_close_to_libm_in_float32():
    xs = np.linspace(1e-4, 1.0, 1001, dtype=np.float32)
    for y in (1.0, 2.0, 5.0, 32.0, 100.0, 256.0, 1000.0):
        y = np.float32(y)
        ref = xs.astype(np.float64) ** np.float64(y)
        got = np.array([_pow(x, y) for x in xs])
        big = ref > 1e-30  # below, float32 underflows: both are (close to) zero
        assert np.all(np.abs(got[big] - ref[big]) <= 2e-5 * ref[big]), y
        assert np.all(got[~big] < 1e-29)
    assert _pow(np.float32(0.0), np.float32(2.0)) == 0.0 and _pow(np.float32(0.0), np.float32(0.0)) == 1.0
    assert _pow(np.float32(1.0), np.float32(7.0)) == 1.0 and _pow(np.float32(0.5), np.float32(1.0)) == 0.5


def test_float32_stays_float32():
    f3 = types.UniTuple(types.float32, 3)
    n = _normalize((np.float32(3.0), np.float32(0.0), np.float32(4.0)))
    assert np.allclose(n, (0.6, 0.0, 0.8), atol=1e-7)
    assert _normalize.nopython_signatures[-1].return_type == f3
    # a float64 vector stays float64, and the zero vector normalises to zeros of its type
    assert _normalize((0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)
    assert _normalize.nopython_signatures[-1].return_type == types.UniTuple(types.float64, 3)

    class Light:
        position, ambient, diffuse, specular = (0.0, 0.0, 5.0), (0.1, 0.1, 0.1), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0)

    class Material:
        ambient, diffuse, specular, shininess = (1.0, 1.0, 1.0), (0.5, 0.5, 0.5), (0.25, 0.25, 0.25), 8.0

    eye = np.eye(4)
    u = make_uniforms(eye, eye, eye, (0.0, 0.0, 5.0), Light, Material)
    N = (np.float32(0.0), np.float32(0.0), np.float32(1.0))
    P = (np.float32(0.0), np.float32(0.0), np.float32(0.0))
    # facing the light head on, the camera behind it: ambient 0.1 + diffuse 0.5 + specular 0.25
    assert np.allclose(_illuminate(N, P, u), (0.85, 0.85, 0.85), atol=1e-6)
    assert _illuminate.nopython_signatures[-1].return_type == f3
