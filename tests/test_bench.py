"""``softxenon bench``: a quick case runs end to end and reports both timings.

No timing asserts: machines are noisy; only that the numbers are there and positive.
"""

import json
import os

import numpy as np
import pytest

from softxenon import bench
from softxenon.cli import main
from softxenon.gl import context as glcontext


def test_uv_sphere_mesh():
    vertices, indices = bench.uv_sphere(10_000)
    assert vertices.dtype == np.float32 and vertices.shape[1] == 8
    assert indices.dtype == np.uint32 and len(indices) % 3 == 0
    assert 9_000 <= len(indices) // 3 <= 11_000
    assert indices.max() < len(vertices)
    r = np.linalg.norm(vertices[:, :3], axis=1)
    assert np.allclose(r, 1.0, atol=1e-5)
    assert np.allclose(vertices[:, 5:8], vertices[:, :3], atol=1e-5)  # normals point outward


def test_case_names_are_unique_and_cover_the_brief():
    names = [c.name for c in bench.all_cases()]
    assert len(names) == len(set(names))
    for n in ("xenon_phong", "xenon_gouraud", "sphere_1k_640", "sphere_1m_1280", "overdraw8_1280"):
        assert n in names


@pytest.mark.gl
def test_bench_json_quick_case(capsys):
    reason = glcontext.available("egl")
    if reason is not None:
        if os.environ.get("CI"):
            pytest.fail(f"CI must have an OpenGL egl stack: {reason}")
        pytest.skip(reason)
    assert main(["bench", "--case", "sphere_1k_640", "--frames", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    [row] = result["cases"]
    assert row["name"] == "sphere_1k_640" and row["size"] == "640x480"
    assert row["cpu_ms"] > 0 and row["gl_ms"] > 0
    assert row["ratio"] == pytest.approx(row["cpu_ms"] / row["gl_ms"])
    assert len(row["cpu_frames_ms"]) == len(row["gl_frames_ms"]) == 2
    assert result["extra"] == {}  # startup and memory runs are not selected by this filter


def test_bench_unknown_case_is_a_user_error(capsys):
    assert main(["bench", "--case", "no_such_case"]) == 2
    assert "no case matches" in capsys.readouterr().err


def test_bench_without_gl_prints_the_cpu_column_alone(monkeypatch, capsys):
    from softxenon.gl import GLUnavailable, renderer

    def no_gl(backend, gallivm_perf=None):
        raise GLUnavailable("no OpenGL egl stack (test)")

    monkeypatch.setattr(renderer, "create_context", no_gl)
    assert main(["bench", "--case", "sphere_1k_640", "--frames", "1", "--size-scale", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "CPU column only" in out
    assert "cpu ms" in out and "gl ms" not in out
    assert main(["bench", "--case", "sphere_1k_640", "--frames", "1", "--size-scale", "0.1", "--json"]) == 0
    [row] = json.loads(capsys.readouterr().out)["cases"]
    assert row["cpu_ms"] > 0 and "gl_ms" not in row and "ratio" not in row
