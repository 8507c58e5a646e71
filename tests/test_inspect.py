"""Pixel history (softxenon inspect): the fragments at a pixel in draw order, their depth
tests, and the winner, checked against scenes whose answers are worked out by hand and
against the rendered image and framebuffer of the Xenon scene."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import need_gl
from softxenon.cli import main
from softxenon.pixel_history import frame_geometry, history_text, pixel_history
from softxenon.raster.setup import CULL_NONE
from softxenon.render import Renderer
from softxenon.scene import DEFAULT_SCENE, load_scene, prepare
from softxenon.shaders import PHONG

QUAD_OBJ = """v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""
# eight colours, as 8-bit levels: an ambient coefficient k / 255 lands on level k
COLOURS = [(200, 30, 30), (30, 200, 30), (30, 30, 200), (200, 200, 30), (200, 30, 200), (30, 200, 200),
           (120, 60, 10), (250, 250, 250)]
EYE_Z, NEAR, FAR = 3.0, 0.1, 100.0
SIZE = (64, 48)


def write_quads(folder, zs, size=SIZE, half=20.0, shading="phong"):
    """A scene of square quads facing the camera, one per z in ``zs``, drawn in that
    order, each 2 * half wide (20: far past the screen's edges, so the clip stage cuts
    them at its guard band), lit by ambient light alone in colour COLOURS[k]."""
    (folder / "quad.obj").write_text(QUAD_OBJ)
    text = [f"[render]\nsize = [{size[0]}, {size[1]}]\nshading = \"{shading}\"\nbackground = [0.0, 0.0, 0.0]",
            f"[camera]\nposition = [0.0, 0.0, {EYE_Z}]\ntarget = [0.0, 0.0, 0.0]\nfov = 45.0\n"
            f"near = {NEAR}\nfar = {FAR}",
            "[light]\nposition = [0.0, 0.0, 5.0]"]
    for k, z in enumerate(zs):
        ka = ", ".join(f"{c / 255.0!r}" for c in COLOURS[k])
        text.append(f"[[objects]]\nname = \"quad{k}\"\nmesh = \"quad.obj\"\nfilter = \"nearest\"\n"
                    f"position = [0.0, 0.0, {z}]\nscale = {half}\n"
                    f"material = {{ ambient = [{ka}], diffuse = [0.0, 0.0, 0.0], specular = [0.0, 0.0, 0.0], "
                    f"shininess = 1.0 }}")
    path = folder / "quads.toml"
    path.write_text("\n\n".join(text) + "\n")
    return path


def window_depth(distance):
    """GL's window depth of a point ``distance`` in front of the eye (perspective, depth
    range [0, 1])."""
    z_ndc = (FAR + NEAR) / (FAR - NEAR) - 2.0 * FAR * NEAR / ((FAR - NEAR) * distance)
    return 0.5 * z_ndc + 0.5


BACK_TO_FRONT = [-0.1 * k for k in range(7, -1, -1)]  # quad0 the farthest, quad7 the nearest


def test_eight_quads_back_to_front_all_pass(tmp_path):
    scene = load_scene(write_quads(tmp_path, BACK_TO_FRONT))
    h = pixel_history(scene, 32, 24, reference=False)
    assert [f.object for f in h.fragments] == [f"quad{k}" for k in range(8)]
    assert [f.depth_test for f in h.fragments] == ["pass"] * 8
    # the pixel centre (32.5, 23.5) from the bottom-left is right of and below the
    # diagonal from vertex 1 to vertex 3: triangle 0 of each quad
    assert [f.triangle for f in h.fragments] == [0] * 8
    for f, z in zip(h.fragments, BACK_TO_FRONT):
        assert abs(f.depth - window_depth(EYE_Z - z)) < 1e-6, (f.depth, window_depth(EYE_Z - z))
        assert abs(sum(f.barycentrics) - 1.0) < 1e-6 and min(f.barycentrics) > 0.0
    depths = [f.depth for f in h.fragments]
    assert depths == sorted(depths, reverse=True)  # each nearer than the one before
    assert h.winner.object == "quad7"
    assert h.winner.colour == h.image_colour == COLOURS[7]
    assert h.terms_colour == COLOURS[7]
    assert h.winner.ambient == pytest.approx([c / 255.0 for c in COLOURS[7]], abs=1e-6)
    assert h.winner.diffuse == h.winner.specular == (0.0, 0.0, 0.0)
    assert h.winner.texel == (1.0, 1.0, 1.0)  # untextured: white


