"""The pure-Python mode (``softxenon --no-jit`` / SOFTXENON_NO_JIT=1) makes the compiled
pipeline's image: the same stage code, run by the interpreter, for stepping through in a
debugger.  Pure Python is slow, hence the small frame."""

import os
import subprocess
import sys

import numpy as np
from PIL import Image

from softxenon.render import render
from softxenon.scene import load_scene_or_obj

SIZE = (80, 60)


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("SOFTXENON_NO_JIT", "NUMBA_DISABLE_JIT")}
    env.update(extra)
    return env


def _close(a, b):
    diff = np.abs(a.astype(np.int64) - b.astype(np.int64))
    assert a.shape == b.shape
    assert diff.max() <= 1, f"{(diff > 1).any(axis=2).sum()} pixels differ by more than one level"


def test_no_jit_flag_renders_the_compiled_image(tmp_path):
    out = tmp_path / "nojit.png"
    r = subprocess.run([sys.executable, "-m", "softxenon", "--no-jit", "render", "--size", f"{SIZE[0]}x{SIZE[1]}",
                        "-o", str(out)], env=_env(), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    compiled = render(load_scene_or_obj(None), size=SIZE)
    assert compiled.max() > 0
    _close(np.asarray(Image.open(out).convert("RGB")), compiled)


def test_environment_variable_runs_plain_python(tmp_path):
    # the same through the API, with the check that nothing was compiled: the linked
    # program's loops and the stage functions are plain Python functions
    out = tmp_path / "nojit.npy"
    script = f"""
import numpy as np, types
from softxenon.raster import clip, jit, program, setup
from softxenon.render import render
from softxenon.scene import load_scene_or_obj
from softxenon.shaders import GOURAUD
assert not jit.JIT_ENABLED
linked = program.link(GOURAUD)
for f in (linked.draw_triangles, linked.run_vertex_shader, clip.clip_triangles, setup.setup_triangles):
    assert isinstance(f, types.FunctionType), f
np.save({str(out)!r}, render(load_scene_or_obj(None), size={SIZE!r}, shading="gouraud"))
"""
    r = subprocess.run([sys.executable, "-c", script], env=_env(SOFTXENON_NO_JIT="1"),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    _close(np.load(out), render(load_scene_or_obj(None), size=SIZE, shading="gouraud"))
