"""``softxenon bench --case load`` (softxenon/loadbench.py): the generated files and the
report, on small files (the real ones take minutes)."""

from __future__ import annotations

import numpy as np

from softxenon import loadbench
from softxenon.obj import load_obj


def test_the_generated_spheres_are_the_issues_files_in_small(tmp_path):
    tri = load_obj(loadbench.write_sphere_obj(tmp_path / "t.obj", 10, 5, "triangles"))
    assert tri.stats["positions"] == tri.stats["texcoords"] == tri.stats["normals"] == 11 * 6
    assert tri.stats["faces_by_arity"] == {3: 2 * 10 * 5}
    quad = load_obj(loadbench.write_sphere_obj(tmp_path / "q.obj", 10, 5, "quads"))
    assert quad.stats["faces_by_arity"] == {4: 10 * 5} and quad.stats["texcoords"] == 0
    bumpy = load_obj(loadbench.write_sphere_obj(tmp_path / "b.obj", 10, 5, "bumpy_quads"))
    assert bumpy.stats["texcoords"] == 11 * 6 and bumpy.stats["concave_faces"] > 0
    again = load_obj(loadbench.write_sphere_obj(tmp_path / "b2.obj", 10, 5, "bumpy_quads"))
    assert np.array_equal(bumpy.vertices, again.vertices)  # the same file every time


def test_measure_reports_both_loaders_or_says_trimesh_is_missing(monkeypatch):
    result = loadbench.measure(runs=1, files={"tiny.obj": (8, 4, "triangles")}, commands=False)
    row = result["files"]["tiny.obj"]
    assert row["softxenon_seconds"]["median"] > 0 and row["softxenon_peak_mb"]["median"] > 10
    text = loadbench.format_load(result)
    assert "tiny.obj" in text and "MB/s" in text
    if result["trimesh"]:
        assert row["trimesh_seconds"]["median"] > 0 and "softxenon / trimesh" in text
    monkeypatch.setattr(loadbench, "trimesh_version", lambda: None)
    result = loadbench.measure(runs=1, files={"tiny.obj": (8, 4, "triangles")}, commands=False)
    assert result["files"]["tiny.obj"]["trimesh"] == []
    assert "trimesh is not installed: pip install softxenon[bench]" in loadbench.format_load(result)