def test_eight_quads_front_to_back_one_pass_seven_fail(tmp_path):
    zs = BACK_TO_FRONT[::-1]  # quad0 the nearest
    scene = load_scene(write_quads(tmp_path, zs))
    for x, y in ((32, 24), (0, 0), (63, 47), (5, 40)):
        h = pixel_history(scene, x, y, reference=False)
        assert [f.object for f in h.fragments] == [f"quad{k}" for k in range(8)]
        assert [f.depth_test for f in h.fragments] == ["pass"] + ["fail"] * 7
        assert h.winner.object == "quad0" and h.winner.colour == h.image_colour == COLOURS[0]
        for f, z in zip(h.fragments, zs):
            assert abs(f.depth - window_depth(EYE_Z - z)) < 1e-6


def test_an_equal_depth_fails_the_less_test(tmp_path):
    """Two quads at the same depth: the second's fragments are not nearer, so GL_LESS
    rejects them and the first keeps the pixel."""
    scene = load_scene(write_quads(tmp_path, [-0.5, -0.5]))
    h = pixel_history(scene, 20, 30, reference=False)
    assert [(f.object, f.depth_test) for f in h.fragments] == [("quad0", "pass"), ("quad1", "fail")]
    assert h.fragments[0].depth == h.fragments[1].depth
    assert h.winner.object == "quad0" and h.image_colour == COLOURS[0]


def test_a_pixel_nothing_covers(tmp_path):
    scene = load_scene(write_quads(tmp_path, [-1.0], half=0.1))  # a small quad in the middle
    h = pixel_history(scene, 2, 2, reference=False)
    assert h.fragments == [] and h.winner is None and h.image_colour == (0, 0, 0)
    assert "no fragment covered it" in history_text(h)
    assert pixel_history(scene, 32, 24, reference=False).winner.object == "quad0"


@pytest.fixture(scope="module")
def xenon_frames():
    """The Xenon scene rendered in both shadings, with its renderer's framebuffer."""
    frames = {}
    for shading in ("phong", "gouraud"):
        scene = load_scene(DEFAULT_SCENE).with_options(size=(400, 300), shading=shading)
        renderer = Renderer()
        draws = prepare(scene, renderer.resources)
        image = renderer.render(scene, draws=draws)
        fb = renderer.pipeline.framebuffer
        first_tags = [s.first_tag for _, s in renderer.last_stats]
        frames[shading] = scene, renderer, draws, image, fb.depth.copy(), fb.ids.copy(), first_tags
    return frames


def xenon_pixels():
    rng = np.random.default_rng(20)
    grid = [(x, y) for x in range(180, 230, 7) for y in range(160, 230, 7)]  # the ship and around it
    return grid + list(zip(rng.integers(0, 400, 60).tolist(), rng.integers(0, 300, 60).tolist()))


