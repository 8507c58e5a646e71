"""Shared by the tests: where the repository and its vendored test data are."""

import os
import signal
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "tests" / "data" / "models"  # real-world OBJ models, see tests/data/README.md
_gl_reasons = {}


def takes_ctrl_c():
    """preexec_fn for a child a test stops with SIGINT: a shell's background job (a CI run
    started with &) ignores SIGINT, its children inherit that, and Python then never
    raises KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def need_gl(backend="egl"):
    """Skip the test when this machine has no OpenGL ``backend`` stack; fail it on CI,
    which must have one."""
    from softxenon.gl import context as glcontext
    if backend not in _gl_reasons:
        _gl_reasons[backend] = glcontext.available(backend)
    reason = _gl_reasons[backend]
    if reason is not None:
        if os.environ.get("CI"):
            pytest.fail(f"CI must have an OpenGL {backend} stack: {reason}")
        pytest.skip(reason)

# A shader file whose fragment shader returns one flat colour: the reload tests edit it.
# The same text for the same colour everywhere, so its kernels compile once per machine
# (the kernel cache is keyed by the source, not by the file's place).
FLAT_SHADER = '''from softxenon.shaders import varyings
from softxenon.shaders.glsl import mat4_mul, position_of, uv_of

Varyings = varyings(uv=2)


def flat_vertex(vertex, u):
    return mat4_mul(u.mvp, position_of(vertex)), Varyings(uv=uv_of(vertex))


def flat_fragment(v, duv, u, tex):
    return {colour}
'''


def write_flat_shader(path, colour="(1.0, 0.0, 0.0)"):
    """Write the flat shader (``colour``: the fragment shader's return expression, line 12)
    to ``path``, which should be named flat.py; returns the ``--shader`` spec."""
    path.write_text(FLAT_SHADER.format(colour=colour))
    return f"{path}:flat"
