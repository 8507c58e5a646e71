"""The OpenGL reference renderer (Mesa llvmpipe, headless).

Skipped only when no GL stack can be made here; on CI (the CI environment variable set)
the Debian packages are installed, so a missing stack is a failure there, not a skip.
"""

import numpy as np
import pytest

from conftest import need_gl
from softxenon.gl import context as glcontext
from softxenon.gl.cases import GL_REPRODUCE_LEVELS, load_cases

pytestmark = pytest.mark.gl
CASES = load_cases()


@pytest.fixture(scope="module")
def gl():
    need_gl("egl")
    from softxenon.gl import GLRenderer

    renderer = GLRenderer("egl")
    yield renderer
    renderer.release()


def tiny_scene(size=(64, 48), shading="phong"):
    from softxenon.scene import Camera, Scene

    return Scene(size=size, shading=shading, background=(0.2, 0.4, 0.6),
                 camera=Camera(position=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0)))


def quad_draw(texture=None, filter="nearest", unlit=False, colour=(1.0, 0.5, 0.25)):
    from softxenon.scene import Draw, MaterialParams
    from softxenon.textures import WHITE_TEXTURE

    v = np.array([[-1, -1, 0, 0, 0, 0, 0, 1], [1, -1, 0, 1, 0, 0, 0, 1],
                  [1, 1, 0, 1, 1, 0, 0, 1], [-1, 1, 0, 0, 1, 0, 0, 1]], np.float32)
    i = np.array([0, 1, 2, 0, 2, 3], np.uint32)
    return Draw("quad", v, i, np.eye(4), MaterialParams(), WHITE_TEXTURE if texture is None else texture,
                filter, unlit=unlit, colour=colour)


def test_clear_and_readback_orientation(gl):
    """Row 0 of the returned image is the top: a quad in the top half shows up there."""
    scene = tiny_scene()
    d = quad_draw(unlit=True)
    d.model = np.diag([2.0, 0.5, 1.0, 1.0])
    d.model[1, 3] = 0.6
    img = gl.render(scene, draws=[d])
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert tuple(img[-1, 0]) == (51, 102, 153)          # background: round(c * 255)
    top = np.nonzero((img == (255, 128, 64)).all(axis=2).any(axis=1))[0]
    assert top.size and top.max() < 24                  # drawn in the top half only


def test_texture_row_zero_is_v_zero(gl):
    """Texture row 0 (v = 0) lands at the bottom of an upright quad: no flip on upload."""
    tex = np.zeros((2, 1, 4), np.uint8)
    tex[0] = (255, 0, 0, 255)   # row 0: red, v in [0, 0.5)
    tex[1] = (0, 0, 255, 255)   # row 1: blue
    scene = tiny_scene()
    scene.light.ambient = (1.0, 1.0, 1.0)
    d = quad_draw(tex)
    d.material.ambient, d.material.diffuse, d.material.specular = (1.0, 1.0, 1.0), (0, 0, 0), (0, 0, 0)
    img = gl.render(scene, draws=[d])
    assert tuple(img[30, 32]) == (255, 0, 0) and tuple(img[18, 32]) == (0, 0, 255)


def test_renderer_reuses_uploads(gl):
    case = next(c for c in CASES if c.name == "xenon_front_phong")
    scene = case.scene()
    first = gl.render(scene)
    n = (len(gl._buffers), len(gl._textures), len(gl._vaos))
    second = gl.render(scene)
    assert (len(gl._buffers), len(gl._textures), len(gl._vaos)) == n
    assert np.array_equal(first, second)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_opengl_reproduces_the_committed_image(gl, case):
    from softxenon.compare import compare_images, load_image

    image = gl.render(case.scene())
    m = compare_images(image, load_image(case.image_path))
    assert m["max_abs"] <= GL_REPRODUCE_LEVELS, f"{case.name}: {m}"


def test_osmesa_matches_egl(gl):
    need_gl("osmesa")
    from softxenon.gl import GLRenderer

    case = next(c for c in CASES if c.name == "checker_grazing_mipmap")
    scene = case.scene()
    with GLRenderer("osmesa") as osmesa:
        other = osmesa.render(scene)
    assert np.array_equal(other, gl.render(scene))


def test_reference_command(gl, tmp_path):
    from softxenon.cli import main
    from softxenon.compare import load_image

    out = tmp_path / "ref.png"
    assert main(["reference", "reference/fixtures/checker_plane.toml", "-o", str(out), "--size", "80x60",
                 "--shading", "gouraud", "-q"]) == 0
    assert load_image(out).shape == (60, 80, 3)
    assert not list(tmp_path.glob(".*.tmp"))  # written atomically


def test_missing_stack_names_the_packages(monkeypatch, capsys):
    import ctypes.util

    from softxenon.cli import main

    real = ctypes.util.find_library
    monkeypatch.setattr(ctypes.util, "find_library", lambda n: None if n == "EGL" else real(n))
    assert main(["reference", "-o", "x.png"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "libegl1 libgl1 libgl1-mesa-dri" in err


def test_unknown_backend_is_a_user_error():
    from softxenon.errors import SoftxenonError

    with pytest.raises(SoftxenonError, match="backend"):
        glcontext.create_context("vulkan")


def _window_triangle(scene, pts, colour):
    """A Draw whose vertices sit at window coordinates ``pts`` (y up), depth 0."""
    from softxenon.scene import Draw, MaterialParams
    from softxenon.textures import WHITE_TEXTURE

    w, h = scene.size
    inv = np.linalg.inv(scene.camera.projection_matrix(w / h) @ scene.camera.view_matrix())
    v = np.zeros((3, 8), np.float32)
    for k, (x, y) in enumerate(pts):
        v[k, :3] = (x / w * 2 - 1, y / h * 2 - 1, 0.0)
    return Draw("t", v, np.array([0, 1, 2], np.uint32), inv, MaterialParams(), WHITE_TEXTURE, "nearest",
                unlit=True, colour=colour)


@pytest.mark.parametrize("edge", ["horizontal", "vertical", "diagonal"])
def test_fill_rule_matches_llvmpipe(gl, edge):
    """Two triangles share an edge running exactly through pixel centres: the CPU gives
    those pixels to the same triangle as llvmpipe (bottom-left rule, y up)."""
    from softxenon.render import Renderer
    from softxenon.scene import Camera, Scene

    scene = Scene(size=(32, 32), camera=Camera(position=(0, 0, 3), target=(0, 0, 0)))
    a, b = {
        "horizontal": ([(2, 10.5), (30, 10.5), (16, 25)], [(2, 10.5), (16, 1), (30, 10.5)]),
        "vertical": ([(10.5, 2), (10.5, 30), (1, 16)], [(10.5, 2), (25, 16), (10.5, 30)]),
        "diagonal": ([(2.5, 2.5), (28.5, 28.5), (2.5, 28.5)], [(2.5, 2.5), (28.5, 2.5), (28.5, 28.5)]),
    }[edge]
    draws = [_window_triangle(scene, a, (1, 0, 0)), _window_triangle(scene, b, (0, 1, 0))]
    assert np.array_equal(Renderer().render(scene, draws=draws), gl.render(scene, draws=draws))