@pytest.mark.parametrize("shading", ["phong", "gouraud"])
def test_the_history_matches_the_image_and_the_framebuffer(xenon_frames, shading):
    """On 130 pixels of the Xenon scene: the winner's colour is the image's pixel exactly,
    its depth is the depth buffer's and its triangle the one whose tag the pixel holds;
    the lighting terms give the pixel within 1 level."""
    scene, renderer, draws, image, depth, ids, first_tags = xenon_frames[shading]
    counts = []
    for x, y in xenon_pixels():
        h = pixel_history(scene, x, y, renderer=renderer, draws=draws, image=image, reference=False)
        row = 299 - y
        passed = [f for f in h.fragments if f.depth_test == "pass"]
        counts.append(len(h.fragments))
        if not passed:
            assert ids[row, x] == 0  # nothing drawn there: the tag of no triangle
            continue
        last = passed[-1]
        assert h.winner.colour == h.image_colour == tuple(image[y, x]), (x, y)
        assert np.float32(last.depth) == depth[row, x], (x, y)
        assert int(ids[row, x]) == first_tags[last.draw] + last.setup, (x, y)
        assert h.terms_colour is not None
        assert np.abs(np.subtract(h.terms_colour, h.image_colour)).max() <= 1, (x, y, h.terms_colour)
        assert abs(sum(last.barycentrics) - 1.0) < 1e-5
        # the depth tests are GL_LESS against what the passes before left
        nearest = 1.0
        for f in h.fragments:
            assert (f.depth_test == "pass") == (f.depth < nearest)
            nearest = min(nearest, f.depth)
    assert max(counts) >= 3  # the grid crosses the ship over the star field


def test_a_pixel_centre_on_a_shared_edge_is_in_one_history_line(tmp_path):
    """A quad whose diagonal runs through pixel centres: 63 x 63 pixels, a 90 degree field
    of view, the quad half as wide as the view, so its corners land on window (15.75,
    15.75) and (47.25, 47.25) and the diagonal through them on every centre (k + 0.5,
    k + 0.5).  The fill rule gives those to the triangle the diagonal is a left edge of,
    triangle 0 (vertices 1 2 3: the lower right one); the centres one row above are
    triangle 1's."""
    (tmp_path / "quad.obj").write_text(QUAD_OBJ)
    (tmp_path / "edge.toml").write_text(
        "[render]\nsize = [63, 63]\n[camera]\nposition = [0.0, 0.0, 3.0]\nfov = 90.0\n"
        "[[objects]]\nname = \"quad\"\nmesh = \"quad.obj\"\nscale = 1.5\n")
    scene = load_scene(tmp_path / "edge.toml")
    renderer = Renderer()
    draws = prepare(scene, renderer.resources)
    image = renderer.render(scene, draws=draws)
    for k in (16, 30, 31, 45):
        on = pixel_history(scene, k, 62 - k, renderer=renderer, draws=draws, image=image, reference=False)
        above = pixel_history(scene, k, 61 - k, renderer=renderer, draws=draws, image=image, reference=False)
        assert [(f.triangle, f.depth_test) for f in on.fragments] == [(0, "pass")], k
        assert [(f.triangle, f.depth_test) for f in above.fragments] == [(1, "pass")], k
        assert on.fragments[0].barycentrics[1] == pytest.approx(0.0, abs=1e-6)  # on the edge from vertex 1 to 3


@pytest.mark.parametrize("rotation", [-90.0, 90.0])
def test_the_winner_barycentrics_rebuild_its_varyings_through_clipping(tmp_path, rotation):
    """A floor that reaches behind the camera is cut by the near plane, so its fragments
    come from triangles the clip stage made.  Their barycentrics are over the mesh
    triangle's own vertices: applied to those vertices' world positions they give the
    winner's interpolated world position (Phong's varying).  Turned the other way
    (rotation 90) the camera sees its back: setup swaps its triangles' vertices, and the
    barycentrics still follow the mesh's order."""
    (tmp_path / "floor.obj").write_text(QUAD_OBJ)
    (tmp_path / "floor.toml").write_text(
        "[render]\nsize = [64, 48]\n[camera]\nposition = [0.0, 1.0, 0.0]\ntarget = [0.0, 0.9, -1.0]\n"
        "near = 0.1\nfar = 100.0\n[light]\nposition = [0.0, 5.0, -5.0]\n"
        f"[[objects]]\nname = \"floor\"\nmesh = \"floor.obj\"\nrotation = [{rotation}, 0.0, 0.0]\nscale = 30.0\n")
    scene = load_scene(tmp_path / "floor.toml")
    renderer = Renderer()
    draws = prepare(scene, renderer.resources)
    image = renderer.render(scene, draws=draws)
    world = (draws[0].model @ np.c_[draws[0].vertices[:, :3], np.ones(4)].T).T[:, :3]
    corners = draws[0].indices.reshape(-1, 3)
    for x, y in ((32, 47), (3, 40), (60, 30), (32, 30)):
        h = pixel_history(scene, x, y, renderer=renderer, draws=draws, image=image, reference=False)
        assert len(h.fragments) == 1 and h.winner.colour == h.image_colour, (x, y)
        f = h.fragments[0]
        rebuilt = np.asarray(f.barycentrics) @ world[corners[f.triangle]]
        assert rebuilt == pytest.approx(h.winner.varyings["world_pos"], abs=2e-3), (x, y)
    assert frame_geometry(scene, PHONG, draws, renderer, CULL_NONE)[0].clipped, "nothing was clipped"


