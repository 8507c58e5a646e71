"""Hostile scenes, end to end (scene file or OBJ -> image): no crash, no out-of-bounds
write, a clear error where the input is invalid.  tests/test_raster_abuse.py does the same
for single draw calls; CI runs both again with NUMBA_BOUNDSCHECK=1 (scripts/test)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from softxenon.errors import SceneError
from softxenon.render import Renderer
from softxenon.scene import load_scene
from conftest import REPO

QUAD = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n"


def write_scene(tmp_path, obj_text, camera="", render="size = [32, 24]", objects="", light=""):
    (tmp_path / "m.obj").write_text(obj_text)
    scene = tmp_path / "s.toml"
    scene.write_text(f"[render]\n{render}\n[camera]\n{camera}\n[light]\n{light}\n"
                     f"[[objects]]\nmesh = 'm.obj'\n{objects}\n")
    return scene


def render(scene_path):
    """(image, renderer): the frame and what each draw did; the colour and depth buffers
    must hold only finite values, depths in [0, 1]."""
    renderer = Renderer()
    image = renderer.render(load_scene(scene_path))
    fb = renderer.pipeline.framebuffer
    assert np.isfinite(fb.color).all(), "NaN/inf reached the colour buffer"
    assert ((fb.depth >= 0) & (fb.depth <= 1)).all()
    return image, renderer


def fragments(renderer) -> int:
    return sum(s.fragments for _, s in renderer.last_stats)


CAMERA = "position = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 60.0"


# ------------------------------------------------------------------------- bad vertices

@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "1e30", "-1e30", "1.#IND"])
def test_hostile_vertex_in_an_obj(tmp_path, bad):
    # the quad's second triangle keeps three good corners and must still be drawn
    text = QUAD.replace("v 1 -1 0", f"v {bad} -1 0")
    image, r = render(write_scene(tmp_path, text, CAMERA))
    (_, stats), = r.last_stats
    assert stats.triangles_in == 2
    assert fragments(r) > 0 and image.any()
    if bad in ("nan", "inf", "-inf", "1.#IND"):
        assert stats.triangles_clipped == 1  # the non-finite triangle is dropped


def test_degenerate_and_sliver_triangles(tmp_path):
    text = ("v 0 0 0\nv 1 0 0\nv 2 0 0\n"            # collinear: zero area
            "v 0 0 0\nv 0 0 0\nv 0 0 0\n"            # one point
            "v -1 0 0\nv 1 0.000001 0\nv -1 0.000002 0\n"  # a sliver, far thinner than a pixel
            "f 1 2 3\nf 4 5 6\nf 7 8 9\n")
    image, r = render(write_scene(tmp_path, text, CAMERA))
    (_, stats), = r.last_stats
    assert stats.triangles_in == 3
    assert fragments(r) <= 32  # the sliver covers at most a row of pixel centres
    assert not image.any() or fragments(r) > 0


def test_every_triangle_behind_the_camera(tmp_path):
    camera = "position = [0.0, 0.0, -3.0]\ntarget = [0.0, 0.0, -10.0]"  # looking away
    image, r = render(write_scene(tmp_path, QUAD, camera))
    (_, stats), = r.last_stats
    assert stats.triangles_clipped == 0 and fragments(r) == 0 and not image.any()


def test_camera_inside_a_closed_mesh(tmp_path):
    cube = "".join(f"v {x} {y} {z}\n" for x in (-1, 1) for y in (-1, 1) for z in (-1, 1))
    cube += "f 1 2 4 3\nf 5 7 8 6\nf 1 5 6 2\nf 3 4 8 7\nf 1 3 7 5\nf 2 6 8 4\n"
    camera = "position = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, -1.0]\nnear = 0.01\nfov = 90.0"
    light = "position = [0.0, 0.0, 0.0]"
    image, r = render(write_scene(tmp_path, cube, camera, light=light))
    assert fragments(r) >= 32 * 24  # the walls all around: every pixel is covered


# ------------------------------------------------------------------------------ camera

@pytest.mark.parametrize("camera,message", [
    ("near = 1.0\nfar = 1.0", r"\[camera\.far\] must be greater than near \(1\.0\), not 1\.0"),
    ("near = 2.0\nfar = 1.0", r"\[camera\.far\] must be greater than near"),
    ("near = 0.0", r"\[camera\.near\] must be between 1e-06 and inf, not 0"),
    ("fov = 0.0", r"\[camera\.fov\] must be between 0\.01 and 179\.0, not 0\.0"),
    ("fov = 180.0", r"\[camera\.fov\] must be between 0\.01 and 179\.0"),
    ("fov = nan", r"\[camera\.fov\] must be a finite number, not nan"),
    ("position = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, 0.0]", r"\[camera\.target\] must differ"),
    ("up = [0.0, 0.0, -1.0]\nposition = [0.0, 0.0, 3.0]", r"\[camera\.up\] must not be parallel"),
])
def test_impossible_cameras_are_scene_errors(tmp_path, camera, message):
    with pytest.raises(SceneError, match=message):
        load_scene(write_scene(tmp_path, QUAD, camera))


@pytest.mark.parametrize("fov", [0.01, 179.0])
def test_extreme_fields_of_view_render(tmp_path, fov):
    # the camera 0.05 from a quad of side 2: at 179 degrees it fills about a fifth of
    # the height; at 0.01 degrees the view is deep inside it
    camera = f"position = [0.0, 0.0, 0.05]\ntarget = [0.0, 0.0, 0.0]\nnear = 0.001\nfov = {fov}"
    image, r = render(write_scene(tmp_path, QUAD, camera))
    if fov == 0.01:
        assert fragments(r) == 32 * 24
    else:
        assert 0 < fragments(r) < 32 * 24 / 4
        assert image[12, 16].any() and not image[0, 0].any()  # a speck in the middle


# ------------------------------------------------------------------------------- sizes

@pytest.mark.parametrize("size,message", [
    ("[0, 0]", r"\[render\.size\] size 0x0 is out of range"),
    ("[-5, 5]", r"\[render\.size\] size -5x5 is out of range"),
    ("[16385, 1]", r"\[render\.size\] size 16385x1 is out of range"),
    ("[8.5, 8]", r"\[render\.size\] must be whole numbers"),
])
def test_impossible_sizes_are_scene_errors(tmp_path, size, message):
    with pytest.raises(SceneError, match=message):
        load_scene(write_scene(tmp_path, QUAD, CAMERA, render=f"size = {size}"))


def test_1x1_render(tmp_path):
    image, r = render(write_scene(tmp_path, QUAD, CAMERA, render="size = [1, 1]"))
    assert image.shape == (1, 1, 3) and fragments(r) == 1


@pytest.mark.skipif(os.environ.get("NUMBA_BOUNDSCHECK") == "1",
                    reason="a memory check; bounds are covered by the other sizes, and a "
                           "bounds-checked 8192x8192 frame (with a fresh compile) takes ~50 s")
def test_8192_square_render_keeps_memory_sane(tmp_path):
    # In a fresh process, so its peak memory is this render's: the colour (768 MiB) and
    # depth (256 MiB) buffers plus the image (192 MiB), not several full-size temporaries.
    write_scene(tmp_path, QUAD, CAMERA, render="size = [8192, 8192]")
    code = (
        "import resource, sys, numpy as np\n"
        "from softxenon.render import Renderer\n"
        "from softxenon.scene import load_scene\n"
        f"img = Renderer().render(load_scene({str(tmp_path / 's.toml')!r}))\n"
        "assert img.shape == (8192, 8192, 3) and img.dtype == np.uint8\n"
        "assert img[4096, 4096].any() and not img[0, 0].any()\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, cwd=REPO)
    assert out.returncode == 0, out.stderr
    peak_mib = int(out.stdout.split()[-1]) / 1024
    assert peak_mib < 2048, f"peak {peak_mib:.0f} MiB"


# ------------------------------------------------------------------- materials, textures

@pytest.mark.parametrize("shininess", [0.0, 1e6])
def test_extreme_shininess(tmp_path, shininess):
    objects = (f"material = {{ diffuse = [0.5, 0.5, 0.5], specular = [1.0, 1.0, 1.0], "
               f"shininess = {shininess} }}")
    camera = "position = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 90.0"
    image, r = render(write_scene(tmp_path, QUAD, camera, objects=objects,
                                  light="position = [0.0, 0.0, 2.0]"))
    assert fragments(r) > 0 and image.any()


@pytest.mark.parametrize("side,filter", [(1, "mipmap"), (1, "nearest"), (8192, "linear"),
                                         (8192, "nearest"), (8192, "mipmap")])
def test_extreme_texture_sizes(tmp_path, side, filter):
    texels = np.zeros((side, side, 3), np.uint8)
    texels[..., 0] = 255  # red
    if side > 1:
        texels[: side // 2, :, 1] = 255  # top half yellow
    Image.fromarray(texels).save(tmp_path / "t.png", compress_level=1)
    objects = (f"texture = 't.png'\nfilter = '{filter}'\nmaterial = {{ ambient = [1.0, 1.0, "
               "1.0], diffuse = [0.0, 0.0, 0.0], specular = [0.0, 0.0, 0.0] }")
    camera = "position = [0.0, 0.0, 1.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 60.0"
    image, r = render(write_scene(tmp_path, QUAD, camera, objects=objects))
    assert fragments(r) == 32 * 24
    assert (image[..., 0] == 255).all() and not image[..., 2].any()
    if side > 1:  # the picture's top half is at the top of the frame (v up)
        assert (image[:10, :, 1] == 255).all() and not image[-10:, :, 1].any()

