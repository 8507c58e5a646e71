"""Linking a shader program: named varyings, the template, the printed module."""

import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO
from rasterkit import clip_uniforms, draw, vertex_array
from softxenon.errors import SoftxenonError
from softxenon.raster import program as programs
from softxenon.shaders import PHONG, ShaderProgram, varyings
from softxenon.shaders.glsl import mat4_mul, position_of, uv_of

Tinted = varyings(colour=3, uv=2)  # uv declared second: the layout still puts it first


def tinted_vertex(vertex, u):
    return mat4_mul(u.mvp, position_of(vertex)), Tinted(colour=(0.25, 0.5, 1.0), uv=uv_of(vertex))


def tinted_fragment(v, duv, u, tex):
    return v.colour


TINTED = ShaderProgram("test_tinted", tinted_vertex, tinted_fragment, Tinted)


def test_a_program_needs_a_two_float_uv():
    with pytest.raises(SoftxenonError, match="uv of 2 floats"):
        ShaderProgram("no_uv", tinted_vertex, tinted_fragment, varyings(colour=3))
    with pytest.raises(SoftxenonError, match="uv of 2 floats"):
        ShaderProgram("wide_uv", tinted_vertex, tinted_fragment, (("uv", 3),))
    with pytest.raises(SoftxenonError, match="varyings must be"):
        ShaderProgram("numbered", tinted_vertex, tinted_fragment, 8)


def test_varyings_by_name_and_width_lay_uv_out_first():
    assert TINTED.layout == [("uv", 0, 2), ("colour", 2, 3)] and TINTED.floats == 5
    pairs = ShaderProgram("pairs", tinted_vertex, tinted_fragment, (("uv", 2), ("world_pos", 3), ("normal", 3)))
    assert pairs.varyings._fields == ("uv", "world_pos", "normal") and pairs.floats == 8
    assert PHONG.layout == [("uv", 0, 2), ("world_pos", 2, 3), ("normal", 5, 3)]


def test_a_varying_reaches_the_fragment_shader_by_name():
    ndc = [[-1, -1, 0], [3, -1, 0], [-1, 3, 0]]  # covers the whole framebuffer
    p, stats = draw((4, 4), vertex_array(ndc), [0, 1, 2], program=TINTED, uniforms=clip_uniforms())
    assert stats.fragments == 16
    assert np.array_equal(np.rint(p.framebuffer.color * 255).astype(int)[1, 2], [64, 128, 255])  # 0.25, 0.5, 1


def test_the_linked_module_is_the_template_with_the_program_bound():
    source = programs.module_source(PHONG)
    template = (REPO / "softxenon" / "raster" / "kernel_template.py").read_text()
    head, _, tail = source.partition("# --- softxenon/raster/kernel_template.py")
    assert tail.split("\n", 2)[2] == template  # the template, as it is
    for name in ("vertex_shader", "fragment_shader", "store_varyings", "varyings_of", "interpolate_varyings"):
        assert f"\n{name} = " in head or f"\ndef {name}(" in head, name  # every parameter bound
    assert "draw_triangles" not in head and "run_vertex_shader" not in head


def test_python_m_program_prints_the_module_for_a_program():
    run = subprocess.run([sys.executable, "-m", "softxenon.raster.program", "gouraud"], capture_output=True,
                         text=True, timeout=120, cwd=REPO)
    assert run.returncode == 0 and run.stdout == programs.module_source(ShaderProgram(
        "gouraud", *(getattr(__import__("softxenon.shaders.gouraud", fromlist=["x"]), n)
                     for n in ("gouraud_vertex", "gouraud_fragment", "Varyings"))))
    bad = subprocess.run([sys.executable, "-m", "softxenon.raster.program", "nonesuch"], capture_output=True,
                         text=True, timeout=120, cwd=REPO)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "nonesuch" in bad.stderr
