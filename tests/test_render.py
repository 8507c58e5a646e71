"""softxenon render and the render API, end to end on real scenes."""

import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import softxenon
from conftest import MODELS
from softxenon.cli import main
from softxenon.render import Renderer
from softxenon.scene import DEFAULT_SCENE, load_scene

SPOT = MODELS / "spot" / "spot_triangulated.obj"


@pytest.fixture(scope="module")
def xenon():
    return load_scene(DEFAULT_SCENE).with_options(size=(200, 150))


def test_cli_render_writes_the_api_image(tmp_path, xenon):
    out = tmp_path / "x.png"
    assert main(["render", "--size", "200x150", "-o", str(out), "-q"]) == 0
    assert np.array_equal(np.asarray(Image.open(out)), softxenon.render(xenon))


@pytest.mark.parametrize("shading", ["phong", "gouraud"])
def test_xenon_scene_renders_a_sane_image(xenon, shading):
    img = softxenon.render(xenon, shading=shading).astype(int)
    assert img.shape == (150, 200, 3)
    background = np.array(xenon.background) * 255
    lit = np.abs(img - background).max(axis=2) > 8
    assert 0.3 < lit.mean() < 1.0   # objects (and stars) cover a good part, not all
    assert img.std() > 20           # textured and lit, not flat


def test_phong_and_gouraud_differ_but_agree_broadly(xenon):
    p = softxenon.render(xenon, shading="phong").astype(int)
    g = softxenon.render(xenon, shading="gouraud").astype(int)
    diff = np.abs(p - g).max(axis=2)
    assert (diff > 0).mean() > 0.05      # per-pixel vs per-vertex lighting shows
    assert np.median(diff) < 10          # but the same scene


def test_light_marker_is_drawn_in_the_lights_diffuse_colour(xenon):
    r = Renderer()
    img = r.render(xenon)
    cam = xenon.camera
    mvp = cam.projection_matrix(200 / 150) @ cam.view_matrix()
    c = mvp @ np.r_[xenon.light.position, 1.0]
    x = int((c[0] / c[3] + 1) / 2 * 200)
    y = int((1 - (c[1] / c[3] + 1) / 2) * 150)
    expected = np.rint(np.clip(xenon.light.diffuse, 0, 1) * 255)
    assert np.array_equal(img[y, x], expected)
    assert r.last_stats[-1][0] == "light" and r.last_stats[-1][1].fragments > 0


@pytest.mark.parametrize("shared_geometry", [False, True])
def test_render_is_the_same_whatever_the_thread_count(xenon, shared_geometry, monkeypatch):
    from softxenon.raster import frame
    from softxenon.raster.pipeline import Pipeline
    if shared_geometry:  # the draws' stages 1-3 shared out between threads, as for big scenes
        monkeypatch.setattr(frame, "PARALLEL_GEOMETRY_MIN", 0)
    one, two = Renderer(), Renderer()
    one.pipeline, two.pipeline = Pipeline(200, 150, threads=1), Pipeline(200, 150, threads=3)
    assert np.array_equal(one.render(xenon), two.render(xenon))


@pytest.mark.parametrize("threads", [1, 2])
def test_render_bgra_is_the_image_in_window_order(xenon, threads):
    """The viewer's form of a frame: an X11 window's pixels, top row first, bytes b, g, r
    and alpha 255; the same pixels as render(), whether read back by the threads' bands
    at resolve or (nothing queued) from the framebuffer."""
    from softxenon.raster.pipeline import Pipeline
    r = Renderer()
    r.pipeline = Pipeline(200, 150, threads=threads)
    image = r.render(xenon)
    bgra = r.render_bgra(xenon)
    assert bgra.shape == (150, 200, 4) and bgra.dtype == np.uint8
    assert np.array_equal(bgra[..., 2::-1], image) and (bgra[..., 3] == 255).all()
    assert np.array_equal(r.pipeline.image_bgra(), bgra)  # nothing queued: read from the framebuffer
    assert bgra[0, 0, :3].tolist() == image[0, 0, ::-1].tolist()  # row 0 is the picture's top, b first


def test_second_run_loads_compiled_kernels_from_disk(tmp_path):
    env = dict(os.environ, SOFTXENON_CACHE_DIR=str(tmp_path / "kernels"), NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    cmd = [sys.executable, "-m", "softxenon", "render", "--size", "40x30", "-o", str(tmp_path / "a.png")]
    first = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert "compiling the phong and unlit shader programs in" in first.stderr  # worker processes
    second = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert second.returncode == 0 and "compiling" not in second.stderr


def test_spot_with_generated_normals_renders_in_both_shadings():
    p = softxenon.render(SPOT, size=(160, 120), shading="phong").astype(int)
    g = softxenon.render(SPOT, size=(160, 120), shading="gouraud").astype(int)
    covered = p.max(axis=2) > 0
    assert 0.1 < covered.mean() < 0.9
    assert np.array_equal(covered, g.max(axis=2) > 0)  # same geometry
    assert p[covered].std() > 10                       # lit: shades vary over the surface
    assert np.median(np.abs(p - g)[covered]) <= 6       # the two lighting models agree broadly
