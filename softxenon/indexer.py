"""The VBO indexer and the shared vertex/index buffers (the seed's "VBO Indexer" and
"Model Loading" sections).

The seed's indexer walks the per-corner vertex list ("soup", 8 floats a corner: x y z,
u v, nx ny nz) and, for each corner, looks for an identical vertex among those already
kept; it keeps new ones and emits an index either way.  That is O(n^2) (or O(n log n)
with the tutorial's ``std::map`` of ``memcmp``-ed structs).  Here the same walk looks the
vertex up in a hash table of the rows kept so far (compiled, O(n)), so the output is
exactly the seed loop's: unique rows in order of first occurrence.

Equality is *by bits*, like the ``memcmp`` the seed's reference indexer uses:

* ``-0.0`` and ``0.0`` are different vertices (they differ in the sign bit);
* two NaNs with the same bit pattern are the same vertex, different payloads are not.

This is the only choice for which ``unique[indices]`` reproduces the soup bit for bit.
softxenon/corners.py deduplicates the loader's rows with the same table
(:func:`deduplicate`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from softxenon.raster.jit import njit

_MASK = (1 << 63) - 1  # hashes are kept in 63 bits: the same numbers compiled or not


@njit(cache=True, forceinline=True)
def _hash(row):
    """A hash of a row of int32 words (multiply-add per word, then a mix that brings the
    high bits down to the low ones, which pick the slot)."""
    h = 0
    for k in range(row.size):
        h = (h * 0x100000001B3 + (int(row[k]) & 0xFFFFFFFF)) & _MASK
    h ^= h >> 29
    h = (h * 0x3F58476D1CE4E5B9) & _MASK
    return h ^ (h >> 32)


def deduplicate(rows: np.ndarray, n: int) -> tuple[int, np.ndarray]:
    """Keep each distinct row of ``rows[:n]`` (int32 words, compared as bits) once, in
    order of first occurrence, moved to the front of ``rows``.  Returns (how many are
    kept, ``first``: int32 (n,), the number of each row's first copy).  The slots
    (a power of two, at least twice n, -1 where empty) are made here by numpy, which
    asks for huge pages (numba's arrays take many more page faults)."""
    size = 16
    while size < 2 * n:
        size *= 2
    first = np.empty(n, np.int32)
    kept = _deduplicate(rows, n, np.full(size, -1, np.int32), first)
    return kept, first


# The rows are looked up in a loop of their own, after they are all made: its look-ups
# do not wait on one another, so the processor has several of them in flight (inside
# the loop that makes the rows each one waited for its slot).
@njit(cache=True, nogil=True)
def _deduplicate(rows, n, slots, first):
    mask = slots.size - 1
    width = rows.shape[1]
    kept = 0
    for k in range(n):
        slot = _hash(rows[k]) & mask
        while True:
            s = slots[slot]
            if s < 0:  # a new row: the kept ones are rows[:kept], and kept <= k
                for c in range(width):  # a loop: slice assignment is slow to compile
                    rows[kept, c] = rows[k, c]
                slots[slot] = kept
                first[k] = kept
                kept += 1
                break
            same = True
            for c in range(width):
                if rows[s, c] != rows[k, c]:
                    same = False
                    break
            if same:
                first[k] = s
                break
            slot = (slot + 1) & mask
    return kept


@njit(cache=True, nogil=True)
def renumber(indices, first):
    """indices[i] = first[indices[i]], in place."""
    for i in range(indices.size):
        indices[i] = first[indices[i]]


def index_vertices(soup: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deduplicate the rows of ``soup`` (float32, shape (M, K)).

    Returns ``(unique, indices)``: ``unique`` is float32 (N, K) holding each distinct row
    once, in order of first occurrence; ``indices`` is uint32 (M,) with
    ``unique[indices]`` bitwise equal to ``soup``.  Rows compare by their bits (see the
    module docstring).  O(M).
    """
    soup = np.ascontiguousarray(soup, dtype=np.float32)
    if soup.ndim != 2:
        raise ValueError(f"soup must be 2-D (corners x floats), got shape {soup.shape}")
    m, k = soup.shape
    if m == 0:
        return soup.copy(), np.zeros(0, np.uint32)
    if k == 0:  # every empty row equals every other: one unique (empty) vertex
        return np.zeros((1, 0), np.float32), np.zeros(m, np.uint32)
    rows = soup.view(np.int32).copy()
    kept, first = deduplicate(rows, m)
    return rows[:kept].view(np.float32).copy(), first.view(np.uint32)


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
