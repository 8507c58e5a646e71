"""The toon example (examples/toon.py) plugged in from the command line and from Python."""

import itertools
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import softxenon
from softxenon.render import render
from softxenon.scene import LIGHT_MARKER, load_scene_or_obj, prepare
from conftest import REPO as ROOT

EXAMPLES = ROOT / "examples"
SIZE = (96, 72)


@pytest.fixture(scope="module")
def toon():
    sys.path.insert(0, str(EXAMPLES))  # as load_program does for a file.py:NAME spec
    try:
        import toon as module
        yield module
    finally:
        sys.path.remove(str(EXAMPLES))


@pytest.fixture(scope="module")
def sphere_scene():
    # the light marker: a smooth-shaded icosphere with no MTL, so no texture (white) and
    # the default material; as an OBJ it gets a framing camera and a light above and beside it
    return load_scene_or_obj(LIGHT_MARKER).with_options(size=SIZE)


def expected_toon_levels(scene):
    """Every grey level toon_fragment can make on an untextured object under a white light:
    ambient + diffuse * band + specular * {0, 0.5}, clamped and rounded as the framebuffer does."""
    (draw,) = prepare(scene)
    m, light = draw.material, scene.light
    assert np.all(draw.texture == 255)  # untextured: the white texture
    levels = set()
    for band, spec in itertools.product((0.25, 0.6, 1.0), (0.0, 1.0)):
        c = (light.ambient[0] * m.ambient[0] + light.diffuse[0] * m.diffuse[0] * band
             + 0.5 * light.specular[0] * spec)
        levels.add(int(np.rint(min(max(c, 0.0), 1.0) * 255)))
    return levels


def test_toon_has_only_its_bands_on_an_untextured_sphere(toon, sphere_scene):
    image = render(sphere_scene, program=toon.toon)
    covered = image.max(axis=2) > 0           # ambient alone is 0.1: every object pixel is > 0
    assert covered.mean() > 0.3               # the sphere fills a good part of the frame
    pixels = image[covered]
    assert np.all(pixels[:, 0] == pixels[:, 1]) and np.all(pixels[:, 1] == pixels[:, 2])  # grey light, grey material
    levels = set(np.unique(pixels[:, 0]).tolist())
    assert levels <= expected_toon_levels(sphere_scene)
    # the three diffuse bands all show on a sphere lit from the side, and a hard highlight
    assert len(levels) >= 4
    assert 255 in levels
    # Phong on the same sphere: a smooth ramp of many levels
    phong = render(sphere_scene)
    assert len(np.unique(phong[covered][:, 0])) > 10 * len(levels)


def test_toon_bands_are_nested_around_the_light(toon, sphere_scene):
    # brighter bands sit closer to where the light hits: the mean position of each level
    # moves monotonically towards the highlight as the level rises
    image = render(sphere_scene, program=toon.toon)[..., 0].astype(int)
    ys, xs = np.nonzero(image > 0)
    hi = np.argwhere(image == image.max()).mean(axis=0)
    dist = {}
    for level in np.unique(image[ys, xs]):
        pts = np.argwhere(image == level)
        dist[level] = np.linalg.norm(pts - hi, axis=1).mean()
    ordered = [dist[k] for k in sorted(dist)]
    assert ordered == sorted(ordered, reverse=True)


def test_toon_from_the_command_line_equals_the_api(toon, tmp_path):
    scene_path = ROOT / "assets" / "xenon" / "scene.toml"
    out = tmp_path / "toon.png"
    env = dict(os.environ)
    r = subprocess.run([sys.executable, "-m", "softxenon", "render", str(scene_path), "--shader",
                        str(EXAMPLES / "toon.py") + ":toon", "--size", f"{SIZE[0]}x{SIZE[1]}", "-o", str(out)],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "toon" in r.stderr  # "wrote ... (96x72, toon, ...)"
    cli = np.asarray(Image.open(out).convert("RGB"))
    api = softxenon.render(load_scene_or_obj(scene_path), size=SIZE, program=toon.toon)  # as the README shows
    assert np.array_equal(cli, api)
    # and it is not the built-in Phong image
    assert not np.array_equal(api, render(load_scene_or_obj(scene_path), size=SIZE))


def test_toon_shader_spec_errors_are_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "softxenon", "render", "--shader",
                        str(EXAMPLES / "toon.py") + ":no_such_program", "--size", "8x6",
                        "-o", str(tmp_path / "x.png")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "no_such_program" in r.stderr
    assert not (tmp_path / "x.png").exists()
