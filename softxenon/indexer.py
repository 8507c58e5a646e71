"""The VBO indexer and the shared vertex/index buffers (the seed's "VBO Indexer" and
"Model Loading" sections).

The seed's indexer walks the per-corner vertex list ("soup", 8 floats a corner: x y z,
u v, nx ny nz) and, for each corner, looks for an identical vertex among those already
kept; it keeps new ones and emits an index either way.  That is O(n^2) (or O(n log n)
with the tutorial's ``std::map`` of ``memcmp``-ed structs).  Here the same result comes
from one sort: every row is viewed as an opaque byte string, ``np.unique`` sorts those,
and the unique rows are then put back in order of first occurrence, so the output is
exactly what the seed's loop would produce.

Equality is *by bits*, like the ``memcmp`` the seed's reference indexer uses:

* ``-0.0`` and ``0.0`` are different vertices (they differ in the sign bit);
* two NaNs with the same bit pattern are the same vertex, different payloads are not.

This is the only choice for which ``unique[indices]`` reproduces the soup bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def index_vertices(soup: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deduplicate the rows of ``soup`` (float32, shape (M, K)).

    Returns ``(unique, indices)``: ``unique`` is float32 (N, K) holding each distinct row
    once, in order of first occurrence; ``indices`` is uint32 (M,) with
    ``unique[indices]`` bitwise equal to ``soup``.  Rows compare by their bits (see the
    module docstring).  O(M log M).
    """
    soup = np.ascontiguousarray(soup, dtype=np.float32)
    if soup.ndim != 2:
        raise ValueError(f"soup must be 2-D (corners x floats), got shape {soup.shape}")
    m, k = soup.shape
    if m == 0:
        return soup.copy(), np.zeros(0, np.uint32)
    if k == 0:  # every empty row equals every other: one unique (empty) vertex
        return np.zeros((1, 0), np.float32), np.zeros(m, np.uint32)
    # One opaque k*4-byte "void" item per row: np.unique compares those with memcmp.
    rows = soup.view(np.dtype((np.void, 4 * k))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    # np.unique numbers the rows in sorted (byte) order; renumber them in order of first
    # appearance so the result matches the seed's sequential loop.
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    unique = soup[first[order]]
    indices = rank[inverse.ravel()].astype(np.uint32)
    return unique, indices


@dataclass
class PackedBuffers:
    """Several meshes in one vertex buffer and one index buffer (the seed's shared VBO/IBO).

    ``vertices``: float32 (sum of N, 8), the meshes' unique vertices one after another.
    ``indices``:  uint32, the meshes' indices one after another, ABSOLUTE: each mesh's
                  indices already have its vertex offset added, so
                  ``vertices[indices[i0:i0+n]]`` are model k's triangle corners.
    ``table``:    int64 (n_models, 3): (vertex_offset, index_offset, index_count) per mesh,
                  what the seed hands to glBufferSubData / the draw call.
    """

    vertices: np.ndarray
    indices: np.ndarray
    table: np.ndarray

    def model_slice(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Model k's (vertices, indices-relative-to-those-vertices), for tests and tools."""
        v0, i0, n = (int(x) for x in self.table[k])
        v1 = int(self.table[k + 1, 0]) if k + 1 < len(self.table) else len(self.vertices)
        return self.vertices[v0:v1], self.indices[i0 : i0 + n] - np.uint32(v0)


def pack_meshes(meshes) -> PackedBuffers:
    """Concatenate the meshes' vertices and indices into shared buffers with per-model
    offsets (see :class:`PackedBuffers`).  Accepts anything with ``vertices`` (float32
    (N, 8)) and ``indices`` (uint32) attributes, i.e. :class:`softxenon.obj.Mesh`."""
    table = np.zeros((len(meshes), 3), dtype=np.int64)
    vertex_parts, index_parts = [], []
    v_off = i_off = 0
    for k, mesh in enumerate(meshes):
        verts = np.asarray(mesh.vertices, dtype=np.float32).reshape(-1, 8)
        idx = np.asarray(mesh.indices, dtype=np.int64).ravel()
        table[k] = (v_off, i_off, idx.size)
        vertex_parts.append(verts)
        index_parts.append(idx + v_off)
        v_off += len(verts)
        i_off += idx.size
    if v_off > np.iinfo(np.uint32).max:
        raise ValueError("too many vertices for 32-bit indices")
    vertices = np.concatenate(vertex_parts) if vertex_parts else np.zeros((0, 8), np.float32)
    indices = np.concatenate(index_parts) if index_parts else np.zeros(0, np.int64)
    return PackedBuffers(
        vertices=np.ascontiguousarray(vertices, dtype=np.float32),
        indices=indices.astype(np.uint32),
        table=table,
    )