@pytest.mark.parametrize("seed,cull", [(1, False), (2, True), (3, False)])
def test_every_pixel_of_random_triangles_matches_the_pipeline(seed, cull):
    """Random triangles around the camera (some behind it, some cut by the near plane or
    the guard band, both windings), every pixel of a 40 x 30 frame: the passes the history
    counts for each draw are the pipeline's own DrawStats.depth_passed, and each winner
    is the pixel's tag, depth and colour."""
    from softxenon.scene import Camera, Draw, MaterialParams, Scene
    from softxenon.textures import checker_texture

    rng = np.random.default_rng(seed)
    scene = Scene(size=(40, 30), camera=Camera(position=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0), near=0.5,
                                               far=20.0))
    texture = checker_texture()
    draws = []
    for k in range(4):
        v = np.zeros((9, 8), np.float32)
        v[:, 0:2] = rng.uniform(-6, 6, (9, 2))
        v[:, 2] = rng.uniform(-12, 2, 9)
        v[:, 3:5] = rng.uniform(0, 3, (9, 2))
        v[:, 5:8] = rng.normal(size=(9, 3))
        draws.append(Draw(f"d{k}", v, rng.permutation(9).astype(np.uint32), np.eye(4), MaterialParams(), texture,
                          ("nearest", "linear", "mipmap")[k % 3]))
    renderer = Renderer()
    image = renderer.render(scene, cull_back=cull, draws=draws)
    fb = renderer.pipeline.framebuffer
    passes = [0] * len(draws)
    for y in range(30):
        for x in range(40):
            h = pixel_history(scene, x, y, cull_back=cull, renderer=renderer, draws=draws, image=image,
                              reference=False)
            tag = int(fb.ids[29 - y, x])
            passed = [f for f in h.fragments if f.depth_test == "pass"]
            for f in passed:
                passes[f.draw] += 1
            if not passed:
                assert tag == 0, (x, y)
                continue
            last = passed[-1]
            assert tag == renderer.last_stats[last.draw][1].first_tag + last.setup, (x, y)
            assert np.float32(last.depth) == fb.depth[29 - y, x], (x, y)
            assert h.winner.colour == h.image_colour, (x, y)
            assert np.abs(np.subtract(h.terms_colour, h.image_colour)).max() <= 1, (x, y)
    assert passes == [stats.depth_passed for _, stats in renderer.last_stats]
    assert sum(passes) > 300  # most of the frame is covered, often more than once


# --- the command ------------------------------------------------------------------------

