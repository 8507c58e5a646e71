"""The VBO indexer (softxenon.indexer): dedup by bits, first-occurrence order, packing."""

from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from softxenon.indexer import PackedBuffers, index_vertices, pack_meshes


def _naive_index(soup):
    """The seed's loop, literally: linear search among the vertices kept so far."""
    unique, indices = [], []
    for row in soup:
        key = row.tobytes()
        for j, kept in enumerate(unique):
            if kept.tobytes() == key:
                indices.append(j)
                break
        else:
            indices.append(len(unique))
            unique.append(row)
    return np.array(unique, np.float32).reshape(-1, soup.shape[1]), np.array(indices, np.uint32)


def test_quad_from_two_triangles_has_four_vertices():
    a, b, c, d = ([0, 0, 0, 0, 0, 0, 0, 1], [1, 0, 0, 1, 0, 0, 0, 1],
                  [1, 1, 0, 1, 1, 0, 0, 1], [0, 1, 0, 0, 1, 0, 0, 1])
    soup = np.array([a, b, c, a, c, d], np.float32)
    unique, indices = index_vertices(soup)
    assert unique.dtype == np.float32 and indices.dtype == np.uint32
    assert indices.tolist() == [0, 1, 2, 0, 2, 3]
    assert unique.tolist() == [a, b, c, d]  # first-occurrence order


def test_order_is_first_occurrence_not_sorted():
    soup = np.array([[5.0], [1.0], [5.0], [3.0], [1.0]], np.float32)
    unique, indices = index_vertices(soup)
    assert unique[:, 0].tolist() == [5.0, 1.0, 3.0]
    assert indices.tolist() == [0, 1, 0, 2, 1]


def test_negative_zero_is_a_different_vertex():
    soup = np.array([[0.0, 1.0], [-0.0, 1.0], [0.0, 1.0]], np.float32)
    unique, indices = index_vertices(soup)
    assert indices.tolist() == [0, 1, 0]
    assert np.signbit(unique[1, 0]) and not np.signbit(unique[0, 0])


def test_nan_rows_merge_only_with_the_same_bit_pattern():
    quiet = np.array([0x7FC00000], np.uint32).view(np.float32)[0]
    payload = np.array([0x7FC00001], np.uint32).view(np.float32)[0]
    soup = np.array([[quiet, 0], [quiet, 0], [payload, 0]], np.float32)
    unique, indices = index_vertices(soup)
    assert indices.tolist() == [0, 0, 1]
    assert unique.view(np.uint32)[:, 0].tolist() == [0x7FC00000, 0x7FC00001]


def test_empty_soup():
    unique, indices = index_vertices(np.zeros((0, 8), np.float32))
    assert unique.shape == (0, 8) and indices.shape == (0,) and indices.dtype == np.uint32


# Few distinct values so that duplicates (and -0.0 / NaN collisions) are common.
_values = st.sampled_from([0.0, -0.0, 1.0, -1.5, 0.25, float("nan"), float("inf"),
                          float(np.float32(3e38))])


@settings(max_examples=200, deadline=None)
@given(hnp.arrays(np.float32, st.tuples(st.integers(0, 60), st.integers(1, 8)), elements=_values))
def test_expanding_the_indices_reproduces_the_soup_bitwise(soup):
    unique, indices = index_vertices(soup)
    assert unique.dtype == np.float32 and indices.dtype == np.uint32
    assert np.array_equal(unique[indices].view(np.uint32), soup.view(np.uint32))
    # Unique rows really are unique, and numbered in order of first occurrence.
    assert len({row.tobytes() for row in unique}) == len(unique)
    if len(indices):
        firsts = np.unique(indices, return_index=True)[1]
        assert np.all(np.diff(firsts) > 0)
        assert indices.max() == len(unique) - 1


@settings(max_examples=100, deadline=None)
@given(hnp.arrays(np.float32, st.tuples(st.integers(0, 30), st.just(3)),
                  elements=st.floats(width=32, allow_nan=True)))
def test_same_result_as_the_seeds_linear_search(soup):
    unique, indices = index_vertices(soup)
    ref_unique, ref_indices = _naive_index(soup)
    assert np.array_equal(unique.view(np.uint32), ref_unique.view(np.uint32))
    assert np.array_equal(indices, ref_indices)


def _mesh(n_vertices, indices, fill):
    return SimpleNamespace(vertices=np.full((n_vertices, 8), fill, np.float32),
                           indices=np.array(indices, np.uint32))


def test_pack_meshes_offsets_and_absolute_indices():
    a = _mesh(3, [0, 1, 2], 1.0)
    b = _mesh(4, [0, 1, 2, 0, 2, 3], 2.0)
    packed = pack_meshes([a, b])
    assert isinstance(packed, PackedBuffers)
    assert packed.vertices.shape == (7, 8) and packed.vertices.dtype == np.float32
    assert packed.table.dtype == np.int64
    assert packed.table.tolist() == [[0, 0, 3], [3, 3, 6]]
    assert packed.indices.dtype == np.uint32
    assert packed.indices.tolist() == [0, 1, 2, 3, 4, 5, 3, 5, 6]
    # Model b's triangles, read through the shared buffers, are b's own corners.
    v0, i0, n = packed.table[1]
    assert np.all(packed.vertices[packed.indices[i0:i0 + n]] == 2.0)
    verts, rel = packed.model_slice(1)
    assert np.array_equal(verts, b.vertices) and np.array_equal(rel, b.indices)


def test_pack_no_meshes():
    packed = pack_meshes([])
    assert packed.vertices.shape == (0, 8) and packed.indices.shape == (0,)
    assert packed.table.shape == (0, 3)
