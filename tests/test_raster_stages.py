"""The pipeline's stages against hand-computed values (OpenGL's conventions)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rasterkit import TEXTURED, UNLIT, WHITE, clip_uniforms, coverage, draw, vertex_array
from softxenon import transforms
from softxenon.raster.clip import clip_mesh
from softxenon.raster.pipeline import Pipeline
from softxenon.raster.setup import setup_triangles, triangle_buffers
from softxenon.raster.texture import (build_texture, level_of_detail, level_size, level_texels, pack_texels,
                                      sample_linear, sample_nearest, texture, unpack_texels)


# --- vertex + setup -----------------------------------------------------------------------

def test_vertex_lands_on_expected_pixel_centre():
    # NDC (x, y) -> window ((x+1)/2*W, (y+1)/2*H); pixel (px, py) has its centre at +0.5.
    # A tiny triangle around the centre of pixel (5, 2) of a 16x8 framebuffer covers only it.
    W, H = 16, 8
    cx, cy = 5.5, 2.5
    d = 0.2
    win = np.array([[cx - d, cy - d], [cx + d, cy - d], [cx, cy + d]])
    ndc = np.c_[win[:, 0] / W * 2 - 1, win[:, 1] / H * 2 - 1, np.zeros(3)]
    p, stats = draw((W, H), vertex_array(ndc), [0, 1, 2])
    written = np.argwhere(p.framebuffer.color[..., 0] > 0)
    assert written.tolist() == [[2, 5]]  # row 2 from the bottom, column 5
    assert stats.fragments == 1


def test_setup_snaps_to_subpixels_and_maps_depth():
    clip = np.array([[0.0, 0.0, 0.0, 1.0], [1.0, 0.0, 0.5, 1.0], [0.0, 1.0, -1.0, 1.0]])
    tris = np.array([[0, 1, 2]], np.int32)
    out = triangle_buffers(3, 1)
    kept = setup_triangles(tris, 1, clip, 8, 4, 0, out)
    win_xy, win_z, win_iw, vid, bbox = out.win_xy, out.win_z, out.win_iw, out.vid, out.bbox
    assert kept == 1 and vid[0].tolist() == [0, 1, 2]
    assert win_xy.tolist() == [[4 * 256, 2 * 256], [8 * 256, 2 * 256], [4 * 256, 4 * 256]]
    assert win_z.tolist() == [0.5, 0.75, 0.0]   # z_window = z_ndc / 2 + 1/2
    assert win_iw.tolist() == [1.0, 1.0, 1.0]
    assert bbox[0].tolist() == [4, 2, 7, 3]    # centres 4.5..7.5 x 2.5..3.5


def test_setup_turns_clockwise_triangles_and_compacts_in_place():
    # triangle 0 is degenerate, triangle 1 clockwise: one kept, re-ordered, written over row 0
    clip = np.array([[0.0, 0.0, 0.0, 1.0], [0.5, 0.0, 0.0, 1.0], [0.0, 0.5, 0.0, 1.0]])
    tris = np.array([[0, 0, 1], [0, 2, 1]], np.int32)
    kept = setup_triangles(tris, 2, clip, 8, 8, 0, triangle_buffers(3, 2)._replace(vid=tris))
    assert kept == 1 and tris[0].tolist() == [0, 1, 2]


def test_back_face_culling_only_when_asked():
    ndc = [[-0.5, -0.5, 0], [-0.5, 0.5, 0], [0.5, -0.5, 0]]  # clockwise on screen
    _, stats = draw((8, 8), vertex_array(ndc), [0, 1, 2])
    assert stats.fragments > 0
    p = Pipeline(8, 8)
    p.clear()
    stats = p.draw(__import__("softxenon.shaders", fromlist=["UNLIT"]).UNLIT, vertex_array(ndc),
                   np.array([0, 1, 2], np.uint32), clip_uniforms(), WHITE, cull=1)
    assert stats.triangles_set_up == 0 and stats.fragments == 0


# --- clip ---------------------------------------------------------------------------------

def _clip(clip_positions, indices, n_var=1):
    n = len(clip_positions)
    clip = np.zeros((n + 32, 4)); clip[:n] = clip_positions
    var = np.zeros((n + 32, n_var), np.float32); var[:n, 0] = np.arange(n)
    tris = np.zeros((32, 3), np.int32)  # the dtypes the pipeline passes
    nt, nv = clip_mesh(np.asarray(indices, np.uint32), n, clip, var, tris)
    return tris[:nt], clip[:nv], var[:nv]


def test_near_crossing_triangle_is_cut_at_the_near_plane():
    # near plane: z = -w.  Vertex 0 is in front (z=0, w=1), 1 and 2 behind (z=-3, w=1 -> z < -w).
    tris, clip, var = _clip([[0, 0, 0, 1], [1, 0, -3, 1], [0, 1, -3, 1]], [0, 1, 2])
    # one vertex inside, two outside: a smaller triangle with the cut on z = -w,
    # each new vertex 1/2 of the way (distance 1 inside, -2 outside -> t = 1/3)
    assert len(tris) == 1
    pts = clip[tris[0]]
    assert np.allclose(pts[0], [0, 0, 0, 1])
    assert np.allclose(pts[1], [1 / 3, 0, -1, 1]) and np.allclose(pts[2], [0, 1 / 3, -1, 1])
    assert np.allclose(var[tris[0], 0], [0, 1 / 3, 2 / 3])  # varyings interpolated alike


def test_near_clip_of_two_inside_vertices_gives_a_quad():
    tris, clip, _ = _clip([[0, 0, 0, 1], [1, 0, 0, 1], [0, 1, -3, 1]], [0, 1, 2])
    assert len(tris) == 2  # a quad, fanned
    poly = {tuple(np.round(c, 9)) for c in clip[tris.ravel()]}
    expected = {(0, 0, 0, 1), (1, 0, 0, 1), (2 / 3, 1 / 3, -1, 1), (0, 1 / 3, -1, 1)}
    assert poly == {tuple(np.round(e, 9)) for e in expected}


def test_triangle_behind_the_eye_produces_nothing():
    cam = transforms.perspective(45, 1, 0.1, 100) @ transforms.look_at((0, 0, 0), (0, 0, -1), (0, 1, 0))
    behind = vertex_array([[-1, -1, 2], [1, -1, 2], [0, 1, 2]])  # z = +2: behind a camera looking down -z
    p, stats = draw((32, 32), behind, [0, 1, 2], uniforms=clip_uniforms(cam))
    assert stats.triangles_clipped == 0 and stats.fragments == 0
    assert not p.framebuffer.color.any()


def test_shared_clipped_edge_gets_identical_vertices():
    # two triangles sharing the edge 0-1 that crosses the near plane
    pos = [[0, 0, 0, 1], [0, 1, -3, 1], [1, 0, 0, 1], [-1, 0, 0, 1]]
    tris, clip, _ = _clip(pos, [0, 1, 2, 1, 0, 3])
    on_plane = [tuple(c) for c in clip if abs(c[2] + c[3]) < 1e-12 and abs(c[0]) < 1e-12]
    # the intersection of edge 0-1 with the plane, made once per triangle: bit-identical
    assert len(on_plane) == 2 and on_plane[0] == on_plane[1]


# --- rasterize: fill rule -----------------------------------------------------------------

def test_quad_split_in_two_covers_every_pixel_once():
    # the diagonal runs exactly through pixel centres of this 8x8 framebuffer
    quad = vertex_array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    count = coverage((8, 8), quad, [0, 1, 2, 0, 2, 3])
    assert (count == 1).all()


def test_fan_around_a_shared_vertex_covers_each_pixel_once():
    # eight triangles around the centre of a pixel-aligned square; the centre vertex and
    # the spokes pass through pixel centres
    n = 8
    ring = [[math.cos(2 * math.pi * k / n) * 0.9, math.sin(2 * math.pi * k / n) * 0.9, 0] for k in range(n)]
    centre = [[1 / 16, 1 / 16, 0]]  # exactly a pixel centre of a 16x16 framebuffer
    verts = vertex_array(centre + ring)
    idx = [x for k in range(n) for x in (0, 1 + k, 1 + (k + 1) % n)]
    count = coverage((16, 16), verts, idx)
    assert count.max() == 1
    # every pixel centre strictly inside the octagon is covered
    ys, xs = np.mgrid[0:16, 0:16]
    cx, cy = (xs + 0.5) / 8 - 1, (ys + 0.5) / 8 - 1
    inner = np.hypot(cx, cy) < 0.9 * math.cos(math.pi / n) - 0.01
    assert (count[inner] == 1).all()


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.integers(-64, 64), st.integers(-64, 64)), min_size=4, max_size=10, unique=True))
def test_random_triangle_fan_is_watertight(points):
    # a fan over a convex hull of random points on a 1/64-NDC grid (many hit centres
    # and edges exactly): inside the hull every pixel is drawn exactly once
    from itertools import combinations
    pts = np.array(points, np.float64) / 64.0
    hull = _convex_hull(pts)
    if len(hull) < 3:
        return
    centre = pts[hull].mean(axis=0)
    verts = vertex_array(np.c_[np.vstack([centre, pts[hull]]), np.zeros(len(hull) + 1)])
    idx = [x for k in range(len(hull)) for x in (0, 1 + k, 1 + (k + 1) % len(hull))]
    count = coverage((16, 16), verts, idx)
    assert count.max() <= 1
    ys, xs = np.mgrid[0:16, 0:16]
    c = np.c_[((xs + 0.5) / 8 - 1).ravel(), ((ys + 0.5) / 8 - 1).ravel()]
    h = pts[hull]
    inside = np.ones(len(c), bool)
    for a, b in zip(h, np.roll(h, -1, axis=0)):
        inside &= (b[0] - a[0]) * (c[:, 1] - a[1]) - (b[1] - a[1]) * (c[:, 0] - a[0]) > 1e-9
    assert (count.ravel()[inside] == 1).all()
    del combinations


def _convex_hull(p):
    order = sorted(range(len(p)), key=lambda i: (p[i][0], p[i][1]))

    def cross(o, a, b):
        return (p[a][0] - p[o][0]) * (p[b][1] - p[o][1]) - (p[a][1] - p[o][1]) * (p[b][0] - p[o][0])

    lower, upper = [], []
    for i in order:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], i) <= 0:
            lower.pop()
        lower.append(i)
    for i in reversed(order):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], i) <= 0:
            upper.pop()
        upper.append(i)
    return lower[:-1] + upper[:-1]  # counter-clockwise


# --- rasterize: depth ---------------------------------------------------------------------

@pytest.mark.parametrize("near_first", [True, False])
def test_nearer_surface_wins_whatever_the_draw_order(near_first):
    near = vertex_array([[-1, -1, -0.5], [1, -1, -0.5], [0, 1, -0.5]])
    far = vertex_array([[-1, -1, 0.5], [1, -1, 0.5], [0, 1, 0.5]])
    p = Pipeline(16, 16)
    p.clear()
    first, second = ((near, (1, 0, 0)), (far, (0, 0, 1))) if near_first else ((far, (0, 0, 1)), (near, (1, 0, 0)))
    from softxenon.shaders import UNLIT
    for verts, colour in (first, second):
        p.draw(UNLIT, verts, np.array([0, 1, 2], np.uint32), clip_uniforms(colour=colour), WHITE)
    drawn = p.framebuffer.depth < 1.0
    assert drawn.sum() > 50
    assert (p.framebuffer.color[drawn] == [1, 0, 0]).all()
    assert np.allclose(p.framebuffer.depth[drawn], 0.25)  # z_ndc -0.5 -> depth 0.25


# --- rasterize: perspective correctness ---------------------------------------------------

def test_checkerboard_floor_at_a_grazing_angle_matches_the_analytic_image():
    W, H = 160, 120
    eye, fov = np.array([0.0, 0.5, 0.0]), 60.0
    view = transforms.look_at(eye, (0, 0.3, -4), (0, 1, 0))
    proj = transforms.perspective(fov, W / H, 0.1, 100)
    size = 40.0  # floor y = 0 from -20..20, uv 0..1 over it, an 8x8 checker texture
    floor = vertex_array([[-20, 0, 20], [20, 0, 20], [20, 0, -20], [-20, 0, -20]], [[0, 0], [1, 0], [1, 1], [0, 1]])
    cells = 64
    tex_img = np.zeros((cells, cells, 4), np.uint8)
    yy, xx = np.mgrid[0:cells, 0:cells]
    tex_img[(xx + yy) % 2 == 0] = 255
    tex = build_texture(tex_img, "nearest")
    p, _ = draw((W, H), floor, [0, 1, 2, 0, 2, 3], program=TEXTURED, uniforms=clip_uniforms(proj @ view), tex=tex)
    img = p.framebuffer.color[..., 0]
    # analytic: cast a ray through every pixel centre onto y = 0
    inv = np.linalg.inv(proj @ view)
    ys, xs = np.mgrid[0:H, 0:W]
    ndc = np.stack([(xs + 0.5) / W * 2 - 1, (ys + 0.5) / H * 2 - 1, np.ones_like(xs, float), np.ones_like(xs, float)], -1)
    far_pts = ndc @ inv.T
    far_pts = far_pts[..., :3] / far_pts[..., 3:]
    d = far_pts - eye
    t = -eye[1] / d[..., 1]
    hit = eye + t[..., None] * d
    valid = (d[..., 1] < 0) & (np.abs(hit[..., 0]) < 20) & (np.abs(hit[..., 2]) < 20)
    u = (hit[..., 0] + 20) / size
    v = (20 - hit[..., 2]) / size
    expected = ((np.floor(u * cells) + np.floor(v * cells)) % 2 == 0).astype(float)
    # away from the horizon (where cells shrink below a pixel), every pixel matches
    near_part = valid & (t < 12)
    assert near_part.sum() > 5000
    agree = (img[near_part] > 0.5) == (expected[near_part] > 0.5)
    assert agree.mean() > 0.995, agree.mean()
    # and the sky above the horizon stays clear
    assert (img[~valid] == 0).all()


# --- texture ------------------------------------------------------------------------------

def _tex2x2(filter="nearest"):
    img = np.zeros((2, 2, 4), np.uint8)
    img[0, 0, :3] = (255, 0, 0)     # row 0 = v 0 = bottom: bottom-left red
    img[0, 1, :3] = (0, 255, 0)     # bottom-right green
    img[1, 0, :3] = (0, 0, 255)     # top-left blue
    img[1, 1, :3] = (255, 255, 255)
    return build_texture(img, filter)


def test_nearest_picks_the_texel_under_uv():
    t = _tex2x2()
    assert sample_nearest(t, 0, 0.25, 0.25) == (1.0, 0.0, 0.0)
    assert sample_nearest(t, 0, 0.75, 0.25) == (0.0, 1.0, 0.0)
    assert sample_nearest(t, 0, 0.25, 0.75) == (0.0, 0.0, 1.0)
    assert sample_nearest(t, 0, 1.25, -0.75) == (1.0, 0.0, 0.0)  # REPEAT


def test_bilinear_mixes_the_four_nearest_texels():
    t = _tex2x2("linear")
    # uv (0.5, 0.5) is the corner shared by all four texel centres' cells: an even mix
    r, g, b = sample_linear(t, 0, 0.5, 0.5)
    assert np.allclose((r, g, b), (0.5, 0.5, 0.5))
    # at a texel centre, exactly that texel
    assert np.allclose(sample_linear(t, 0, 0.25, 0.25), (1, 0, 0))
    # a quarter of the way from the red centre to the green one
    assert np.allclose(sample_linear(t, 0, 0.375, 0.25), (0.75, 0.25, 0))
    # REPEAT: at u = 0 the left neighbour is the right column
    assert np.allclose(sample_linear(t, 0, 0.0, 0.25), (0.5, 0.5, 0))


def test_lod_of_a_quad_minified_two_to_one_is_one():
    t = build_texture(np.zeros((64, 64, 4), np.uint8), "mipmap")
    assert [int(w) for w in t.widths] == [64, 32, 16, 8, 4, 2, 1]
    # 64 texels over 32 pixels: d(uv)/dx = 1/32 -> rho = 2 texels per pixel -> lambda = 1
    assert level_of_detail(t, (1 / 32, 0.0, 0.0, 1 / 32)) == pytest.approx(1.0)


def test_rendered_quad_minified_two_to_one_samples_mip_level_one():
    t = build_texture(np.zeros((64, 64, 4), np.uint8), "mipmap")
    levels = [np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])]
    for level, colour in enumerate(levels):  # paint levels 0, 1, 2 flat green, red, blue
        level_texels(t, level)[:] = pack_texels((colour * 255).astype(np.uint8)[None, :])[0]
    # an NDC quad of -0.5..0.5 on a 64x64 framebuffer is 32x32 pixels, uv 0..1 over it
    quad = vertex_array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]],
                        [[0, 0], [1, 0], [1, 1], [0, 1]])
    p, stats = draw((64, 64), quad, [0, 1, 2, 0, 2, 3], program=TEXTURED, tex=t)
    assert stats.fragments == 32 * 32
    drawn = p.framebuffer.color[16:48, 16:48]
    assert np.allclose(drawn, [1, 0, 0], atol=1e-4)  # all level 1


def test_texels_pack_one_int32_each_and_unpack_to_the_same_bytes():
    rgb = np.array([[0, 0, 0], [255, 255, 255], [1, 2, 3], [200, 100, 50]], np.uint8)
    packed = pack_texels(rgb)
    assert packed.dtype == np.int32 and packed.tolist() == [0, 0xFFFFFF, 1 | 2 << 8 | 3 << 16, 200 | 100 << 8 | 50 << 16]
    assert (unpack_texels(packed) == rgb).all()


def test_each_level_is_stored_with_a_border_that_repeats_the_opposite_edges():
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (5, 7, 4), dtype=np.uint8)
    t = build_texture(img, "mipmap")
    for level in range(len(t.widths)):
        stored = level_texels(t, level)
        inner = stored[1:-1, 1:-1]
        assert np.array_equal(stored, np.pad(inner, 1, mode="wrap"))
    level0 = level_texels(t, 0)[1:-1, 1:-1]  # inside the border: the image
    assert np.array_equal(unpack_texels(level0.reshape(-1)).reshape(5, 7, 3), img[..., :3])


@pytest.mark.parametrize("w, h", [(256, 256), (37, 5), (1, 100), (640, 3)])
def test_level_size_is_the_size_of_every_level_built(w, h):
    # the samplers work a level's size out (max(1, size >> level)) instead of reading it
    tex = build_texture(np.zeros((h, w, 4), np.uint8), "mipmap")
    assert tex.widths[-1] == 1 and tex.heights[-1] == 1
    for level in range(len(tex.widths)):
        assert level_size(tex, level) == (tex.widths[level], tex.heights[level])


def test_texture_of_non_finite_uv_is_black_not_a_crash():
    t = _tex2x2("mipmap")
    assert texture(t, (math.nan, 0.5), (0.0, 0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)
    assert np.all(np.isfinite(texture(t, (1e30, -1e30), (1e30, 0.0, 0.0, 1e30))))


def test_the_fill_rule_takes_left_and_bottom_edges_of_a_ccw_triangle():
    from softxenon.raster.conventions import is_top_left
    from softxenon.raster.rasterize import top_left_bias
    # (dx, dy) of an edge going counter-clockwise, y up: a left edge runs down, a bottom
    # edge runs left to right; right and top edges (and everything else) are out
    cases = {(0, -3): True, (2, -1): True, (-2, -1): True, (3, 0): True,   # left, bottom
             (0, 3): False, (-2, 1): False, (2, 1): False, (-3, 0): False}  # right, top
    for (dx, dy), inside in cases.items():
        assert is_top_left(dx, dy) == inside, (dx, dy)
        assert top_left_bias(dx, dy) == (0 if inside else -1), (dx, dy)


# --- row spans (rasterize.row_span) ---------------------------------------------------------

@settings(max_examples=300, deadline=None)
@given(st.lists(st.integers(-2**40, 2**40), min_size=3, max_size=3),
       st.lists(st.integers(-2**20, 2**20), min_size=3, max_size=3),
       st.integers(1, 300))
def test_row_span_keeps_every_pixel_inside_all_three_edges(es, steps, n):
    """The trimmed row must hold every column where all three edge functions are >= 0
    (the loop still tests each pixel, so a wider span is only slower, a narrower one a hole)."""
    from softxenon.raster.rasterize import row_span, span_reciprocals
    invs = span_reciprocals(float(steps[0]), float(steps[1]), float(steps[2]))
    lo, hi = row_span(es[0], es[1], es[2], steps[0], steps[1], steps[2], invs, n)
    assert 0 <= lo <= hi <= n
    dx = np.arange(n, dtype=np.int64)
    inside = np.all([e + s * dx >= 0 for e, s in zip(es, steps)], axis=0)
    assert not inside[:lo].any() and not inside[hi:].any()


def test_row_span_trims_a_wide_row_to_the_triangle():
    from softxenon.raster.rasterize import SPAN_MIN, row_span, span_reciprocals
    n = max(SPAN_MIN, 100)
    invs = span_reciprocals(1.0, -1.0, 0.0)
    assert invs == (1.0, -1.0, 0.0)
    # inside for 10 <= dx <= 20: e0 = dx - 10 >= 0, e1 = 20 - dx >= 0, e2 always
    lo, hi = row_span(-10, 20, 5, 1, -1, 0, invs, n)
    assert lo <= 10 and hi >= 21 and hi - lo <= 11 + 4  # one column of slack each side, per edge
    assert row_span(-10, 20, -1, 1, -1, 0, invs, n)[0] == row_span(-10, 20, -1, 1, -1, 0, invs, n)[1]  # e2 < 0: empty


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 700), st.sampled_from([1, 4, 8]), st.data())
def test_whole_steps_cover_the_span_inside_the_row(width, step, data):
    """Pass 1 tests the pixels [x0, x0 + n): all of the span, none outside the row, and
    whole SIMD steps unless the row is narrower than that."""
    from softxenon.raster.rasterize import whole_steps
    x_lo = data.draw(st.integers(0, width))
    x_hi = data.draw(st.integers(x_lo, width))
    x0, n = whole_steps(x_lo, x_hi, width, step)
    assert 0 <= x0 <= x_lo and x_hi <= x0 + n <= width
    assert n % step == 0 or n == width
    assert n < x_hi - x_lo + step
    if step == 1:
        assert (x0, n) == (x_lo, x_hi - x_lo)  # the span as it is


@pytest.mark.parametrize("width", [1, 2, 3, 4, 5, 7, 9, 13, 35])
def test_triangles_at_the_right_edge_of_any_width_cover_exactly_their_pixels(width):
    # triangles that leave the framebuffer on the right: with AVX2 kernels pass 1 moves
    # its rows' last SIMD step left there, and tests pixels outside the span (scripts/test
    # runs this with AVX2 kernels too); each pixel centre is drawn by the triangles whose
    # edge functions (exact on this 1/8-pixel grid) take it
    h = 6
    rng = np.random.default_rng(width)
    sx, sy = 2.0 / width, 2.0 / h  # NDC per pixel
    grid = np.c_[rng.integers(-4, 8 * width, 24), rng.integers(-4, 8 * h + 4, 24)]
    grid[::3, 0] = rng.integers(8 * width, 8 * width + 24, 8)  # one corner of each right of the edge
    pts = np.c_[grid[:, 0] / 8 * sx - 1, grid[:, 1] / 8 * sy - 1]
    verts = vertex_array(np.c_[pts, np.zeros(24)])
    idx = np.arange(24, dtype=np.uint32)
    count = coverage((width, h), verts, idx)
    ys, xs = np.mgrid[0:h, 0:width]
    expect = np.zeros((h, width), np.int64)
    for tri in idx.reshape(-1, 3):  # window coordinates on the 1/8 grid (exact), counter-clockwise
        p = grid[tri].astype(np.float64)
        area = (p[1, 0] - p[0, 0]) * (p[2, 1] - p[0, 1]) - (p[1, 1] - p[0, 1]) * (p[2, 0] - p[0, 0])
        if area == 0:
            continue  # nothing to draw
        if area < 0:
            p = p[[0, 2, 1]]
        inside = np.ones((h, width), bool)
        for k in range(3):
            a, b = p[k], p[(k + 1) % 3]
            dx, dy = b - a
            e = dx * ((ys + 0.5) * 8 - a[1]) - dy * ((xs + 0.5) * 8 - a[0])
            top_left = dy < 0 or (dy == 0 and dx > 0)
            inside &= (e > 0) | ((e == 0) & top_left)
        expect += inside
    assert expect.sum() > 0
    assert (count == expect).all()


def test_whole_fragments_rounds_up_from_the_first_fragment():
    from softxenon.raster.rasterize import FRAGMENT_STEP, whole_fragments
    for lo, hi in ((0, 0), (3, 3), (0, 1), (5, 6), (7, 300), (250, 291)):
        end = whole_fragments(lo, hi)
        assert hi <= end < hi + FRAGMENT_STEP and (end - lo) % FRAGMENT_STEP == 0


def test_a_rows_won_pixels_are_listed_in_order_from_every_start_and_length():
    # pass 2's list (queue_pixels: a vector of columns a step with AVX-512 and AVX2
    # kernels, jit.pack_tagged) against a plain one, for spans of 0-44 columns from every
    # start, the tags scattered; nothing is written before the queue's fill level or more
    # than a vector past what was listed
    from softxenon.raster.jit import PACK_LANES
    from softxenon.raster.rasterize import queue_pixels
    rng = np.random.default_rng(5)
    w, tag = 64, np.uint32(7)
    row = rng.choice(np.array([7, 7, 3, 9, 2**32 - 1], np.uint32), w)
    reach = max(PACK_LANES, 1)
    for x0 in range(0, 20):
        for x1 in range(x0, min(w, x0 + 45)):
            q0 = int(rng.integers(0, 5))
            at_x, at_y = np.full(w + 64, -1, np.int32), np.full(w + 64, -1, np.int32)
            q = queue_pixels(row, x0, x1, tag, 5, at_x, at_y, q0)
            expect = x0 + np.flatnonzero(row[x0:x1] == tag)
            assert q - q0 == expect.size and (at_x[q0:q] == expect).all() and (at_y[q0:q] == 5).all(), (x0, x1)
            assert (at_x[:q0] == -1).all() and (at_x[q + reach:] == -1).all() and (at_y[q + reach:] == -1).all()


def test_the_list_of_won_pixels_never_writes_past_the_queue():
    # a queue with less room than the row has pixels (queue_rows never calls it so): the
    # list stops short, and the memory after the queue's arrays is untouched
    from softxenon.raster.rasterize import queue_pixels
    row = np.full(40, 7, np.uint32)
    for size in range(0, 12):
        base_x, base_y = np.full(64, -1, np.int32), np.full(64, -1, np.int32)
        q = queue_pixels(row, 0, 40, np.uint32(7), 1, base_x[:size], base_y[:size], 0)
        assert 0 <= q <= size and (base_x[size:] == -1).all() and (base_y[size:] == -1).all(), size
        assert (base_x[:q] == np.arange(q)).all()


def test_the_owner_marks_are_every_tag_of_the_frame_in_the_extent_and_the_share():
    # frame.mark_owners (the runs' starts found a vector at a time with AVX-512 and AVX2
    # kernels, jit.pack_changes) against the set of tags the share's rows hold inside the
    # extent: runs of every length, tags from older frames (below first), past the frame's
    # (above its last) and 0; rows of 1-70 columns, so steps end anywhere
    from softxenon.raster.bands import band_at, band_layout, band_rows_of, band_shares
    from softxenon.raster.frame import mark_owners
    rng = np.random.default_rng(9)
    first, n_tags = 1000, 40
    for trial in range(60):
        h, w = int(rng.integers(1, 50)), int(rng.integers(1, 71))
        runs = rng.integers(1, 12, 4 * w)  # run lengths, then a tag each
        tags = rng.choice(np.array([0, 5, first - 1, first + n_tags, first + n_tags + 7] +
                                   list(range(first, first + n_tags)), np.uint32), runs.size)
        ids = np.repeat(tags, runs)[:h * w].reshape(h, w) if runs.sum() >= h * w else None
        if ids is None:
            continue
        x0, x1 = np.sort(rng.integers(-3, w + 3, 2))
        y0, y1 = np.sort(rng.integers(-3, h + 3, 2))
        extent = np.array([x0, y0, x1, y1], np.int64)
        for share in band_shares(2):
            owned = np.full(n_tags, 7, np.uint8)
            mark_owners(ids, first, owned, extent, share)
            n_bands, band_rows = band_layout(h)
            rows = [y for pos in range(share[0], min(share[1], n_bands))
                    for y in range(*band_rows_of(band_at(pos, n_bands), band_rows, h)) if y0 <= y <= y1]
            seen = {int(t) for y in rows for t in ids[y, max(x0, 0):max(min(x1 + 1, w), 0)]}
            expect = np.array([first + k in seen for k in range(n_tags)], np.uint8)
            assert (owned == expect).all(), (trial, share)


def test_the_queue_keeps_room_for_whole_fragments_however_full_it_gets():
    # one triangle whose rows are won whole (ids all its tag), queued from every start
    # near the top: the rows stop where the next would not fit, and the whole steps past
    # the last queued fragment still end inside the queue's arrays
    from softxenon.raster.rasterize import BATCH, fragment_queue, queue_rows, whole_fragments
    from softxenon.raster.setup import Triangles
    w, h, tag = 37, 30, np.uint32(7)  # w odd: rows of w fragments end anywhere in a step
    s = 256  # window coordinates in 1/256 pixel: a triangle over the whole w x h box
    tris = Triangles(1, np.array([[0, 1, 2]], np.int32), np.array([[0, 0, w - 1, h - 1]], np.int32),
                     np.array([[-2 * w * s, -s], [4 * w * s, -s], [-2 * w * s, 4 * h * s]], np.int32),
                     np.zeros(3), np.ones(3), np.zeros((3, 2), np.float32))
    ids = np.full((h, w), tag, np.uint32)
    q = fragment_queue(2, BATCH + w)
    size = q.at_x.shape[0]
    for start in range(BATCH - 2 * w, size + 1):
        py, queued = queue_rows(tris, 0, 0, h - 1, tag, ids, q, np.int64(start))
        assert queued == start + w * py  # whole rows, while they fit
        assert whole_fragments(start, queued) <= size


@pytest.mark.parametrize("w", range(300, 332, 4))
def test_a_big_textured_quad_fills_the_fragment_queue_and_samples_every_texel_right(w):
    # w x 40 pixels in two triangles: pass 2's queue (a batch and a row) fills and is
    # shaded many times in each triangle, each time with whole interpolation steps past
    # the queued fragments, at fill levels that vary with w.  Nearest texel of uv = the
    # pixel centre / size, in a 4x4 texture of distinct colours (with w and h multiples of
    # 4, no pixel centre lies on a texel edge).
    from rasterkit import TEXTURED
    texels = np.zeros((4, 4, 4), np.uint8)
    ty, tx = np.mgrid[0:4, 0:4]
    texels[..., 0], texels[..., 1], texels[..., 2], texels[..., 3] = 40 * tx + 10, 40 * ty + 10, 200, 255
    tex = build_texture(texels, "nearest")  # row 0 is v = 0
    quad = vertex_array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [(0, 0), (1, 0), (1, 1), (0, 1)])
    h = 40
    p, stats = draw((w, h), quad, [0, 1, 2, 0, 2, 3], program=TEXTURED, tex=tex)
    assert stats.fragments == w * h
    ys, xs = np.mgrid[0:h, 0:w]
    expect = texels[((ys + 0.5) / h * 4).astype(int), ((xs + 0.5) / w * 4).astype(int), :3]
    got = np.rint(p.framebuffer.color * 255).astype(np.uint8)
    assert (got == expect).all()


def test_clear_keeps_gl_order_though_it_is_done_at_resolve():
    # clear() is applied by the next resolve, band by band; what it must still mean:
    quad = vertex_array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint32)
    p = Pipeline(16, 12, threads=2)
    p.clear((0.2, 0.4, 0.6))
    assert (p.image() == [51, 102, 153]).all()          # a clear alone shows
    assert (p.framebuffer.depth == 1.0).all()            # reading the buffer applies it
    p.queue(UNLIT, quad, idx, clip_uniforms(colour=(1.0, 0.0, 0.0)), WHITE)
    p.clear((0.0, 0.0, 1.0))                             # a draw queued before a clear
    assert (p.image() == [0, 0, 255]).all()              # is drawn, then cleared away
    p.queue(UNLIT, quad, idx, clip_uniforms(colour=(0.0, 1.0, 0.0)), WHITE)
    assert (p.image() == [0, 255, 0]).all()              # after it, drawn on the cleared frame
    p.clear((0.0, 0.0, 0.0))
    p.queue(UNLIT, quad[:0], idx[:0], clip_uniforms(), WHITE)  # nothing to draw: still cleared
    assert not p.image().any() and (p.framebuffer.depth == 1.0).all()


def test_clip_never_writes_past_the_varyings_it_is_given():
    # more clip rows than varyings rows (the pipeline's "clip" buffer is shared by every
    # program of a draw slot): the new vertices must fit both, or the stage asks for room
    clip = np.zeros((64, 4)); clip[:3] = [[0, 0, 0, 1], [1, 0, -3, 1], [0, 1, -3, 1]]  # crosses near
    store = np.full((64, 1), 7.0, np.float32)
    var = store[:3]  # room for the three vertices only: clipping needs two more
    tris = np.zeros((32, 3), np.int32)
    assert clip_mesh(np.array([0, 1, 2], np.uint32), 3, clip, var, tris) == (-1, -1)
    assert (store[3:] == 7.0).all()  # nothing written past the view


def test_a_draw_slot_clips_within_its_varyings_after_another_program_grew_it():
    # frame 1: a Phong draw (8 varyings) whose clipping grows the slot's clip buffer;
    # frame 2: the same slot, an unlit draw (2 varyings, a buffer of its own), clipped too
    from softxenon.shaders import PHONG
    cam = transforms.perspective(90, 1, 0.1, 100) @ transforms.look_at((0, 0, 0), (0, 0, -1), (0, 1, 0))
    n = 200  # quads straddling the near plane: each clipped one adds two vertices
    pos = np.array([[x, y, z] for k in range(n) for x, y, z in
                    [(-1, -1, 1), (1, -1, 1), (1, 1, -2), (-1, 1, -2)]], np.float32)
    idx = np.array([4 * k + i for k in range(n) for i in (0, 1, 2, 0, 2, 3)], np.uint32)
    p = Pipeline(32, 32)
    p.clear()
    assert PHONG.floats != UNLIT.floats
    p.queue(PHONG, vertex_array(pos), idx, clip_uniforms(cam), WHITE)
    p.resolve()
    small = vertex_array(pos[:4 * 40])
    p.clear()
    stats = p.queue(UNLIT, small, idx[:6 * 40], clip_uniforms(cam), WHITE)
    image = p.image()
    fresh = Pipeline(32, 32)
    fresh.clear()
    fresh.queue(UNLIT, small, idx[:6 * 40], clip_uniforms(cam), WHITE)
    assert stats.triangles_clipped > 2 * 40 and (image == fresh.image()).all() and image.any()


def test_a_big_draw_clipped_and_set_up_in_parts_is_the_one_thread_draw(monkeypatch):
    # pipeline.clip_and_set_up_in_parts (a queued draw, as Renderer's frames): each thread
    # clips and sets up a part of the index buffer.  Random triangles around the eye (many
    # cut by the near and side planes: more new vertices than a part's first room, so its
    # retry runs too), a NaN vertex and a bad index: the image, the depth, the winning
    # triangle of every pixel, the counts and the bins must be those of one thread.
    from softxenon.raster import pipeline
    from softxenon.raster.texture import build_texture

    rng = np.random.default_rng(7)
    n = 600
    pos = rng.uniform(-3, 3, (n, 3))
    pos[:, 2] = rng.uniform(-6, 1.5, n)  # some behind the eye at z = 0, most in front
    pos[:300, :2] *= 0.2
    pos[:300, 2] -= 2.0  # the first 300 well inside the frustum
    pos[5] = np.nan
    v = vertex_array(pos, rng.uniform(-2, 3, (n, 2)))
    # the first half of the triangles needs no clipping, the second much: a round in which
    # one part is done and another runs out of room
    idx = np.concatenate([rng.integers(0, 300, 3 * 1000), rng.integers(0, n, 3 * 1000)]).astype(np.uint32)
    idx[7] = n + 5
    mvp = transforms.perspective(70.0, 4 / 3, 0.5, 20.0)
    tex = build_texture(rng.integers(0, 256, (16, 16, 4), dtype=np.uint8), "nearest")
    monkeypatch.setattr(pipeline, "PARALLEL_SETUP_MIN", 64)
    results = []
    for threads in (1, 2, 3):
        for cull in (0, 1):
            p = Pipeline(80, 60, threads=threads)
            p.queue(TEXTURED, v[:9], idx[:9], clip_uniforms(mvp), tex)  # a small draw first: its
            p.image()                                                   # buffers are reused
            p.clear((0.1, 0.1, 0.1))
            stats = p.queue(TEXTURED, v, idx, clip_uniforms(mvp), tex, cull=cull)  # as a frame draws
            image = p.image()
            fb, slot = p.framebuffer, p._slots[0]._arrays  # the draw's work arrays: its bins
            starts = slot["starts"].copy()
            bins = (starts, slot["lists"][:starts[-1]].copy(), slot["bbox"][:stats.triangles_set_up].copy())
            results.append((threads, cull, image, fb.depth.copy(), fb.ids.copy(),
                            (stats.triangles_clipped, stats.triangles_set_up, stats.depth_passed, stats.fragments),
                            bins))
    for threads, cull, image, depth, ids, counts, bins in results[2:]:
        one = results[cull]
        assert counts == one[5] and counts[0] > 2000, (threads, cull, counts, one[5])
        assert np.array_equal(image, one[2]) and np.array_equal(depth, one[3]) and np.array_equal(ids, one[4])
        assert all(np.array_equal(a, b) for a, b in zip(bins, one[6]))  # the same bands' lists
    assert results[0][5][1] > results[1][5][1] > 0  # culling dropped some
    assert (results[0][2] != results[0][2][0, 0]).any()  # something was drawn


def test_one_draw_with_most_of_a_frames_work_splits_its_own():
    # frame.geometry_of: draws of similar sizes are shared out between the threads, each
    # draw on one; a draw with more than half of the work splits its own stages instead
    # (the parts path), rather than leaving one thread with nearly all of it
    from types import SimpleNamespace

    from softxenon.raster.frame import PARALLEL_GEOMETRY_MIN, Workers, geometry_of

    def fake(vertices, triangles):
        return SimpleNamespace(vertices=np.zeros((vertices, 8)), indices=np.zeros(3 * triangles))
    workers = Workers(2)
    for draws, split in (([fake(100_000, 200_000), fake(500, 1_000)], True),            # a model and its marker
                         ([fake(50_000, 100_000), fake(50_000, 100_000)], False)):      # two alike
        assert sum(d.vertices.shape[0] + d.indices.shape[0] for d in draws) >= PARALLEL_GEOMETRY_MIN
        calls = []
        geometry_of(draws, workers, lambda d, split: calls.append((id(d), split)))
        assert sorted(calls) == sorted((id(d), split) for d in draws)
        if split:
            assert [c[0] for c in calls] == [id(d) for d in draws]  # in order, on this thread


def test_the_band_order_spreads_every_share_and_the_shares_cover_each_band_once():
    # bands.band_at: with 32 bands, the first half of the order is the even bands (a
    # thread's half of the picture spread over all of it); under 32 rows, band i is i.
    # band_shares: runs that cover the order exactly, the first `lead` positions shorter.
    from softxenon.raster.bands import ALL_BANDS, BANDS, band_at, band_shares
    order = [band_at(i, BANDS) for i in range(BANDS)]
    assert sorted(order) == list(range(BANDS)) and sorted(order[:16]) == list(range(0, BANDS, 2))
    assert order[:4] == [0, 16, 8, 24]
    assert [band_at(i, 20) for i in range(20)] == list(range(20))
    assert band_shares(1) == [ALL_BANDS] == [(0, BANDS)]
    for threads in (2, 3, 5):
        for lead in range(BANDS // threads):
            shares = band_shares(threads, lead)
            assert shares[0] == (0, BANDS // threads - lead) and shares[-1][1] == BANDS
            assert all(a[1] == b[0] and a[0] < a[1] for a, b in zip(shares, shares[1:]))
            lengths = [hi - lo for lo, hi in shares[1:]]
            assert max(lengths) - min(lengths) <= 1  # the others alike


def test_balance_moves_bands_to_the_thread_that_ends_first():
    # Workers.balance after a small frame: the calling thread ended 0.4 ms before the
    # other, its 12 bands taking 1.6 ms: half the 1.5 bands that would even them out go
    # back to it; then the other way; never below 0 or past all but one of its bands
    from softxenon.raster.frame import Workers
    workers = Workers(2)
    workers.lead = 4.0
    workers.balance([(None, None, 0.0, 1.6), (None, None, 0.0, 2.0)], [(0, 12), (12, 32)])
    assert workers.lead == pytest.approx(3.25)
    workers.balance([(None, None, 0.0, 1.6), (None, None, 0.0, 0.8)], [(0, 12), (12, 32)])
    assert workers.lead == pytest.approx(3.25 + 1.5)
    workers.balance([(None, None, 0.0, 1.6), (None, None, 0.0, 100.0)], [(0, 12), (12, 32)])
    assert workers.lead == 0.0
    workers.balance([(None, None, 0.0, 1.6), (None, None, 0.0, -100.0)], [(0, 12), (12, 32)])
    assert workers.lead == 15.0


@pytest.fixture(scope="module")
def small_frame():
    from softxenon.scene import DEFAULT_SCENE, load_scene, prepare
    scene = load_scene(DEFAULT_SCENE).with_options(size=(160, 128))  # 32 bands of 4 rows
    return scene, prepare(scene)


def _frame_of(small_frame, threads, lead=None, monkeypatch=None, overlap=True):
    from softxenon.raster import frame
    from softxenon.render import Renderer
    r = Renderer()
    r.pipeline = Pipeline(160, 128, threads=threads, overlap_geometry=overlap)
    if lead is not None:
        r.pipeline.workers.lead = lead
        monkeypatch.setattr(frame.Workers, "balance", lambda self, results, shares: None)
    image = r.render(*small_frame[:1], draws=small_frame[1])
    fb = r.pipeline.framebuffer
    stats = [(name, s.triangles_set_up, s.depth_passed, s.fragments) for name, s in r.last_stats]
    return image, fb.depth.copy(), fb.ids.copy(), stats


def test_a_small_frame_is_the_same_whatever_bands_the_threads_take(small_frame, monkeypatch):
    # frame.run_frame: the Xenon scene's 24 draws are a small frame; while this thread runs
    # their stages 1-3 the others clear and run pass 1 of each draw as it is handed over,
    # and take more bands than this one.  Whatever the split, and the thread count, the
    # image, the depth, the winning triangle of every pixel and the counts are one thread's.
    from softxenon.raster import frame, pipeline
    scene, draws = small_frame
    total = sum(d.vertices.shape[0] + d.indices.shape[0] for d in draws)
    assert frame.AHEAD_GEOMETRY_MIN <= total < frame.PARALLEL_GEOMETRY_MIN  # the ahead path
    events = []
    real_start, real_stages = frame.Workers.start, pipeline.geometry
    monkeypatch.setattr(frame.Workers, "start", lambda self, *a: events.append("start") or real_start(self, *a))
    monkeypatch.setattr(pipeline, "geometry", lambda *a, **k: events.append("stages 1-3") or real_stages(*a, **k))
    one = _frame_of(small_frame, 1)
    assert "start" not in events
    for threads, lead in ((2, 0), (2, 5), (2, 15), (3, 0), (3, 9)):
        events.clear()
        got = _frame_of(small_frame, threads, lead, monkeypatch)
        # the other threads started once, before the first draw's stages 1-3
        assert events[:threads] == ["start"] * (threads - 1) + ["stages 1-3"] and events.count("start") == threads - 1
        assert all(np.array_equal(a, b) for a, b in zip(got[:3], one[:3])), (threads, lead)
        assert got[3] == one[3] and sum(s[3] for s in one[3]) > 10_000
    waited = []  # the path on which the threads wait for stages 1-3 (geometry_of first)
    real_geometry = frame.geometry_of
    monkeypatch.setattr(frame, "geometry_of", lambda *a: waited.append(1) or real_geometry(*a))
    got = _frame_of(small_frame, 2, overlap=False)  # as the viewer draws: the threads wait
    assert waited and all(np.array_equal(a, b) for a, b in zip(got[:3], one[:3])) and got[3] == one[3]
    assert (one[0] != one[0][0, 0]).any()


def test_an_error_in_a_small_frames_stages_1_3_lets_the_threads_finish(small_frame, monkeypatch):
    # the other threads have started on their bands when stage 3 of a draw fails: they end
    # their frame with the draws handed over so far, the error reaches the caller, and the
    # next frame is whole
    from softxenon.raster import pipeline
    from softxenon.render import Renderer
    one = _frame_of(small_frame, 1)
    real = pipeline.setup_stage
    calls = []

    def failing(d, width, height):
        calls.append(d)
        if len(calls) == 5:
            raise RuntimeError("stage 3 failed")
        return real(d, width, height)
    r = Renderer()
    r.pipeline = Pipeline(160, 128, threads=2)
    monkeypatch.setattr(pipeline, "setup_stage", failing)
    with pytest.raises(RuntimeError, match="stage 3 failed"):
        r.render(*small_frame[:1], draws=small_frame[1])
    monkeypatch.setattr(pipeline, "setup_stage", real)
    assert np.array_equal(r.render(*small_frame[:1], draws=small_frame[1]), one[0])


def test_a_clear_after_a_smaller_frame_leaves_what_a_whole_clear_leaves():
    # Framebuffer.clear_box: a clear to the colour of the last one writes only the box
    # drawn since, and the read-back fills the rest with that colour without reading it;
    # what the frame then shows and holds must be a fresh framebuffer's: a
    # big quad, then a small one (its clear skips the corners), then the small one on a
    # clear of another colour (a whole clear), and planes written from outside
    def quad(h):  # off the centre, so that a box flipped or mirrored shows
        return vertex_array([[-h + 0.1, -h - 0.3, 0.5], [h + 0.1, -h - 0.3, 0.5], [h + 0.1, h - 0.3, 0.5],
                             [-h + 0.1, h - 0.3, 0.5]])
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint32)
    red, blue = clip_uniforms(colour=(1.0, 0.0, 0.0)), clip_uniforms(colour=(0.0, 0.0, 1.0))

    def fresh(h, colour, background):  # a first clear is whole; the property's read-back too
        f = Pipeline(48, 40, threads=2)
        f.clear(background)
        f.queue(UNLIT, quad(h), idx, colour, WHITE)
        f.resolve()
        return f.framebuffer.to_image(), f.framebuffer.depth.copy()
    p = Pipeline(48, 40, threads=2)
    for h, colour, background in ((0.9, red, (0.1, 0.2, 0.3)), (0.3, blue, (0.1, 0.2, 0.3)),
                                  (0.2, red, (0.1, 0.2, 0.3)), (0.25, blue, (0.5, 0.5, 0.5)),
                                  (0.9, red, (0.5, 0.5, 0.5)), (0.1, blue, (0.5, 0.5, 0.5))):
        p.clear(background)
        p.queue(UNLIT, quad(h), idx, colour, WHITE)
        image = p.image()
        want_image, want_depth = fresh(h, colour, background)
        assert np.array_equal(image, want_image), (h, background)
        # the read-backs write the clear colour outside the box drawn since (clean_region)
        assert np.array_equal(p.image_bgra()[..., 2::-1], want_image), (h, background)
        fb = p._fb  # not the property: reading it through that makes the next clear whole
        assert np.array_equal(fb.depth, want_depth), (h, background)
    box = p._fb.clear_box(p._fb._clean[0])  # the last frame's quad, and no more
    assert 0 < (box[2] - box[0] + 1) * (box[3] - box[1] + 1) < 48 * 40 // 10
    p.framebuffer.rgba[:] = 0  # written from outside
    p.framebuffer.depth[:] = 0.0
    p.clear((0.5, 0.5, 0.5))
    p.queue(UNLIT, quad(0.1), idx, blue, WHITE)
    assert np.array_equal(p.image(), fresh(0.1, blue, (0.5, 0.5, 0.5))[0])
    assert np.array_equal(p._fb.depth, fresh(0.1, blue, (0.5, 0.5, 0.5))[1])


def test_the_tags_go_on_from_frame_to_frame_and_start_again_with_the_ids_zeroed():
    # Framebuffer.frame_tags: a frame numbers its triangles on from the last frame's, so
    # that a pixel an older frame left never holds a new triangle's tag; past TAGS_RESTART
    # the ids are zeroed and the tags start at 1.  A big quad, then a lone triangle,
    # whose box has corners the quad's tags still hold (were the tags to start at 1 each
    # frame, pass 2 would shade those corners)
    from softxenon.raster.framebuffer import TAGS_RESTART

    def corners(h):
        return vertex_array([[-h, -h, 0.5], [h, -h, 0.5], [h, h, 0.5], [-h, h, 0.5]])
    quad, triangle = np.array([0, 1, 2, 0, 2, 3], np.uint32), np.array([0, 1, 2], np.uint32)
    red, blue = clip_uniforms(colour=(1.0, 0.0, 0.0)), clip_uniforms(colour=(0.0, 0.0, 1.0))

    def frame(p, h, indices, colour):
        p.clear((0.1, 0.2, 0.3))
        stats = p.queue(UNLIT, corners(h), indices, colour, WHITE)
        return p.image(), stats.first_tag
    want_quad = frame(Pipeline(48, 40), 0.9, quad, red)[0]
    want_triangle = frame(Pipeline(48, 40), 0.5, triangle, blue)[0]
    p = Pipeline(48, 40, threads=2)
    for start in (1, TAGS_RESTART - 1):
        p._fb.next_tag = start
        image, first = frame(p, 0.9, quad, red)
        assert first == start and np.array_equal(image, want_quad)
        assert set(np.unique(p._fb.ids).tolist()) == {0, start, start + 1}  # 0: no triangle
        image, first = frame(p, 0.5, triangle, blue)
        assert np.array_equal(image, want_triangle)
        ids = p._fb.ids
        if start == 1:  # on from the quad's tags, which the triangle's box still holds
            assert first == 3 and set(np.unique(ids).tolist()) == {0, 1, 2, 3}
        else:  # past TAGS_RESTART: zeroed, and from 1 again
            assert first == 1 and set(np.unique(ids).tolist()) == {0, 1}


def _walk_each_way(win_xy, win_z, size):
    """One triangle (window coordinates in 1/256 pixel, counter-clockwise) through each of
    pass 1's row walkers alone, over the whole framebuffer as its box: {name: (ids, depth)}."""
    from softxenon.raster import rasterize
    from softxenon.raster.framebuffer import Planes
    from softxenon.raster.setup import Triangles
    w, h = size
    tris = Triangles(1, np.array([[0, 1, 2]], np.int32), np.array([[0, 0, w - 1, h - 1]], np.int32),
                     np.array(win_xy, np.int32), np.array(win_z, np.float64), np.ones(3),
                     np.zeros((3, 2), np.float32))
    args = rasterize.walk_setup(tris, 0, 0, h - 1)
    out = {}
    for walk in (rasterize.walk_narrow, rasterize.walk_edges32, rasterize.walk_spans):
        fb = Planes(np.zeros((h, w), np.uint32), np.ones((h, w), np.float32), np.zeros((h, w), np.uint32))
        won = walk(fb, None, np.uint32(1), *args)
        assert won == np.count_nonzero(fb.ids), walk.__name__
        out[walk.__name__] = fb.ids.copy(), fb.depth.copy()
    return out, args