def test_inspect_json(tmp_path, capsys):
    scene = write_quads(tmp_path, BACK_TO_FRONT)
    assert main(["inspect", str(scene), "--pixel", "32,24", "--json", "--no-reference"]) == 0
    out, _ = capsys.readouterr()
    d = json.loads(out)  # exactly one object
    assert {"pixel", "fragments", "winner", "image_colour", "reference_colour"} <= set(d)
    assert d["pixel"] == [32, 24] and d["reference_colour"] is None
    assert len(d["fragments"]) == 8
    for f in d["fragments"]:
        assert set(f) >= {"object", "triangle", "barycentrics", "depth", "depth_test"}
        assert isinstance(f["object"], str) and isinstance(f["triangle"], int)
        assert isinstance(f["depth"], float) and f["depth_test"] == "pass"
        assert len(f["barycentrics"]) == 3 and all(isinstance(b, float) for b in f["barycentrics"])
    w = d["winner"]
    assert set(w) >= {"object", "triangle", "varyings", "ambient", "diffuse", "specular", "texel", "mip_level",
                      "colour"}
    assert set(w["varyings"]) == {"uv", "world_pos", "normal"}
    assert all(isinstance(c, int) for c in w["colour"]) and w["colour"] == d["image_colour"] == list(COLOURS[7])
    assert isinstance(w["mip_level"], float) and len(w["texel"]) == 3


def test_inspect_text(tmp_path, capsys):
    scene = write_quads(tmp_path, BACK_TO_FRONT[::-1], shading="gouraud")
    assert main(["inspect", str(scene), "--pixel", "10,10", "--no-reference"]) == 0
    out, _ = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0] == "pixel 10,10 of 64x48 (gouraud): 8 fragments, in draw order"
    assert lines[2].split()[:2] == ["1", "quad0"] and lines[2].endswith("pass  <- winner")
    assert all(line.rstrip().endswith("fail") for line in lines[3:10])
    assert "  final        200 30 30  (the image: 200 30 30)" in lines
    assert lines[11].startswith("  v.uv ") and lines[12].startswith("  v.colour ")


@pytest.mark.parametrize("pixel,message", [
    ("64,0", "pixel 64,0 is outside the 64x48 image (x from 0 to 63, y from 0 to 47)"),
    ("=-1,5", "pixel -1,5 is outside the 64x48 image (x from 0 to 63, y from 0 to 47)"),
    ("3", "--pixel must be two whole numbers X,Y (e.g. 400,300), not '3'"),
    ("1.5,2", "--pixel must be two whole numbers X,Y (e.g. 400,300), not '1.5,2'"),
    ("a,b", "--pixel must be two whole numbers X,Y (e.g. 400,300), not 'a,b'"),
])
def test_bad_pixels_are_one_line_and_status_2(tmp_path, capsys, pixel, message):
    scene = write_quads(tmp_path, [-1.0])
    argv = ["inspect", str(scene), f"--pixel{pixel}" if pixel.startswith("=") else "--pixel"]
    argv += [] if pixel.startswith("=") else [pixel]
    assert main(argv + ["--no-reference"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == f"softxenon: error: {message}\n"


def test_a_missing_scene_is_one_line_and_status_2(tmp_path, capsys):
    assert main(["inspect", str(tmp_path / "nope.toml"), "--pixel", "1,1"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == f"softxenon: error: {tmp_path / 'nope.toml'}: scene file not found\n"


# --- OpenGL's value ---------------------------------------------------------------------

@pytest.mark.gl
def test_the_reference_colour_is_close_to_the_image(tmp_path):
    need_gl("egl")
    h = pixel_history(load_scene(write_quads(tmp_path, BACK_TO_FRONT)), 32, 24)
    assert h.reference_colour == h.image_colour == COLOURS[7]
    scene = load_scene(DEFAULT_SCENE).with_options(size=(400, 300))
    for x, y in ((200, 205), (210, 180), (120, 60)):  # the ship, and the star field
        h = pixel_history(scene, x, y)
        assert h.reference_colour is not None
        assert np.abs(np.subtract(h.reference_colour, h.image_colour)).max() <= 2, (x, y, h.reference_colour)
        assert h.to_dict()["reference_difference"] == list(np.subtract(h.reference_colour, h.image_colour))
