"""Degenerate and hostile input draws nothing (or something sane) and never writes out of
bounds.  CI runs this file again with NUMBA_BOUNDSCHECK=1 (scripts/test)."""

import numpy as np
import pytest

from rasterkit import clip_uniforms, draw, vertex_array
from softxenon import transforms

CAMERA = transforms.perspective(45, 4 / 3, 0.1, 100) @ transforms.look_at((0, 0, 3), (0, 0, 0), (0, 1, 0))


def test_zero_area_triangles_draw_nothing():
    v = vertex_array([[0, 0, 0], [0.5, 0.5, 0], [1, 1, 0], [0.2, 0.2, 0]])
    p, stats = draw((32, 32), v, [0, 1, 2, 0, 0, 0, 3, 3, 1])
    assert stats.triangles_set_up == 0 and stats.fragments == 0
    assert not p.framebuffer.color.any()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_vertices_are_dropped(bad):
    v = vertex_array([[-1, -1, 0], [1, -1, 0], [0, bad, 0], [-1, 1, 0], [1, 1, 0], [0, -1, 0]])
    p, stats = draw((32, 32), v, [0, 1, 2, 3, 4, 5], uniforms=clip_uniforms(CAMERA))
    assert stats.triangles_clipped == 1  # only the finite triangle survives
    assert stats.fragments > 0
    assert np.isfinite(p.framebuffer.color).all() and np.isfinite(p.framebuffer.depth).all()


def test_huge_coordinates_are_clipped_not_overflowed():
    v = vertex_array([[-1e30, -1e30, 0], [1e30, -1e30, 0], [0, 1e30, 0]])
    p, stats = draw((64, 48), v, [0, 1, 2], uniforms=clip_uniforms(CAMERA))
    # 1e30 leaves float64 no digits to place the clipped edges with (GL is no better):
    # what is asked is a sane result, each pixel drawn at most once, at a depth in [0, 1]
    assert 0 < stats.fragments <= 64 * 48
    assert np.isfinite(p.framebuffer.color).all()
    assert (p.framebuffer.depth <= 1.0).all() and (p.framebuffer.depth >= 0.0).all()


def test_triangles_far_outside_the_screen_draw_nothing():
    v = vertex_array([[50, 50, 0], [60, 50, 0], [55, 60, 0], [-1e6, 0, 0], [-1e6 + 1, 0, 0], [-1e6, 1, 0]])
    p, stats = draw((32, 32), v, [0, 1, 2, 3, 4, 5], uniforms=clip_uniforms(CAMERA))
    assert stats.fragments == 0 and not p.framebuffer.color.any()


def test_triangle_poking_out_sideways_is_cut_by_the_framebuffer_edge():
    # guard band: x from -3 to 3 NDC is not clipped, only bounded by the framebuffer
    v = vertex_array([[-3, -0.5, 0], [3, -0.5, 0], [0, 0.5, 0]])
    p, stats = draw((40, 20), v, [0, 1, 2])
    assert stats.triangles_clipped == 1 and 0 < stats.fragments <= 40 * 20
    assert p.framebuffer.color[..., 0].sum() == stats.fragments


def test_index_beyond_the_vertices_is_ignored():
    v = vertex_array([[-1, -1, 0], [1, -1, 0], [0, 1, 0]])
    p, stats = draw((16, 16), v, [0, 1, 7, 0, 1, 2])
    assert stats.triangles_clipped == 1


@pytest.mark.parametrize("size", [(0, 0), (10, 0), (0, 10)])
@pytest.mark.parametrize("threads", [1, 2])
def test_a_zero_sized_framebuffer_draws_nothing_and_does_not_fail(size, threads):
    # (a window minimised to nothing, a pipeline made before its size is known)
    from rasterkit import UNLIT, WHITE, clip_uniforms
    from softxenon.raster.pipeline import Pipeline
    v = vertex_array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    p = Pipeline(*size, threads=threads)
    p.clear((1.0, 0.0, 0.0))
    stats = p.queue(UNLIT, v, np.array([0, 1, 2, 0, 2, 3], np.uint32), clip_uniforms(), WHITE)
    assert p.image().shape == (size[1], size[0], 3)
    assert stats.fragments == 0 and stats.triangles_set_up == 0


@pytest.mark.parametrize("size", [(1, 1), (4000, 3000), (1, 300), (300, 1)])
def test_tiny_and_large_framebuffers(size):
    v = vertex_array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    p, stats = draw(size, v, [0, 1, 2, 0, 2, 3])
    assert stats.fragments == size[0] * size[1]  # a full-screen quad covers every pixel once
    assert p.framebuffer.color.shape == (size[1], size[0], 3)


def test_many_clipped_triangles_grow_the_buffers():
    # 500 triangles that each cross the near plane: clipping adds vertices and triangles
    rng = np.random.default_rng(1)
    n = 500
    pts = rng.uniform(-1, 1, (3 * n, 3))
    pts[0::3, 2] = 2.9   # one vertex of each just in front of the eye at z=3 -> near crossing
    pts[1::3, 2] = 5.0   # behind the eye
    v = vertex_array(pts)
    p, stats = draw((64, 48), v, np.arange(3 * n), uniforms=clip_uniforms(CAMERA))
    assert stats.triangles_clipped > 0
    assert (p.framebuffer.depth >= 0).all() and (p.framebuffer.depth <= 1).all()