def _exact_coverage(win_xy, size):
    """The pixel centres inside the triangle by the fill rule, in Python integers."""
    from softxenon.raster.conventions import HALF_PIXEL, SUBPIXEL, is_top_left
    w, h = size
    inside = np.ones((h, w), bool)
    cy, cx = np.mgrid[0:h, 0:w].astype(object) * SUBPIXEL + HALF_PIXEL
    for k in range(3):
        (x1, y1), (x2, y2) = win_xy[(k + 1) % 3], win_xy[(k + 2) % 3]
        a, b = y1 - y2, x2 - x1
        e = a * (cx - x1) + b * (cy - y1)
        inside &= (e > 0) | ((e == 0) & bool(is_top_left(b, -a)))
    return inside.astype(bool)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(-48, 48 * 20), st.integers(-48, 40 * 20)), min_size=3, max_size=3,
                unique=True), st.booleans())
def test_the_row_walkers_find_the_same_pixels_as_the_edge_functions(corners, far):
    # rasterize_depth walks a triangle's rows one of three ways by its size; each of them
    # alone on one triangle: the pixels are exactly the centres the edge functions and the
    # fill rule put inside (vertices on a 1/20-pixel grid: many centres on an edge), and
    # the depths are the same.  ``far``: the triangle 40 times as big, around the
    # framebuffer, where the edge functions outgrow int32 and only walk_narrow and
    # walk_spans may run
    from softxenon.raster.rasterize import fits_int32
    scale, shift = (256 // 20 * 40, (300 * 256, 200 * 256)) if far else (256 // 20, (0, 0))
    xy = [(x * scale - shift[0], y * scale - shift[1]) for x, y in corners]
    (x0, y0), (x1, y1), (x2, y2) = xy
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    if area == 0:
        return
    if area < 0:
        xy[1], xy[2] = xy[2], xy[1]  # counter-clockwise
    size = (48, 40)
    out, args = _walk_each_way(xy, [0.25, 0.5, 0.75], size)
    ids, depth = out["walk_narrow"]
    assert np.array_equal(ids == 1, _exact_coverage(xy, size))
    assert np.array_equal(out["walk_spans"][0], ids) and np.array_equal(out["walk_spans"][1], depth)
    if fits_int32(*args[1:4], args[0]):
        assert np.array_equal(out["walk_edges32"][0], ids) and np.array_equal(out["walk_edges32"][1], depth)
    else:
        assert far
