"""Buffer views (softxenon/views.py): hand-computed scenes, the values `--raw` writes, and
the normal image left alone."""

import numpy as np
import pytest

from softxenon import cli, views
from softxenon.render import Renderer
from softxenon.scene import load_scene_or_obj
from rasterkit import camera_scene, quad_draw, stacked_quads

W, H = 32, 24


@pytest.fixture(scope="module")
def renderer():
    return Renderer()  # one for the module: its pipeline and textures are reused


def view(renderer, scene, name, draws):
    return views.render_view(scene, name, renderer, draws=draws)


def screen_quad(texture=None, filter="nearest", size=(W, H), z=-1.0):
    """One quad exactly filling the view of camera_scene (fov 90) at distance -z, uv 0..1
    across it: pixel (x, y) from the bottom-left has its centre at uv ((x + 0.5) / w, (y + 0.5) / h)."""
    a = -z * size[0] / size[1]
    return quad_draw("screen", [(-a, z, z), (a, z, z), (a, -z, z), (-a, -z, z)], texture=texture, filter=filter)


# --- overdraw -------------------------------------------------------------------------------

def test_eight_quads_back_to_front_pass_eight_times(renderer):
    scene, draws = stacked_quads(8, size=(W, H))
    v = view(renderer, scene, "overdraw", draws)
    assert v.values.dtype == np.int32 and v.values.shape == (H, W)
    assert v.values[H // 2, W // 2] == 8
    assert (v.values == 8).all()  # every quad covers every pixel, each nearer than the last


def test_eight_quads_front_to_back_pass_once(renderer):
    scene, draws = stacked_quads(8, front_to_back=True, size=(W, H))
    v = view(renderer, scene, "overdraw", draws)
    assert v.values[H // 2, W // 2] == 1
    assert (v.values == 1).all()


def test_overdraw_counts_only_that_frame_and_leaves_the_next_alone(renderer):
    scene, draws = stacked_quads(3, size=(W, H))
    before = renderer.render(scene, draws=draws)
    assert (view(renderer, scene, "overdraw", draws).values == 3).all()
    assert (view(renderer, scene, "overdraw", draws).values == 3).all()  # counted from the clear
    assert renderer.pipeline.framebuffer.overdraw is None  # normal frames count nothing
    assert np.array_equal(renderer.render(scene, draws=draws), before)


def test_overdraw_picture_has_a_legend_and_one_colour_per_count(renderer):
    scene, draws = stacked_quads(8, size=(160, 120))
    img = view(renderer, scene, "overdraw", draws).image
    legend_free = img[60:, :]  # the legend sits top right
    assert len(np.unique(legend_free.reshape(-1, 3), axis=0)) == 1
    assert not np.array_equal(img[4:30, -60:], np.broadcast_to(legend_free[0, 0], img[4:30, -60:].shape))


# --- depth ----------------------------------------------------------------------------------

def test_depth_is_monotonic_along_a_tilted_plane(renderer):
    # a floor 1 below the eye, from 1 to 40 units ahead: farther up the picture
    scene = camera_scene((W, H))
    floor = quad_draw("floor", [(-50, -1, -1), (50, -1, -1), (50, -1, -40), (-50, -1, -40)])
    v = view(renderer, scene, "depth", [floor])
    depth = v.values
    assert depth.dtype == np.float32 and depth.shape == (H, W)
    column = depth[:, W // 2]
    covered = column < 1.0
    assert covered[H // 2 + 1:].all() and not covered[:H // 2].any()  # the floor is the lower half
    assert (np.diff(column[covered]) < 0).all()  # nearer (smaller) row by row down the picture
    assert (depth[~(depth < 1.0)] == 1.0).all()  # the background keeps the cleared value
    grey = v.image[:, W // 2, 0].astype(int)[covered]
    assert (np.diff(grey) >= 0).all() and grey[-1] == 255 and grey[0] == 0  # stretched: white is nearest
    assert (v.image[:H // 2] == views.BACKGROUND).all()  # no legend at this size (it would hide it)


def test_the_depth_picture_has_its_legend_top_right(renderer):
    scene = camera_scene((200, 150))
    floor = quad_draw("floor", [(-50, -1, -1), (50, -1, -1), (50, -1, -40), (-50, -1, -40)])
    img = view(renderer, scene, "depth", [floor]).image
    assert (img[:70, :80] == views.BACKGROUND).all()
    assert not (img[:40, -100:] == views.BACKGROUND).all(axis=-1).all()


# --- triangles and wireframe ----------------------------------------------------------------

def test_two_adjacent_triangles_get_two_ids_and_the_background_minus_one(renderer):
    scene = camera_scene((W, H))
    # a quad over the middle of the view: triangle 0 below its diagonal, 1 above
    quad = quad_draw("quad", [(-0.5, -0.5, -1), (0.5, -0.5, -1), (0.5, 0.5, -1), (-0.5, 0.5, -1)])
    v = view(renderer, scene, "triangles", [quad])
    ids = v.values
    assert ids.dtype == np.int32 and ids.shape == (H, W)
    assert sorted(np.unique(ids)) == [-1, 0, 1]
    # the quad spans x 0.5/1.333 * 16 = 6 pixels either side of the centre, y 6 above and below
    assert ids[H // 2 + 4, W // 2 + 4] == 0   # lower right: below the diagonal (0,1,2)
    assert ids[H // 2 - 4, W // 2 - 4] == 1   # upper left
    assert ids[0, 0] == -1 and ids[H // 2, 2] == -1
    assert not np.array_equal(v.image[H // 2 + 4, W // 2 + 4], v.image[H // 2 - 4, W // 2 - 4])
    assert (v.image[ids == -1] == views.BACKGROUND).all()


def test_wireframe_marks_the_outline_and_the_diagonal(renderer):
    scene = camera_scene((W, H))
    quad = quad_draw("quad", [(-0.5, -0.5, -1), (0.5, -0.5, -1), (0.5, 0.5, -1), (-0.5, 0.5, -1)])
    edges = view(renderer, scene, "wireframe", [quad]).values
    assert edges.dtype == bool
    ids = view(renderer, scene, "triangles", [quad]).values
    row = H // 2 + 2  # a row through the quad: its left edge, the diagonal, its right edge
    inside = np.flatnonzero(ids[row] >= 0)
    switch = np.flatnonzero(np.diff(ids[row]) != 0)  # pixels whose right neighbour differs
    assert len(switch) == 3 and switch[0] == inside[0] - 1 and switch[-1] == inside[-1]
    assert np.array_equal(np.flatnonzero(edges[row]), switch)
    assert not edges[:H // 2 - 7].any()  # nothing above the quad's top edge


# --- uv, mip, normals: from the capture ------------------------------------------------------

def test_uv_is_the_pixel_centre_on_a_quad_filling_the_view(renderer):
    scene = camera_scene((W, H))
    uv = view(renderer, scene, "uv", [screen_quad()]).values
    assert uv.dtype == np.float32 and uv.shape == (H, W, 2)
    x = (np.arange(W) + 0.5) / W
    y = (np.arange(H)[::-1] + 0.5) / H  # row 0 is the top: v = 1 - 0.5 / H
    # float32 weights and varyings: a few ulps of 1 (6e-8 each), not a 1/32-pixel shift (1e-3)
    assert np.abs(uv[..., 0] - x[None, :]).max() < 1e-6
    assert np.abs(uv[..., 1] - y[:, None]).max() < 1e-6


@pytest.mark.parametrize("texels, lod", [(128, 2.0), (64, 1.0), (8, 0.0)])
def test_mip_level_is_log2_of_texels_per_pixel(renderer, texels, lod):
    # a square 32x32 view filled by a texture of texels x texels: rho = texels / 32 texels
    # per pixel, lambda = log2(rho) (exact for powers of two), clamped to 0 for magnification
    scene = camera_scene((32, 32))
    texture = np.full((texels, texels, 4), 200, np.uint8)
    mip = view(renderer, scene, "mip", [screen_quad(texture, "mipmap", (32, 32))]).values
    assert mip.dtype == np.float32 and mip.shape == (32, 32)
    assert (mip == lod).all()


def test_mip_of_a_texture_without_mip_chain_is_level_zero_and_grey(renderer):
    scene = camera_scene((W, H))
    v = view(renderer, scene, "mip", [screen_quad(np.full((128, 128, 4), 200, np.uint8), "linear")])
    assert (v.values == 0.0).all()
    assert (v.image[H - 4:, :8] == 76).all()  # grey 0.3, clear of the legend


def test_normals_are_the_debug_programs_normals_pixel_for_pixel():
    # the capture finds each fragment's pixel from gl_FragCoord; the NORMALS mode of the
    # same program colours the framebuffer's own pixel: they agree within a level (the
    # last rounding), wherever a lit object is drawn
    from softxenon.shaders.debug import NORMALS
    from softxenon.stages.context import Context
    from softxenon.stages.pixels import debug_render

    scene = load_scene_or_obj(None).with_options(size=(96, 72))
    ctx = Context(scene)
    normals = views.render_view(scene, "normals", ctx.renderer, draws=ctx.draws).values
    drawn = ~np.isnan(normals[..., 0])
    assert drawn.mean() > 0.95  # the star field fills the view; the light's marker has no values
    assert np.abs(np.linalg.norm(normals[drawn], axis=-1) - 1.0).max() < 1e-5
    expected = debug_render(ctx, NORMALS).astype(int)
    got = np.rint((normals[drawn] * 0.5 + 0.5) * 255).astype(int)
    assert np.abs(got - expected[drawn]).max() <= 1


# --- the command line -----------------------------------------------------------------------

RAW = {"depth": (np.float32, (H, W)), "normals": (np.float32, (H, W, 3)), "uv": (np.float32, (H, W, 2)),
       "mip": (np.float32, (H, W)), "overdraw": (np.int32, (H, W)), "triangles": (np.int32, (H, W)),
       "wireframe": (np.bool_, (H, W))}


def test_every_view_is_listed():
    assert sorted(RAW) == sorted(views.NAMES) == sorted(views.VALUES) == sorted(views.MAKERS)
    assert views.CYCLE[0] == "shaded" and views.CYCLE[1:] == views.NAMES


@pytest.mark.parametrize("name", list(RAW))
def test_render_view_raw_writes_the_values(tmp_path, name):
    raw, png = tmp_path / f"{name}.npy", tmp_path / f"{name}.png"
    assert cli.main(["render", "--view", name, "--size", f"{W}x{H}", "-o", str(png), "--raw", str(raw), "-q"]) == 0
    values = np.load(raw)
    dtype, shape = RAW[name]
    assert values.dtype == dtype and values.shape == shape
    from PIL import Image
    assert np.asarray(Image.open(png)).shape == (H, W, 3)


def test_raw_alone_writes_no_png(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["render", "--view", "triangles", "--size", f"{W}x{H}", "--raw", "t.npy", "-q"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.npy"]
    ids = np.load(tmp_path / "t.npy")
    assert ids.min() >= 0 and len(np.unique(ids)) > 20  # the star field fills the view


def test_an_unknown_view_is_one_line_and_status_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:  # argparse's choices, through softxenon's parser
        cli.main(["render", "--view", "albedo", "-o", str(tmp_path / "x.png")])
    assert info.value.code == 2
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and err.startswith("softxenon: error: argument --view: invalid choice: 'albedo'")
    assert not list(tmp_path.iterdir())


def test_raw_without_a_view_is_one_line_and_status_2(tmp_path, capsys):
    assert cli.main(["render", "--raw", str(tmp_path / "x.npy")]) == 2
    err = capsys.readouterr().err
    assert err == "softxenon: error: --raw needs --view NAME: it writes a buffer view's values\n"
    assert not list(tmp_path.iterdir())
