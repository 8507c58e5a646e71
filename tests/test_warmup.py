"""Compiling ahead (softxenon.warmup): the jobs a scene needs, what a job compiles, and
workers that fail.  The cold start itself runs in test_render (a first run in a fresh
cache) and test_viewer_xvfb (the viewer staying live while it compiles)."""

from pathlib import Path

import numpy as np

import softxenon
from softxenon import warmup
from softxenon.raster import program as programs
from softxenon.raster.pipeline import Pipeline
from softxenon.scene import Draw, Light, MaterialParams
from softxenon.shaders import GOURAUD, PHONG, UNLIT, ShaderProgram, make_uniforms
from softxenon.textures import WHITE_TEXTURE


def _draw(filter, unlit=False):
    return Draw(name=filter, vertices=np.zeros((0, 8), np.float32), indices=np.zeros(0, np.uint32),
                model=np.eye(4), material=MaterialParams(), texture=WHITE_TEXTURE, filter=filter, unlit=unlit)


def test_jobs_are_each_program_with_its_draws_filters_in_order(monkeypatch):
    monkeypatch.setattr(programs, "has_disk_cache", lambda module, texture=None: False)  # a cold cache
    draws = [_draw("mipmap"), _draw("linear"), _draw("mipmap"), _draw("nearest", unlit=True)]
    assert warmup.filters_of(PHONG, draws) == ["linear", "mipmap"]
    assert warmup.filters_of(UNLIT, draws) == ["nearest"]
    assert warmup.needed_jobs([PHONG, UNLIT, GOURAUD], draws) == [
        ("phong", "linear"), ("phong", "mipmap"), ("unlit", "nearest"), ("gouraud", "linear"), ("gouraud", "mipmap")]
    # a program a worker could not import by name is compiled where it is drawn
    mine = ShaderProgram("mine", PHONG.vertex, PHONG.fragment, PHONG.varyings)
    assert warmup.needed_jobs([mine], draws) == []


def test_the_jobs_planned_from_the_scene_file_are_those_its_draws_need(monkeypatch, tmp_path):
    """The viewer starts its warm-up before reading any mesh (scene.planned_draws): the
    jobs must be those of the draws prepare() then makes, for the bundled scene and for
    an OBJ file; the loader's job comes first while its kernels are not on disk."""
    from softxenon.render import switchable_programs
    from softxenon.scene import planned_draws, prepare, scene_outline
    monkeypatch.setattr(programs, "has_disk_cache", lambda module, texture=None: False)  # a cold cache
    model = tmp_path / "tri.obj"
    model.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    for path in (None, model):
        outline = scene_outline(path)
        plans, draws = planned_draws(outline), prepare(outline)
        assert warmup.needed_jobs(switchable_programs("phong", plans), plans) == \
            warmup.needed_jobs(switchable_programs("phong", draws), draws)
    assert len(planned_draws(scene_outline(model))) == 1  # no light marker in a model's scene
    from softxenon import obj
    monkeypatch.setattr(obj, "loader_on_disk", lambda: False)
    assert warmup.loader_jobs() == [warmup.LOADER]
    monkeypatch.setattr(obj, "loader_on_disk", lambda: True)
    assert warmup.loader_jobs() == []


def test_compile_covers_what_a_draw_runs():
    """Pipeline.compile (what a worker's job runs) must compile exactly the kernels a draw
    then calls, else the frame compiles after all.  A program of its own name, so that its
    kernels start with no signature in this process."""
    probe = ShaderProgram("phong_compile_probe", PHONG.vertex, PHONG.fragment, PHONG.varyings)
    linked = programs.link(probe)
    texture = warmup._texture("linear")
    eye = np.eye(4)
    uniforms = make_uniforms(eye, eye, eye, (0.0, 0.0, 1.0), Light(), MaterialParams())
    Pipeline(8, 8).compile(probe, uniforms, texture)
    kernels = (linked.run_vertex_shader, linked.draw_triangles)
    compiled = [list(k.signatures) for k in kernels]
    assert all(len(s) == 1 for s in compiled)
    vertices = np.array([[-1, -1, 0, 0, 0, 0, 0, 1], [1, -1, 0, 1, 0, 0, 0, 1], [0, 1, 0, 0.5, 1, 0, 0, 1]],
                        dtype=np.float32)
    for threads in (1, 2):
        pipeline = Pipeline(64, 48, threads=threads)
        stats = pipeline.draw(probe, vertices, np.arange(3, dtype=np.uint32), uniforms, texture)
        assert stats.fragments > 0
        assert [list(k.signatures) for k in kernels] == compiled, "a draw compiled what compile() did not"


def test_a_failed_job_counts_as_done_with_a_warning(capsys):
    w = warmup.Warmup([("no_such_program", "linear")])
    try:
        w.wait(["no_such_program"])
        assert not w.pending("no_such_program")
    finally:
        w.close()
    err = capsys.readouterr().err
    assert "compiling no_such_program for linear textures in the background failed (KeyError" in err
    assert "compiled where first used" in err


def test_worker_env_finds_this_softxenon(monkeypatch):
    monkeypatch.setenv("PYTHONPATH", "/elsewhere")
    monkeypatch.setenv("SOFTXENON_CACHE_DIR", "/some/cache")
    env = warmup._worker_env()
    first, rest = env["PYTHONPATH"].split(":", 1)
    assert Path(first) == Path(softxenon.__file__).resolve().parent.parent and rest == "/elsewhere"
    assert env["SOFTXENON_CACHE_DIR"] == "/some/cache"  # the caches (and numba's CPU settings) carry over

