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
The table is also what softxenon/corners.py fills while it builds the loader's rows;
its arrays are made and grown in Python, the loops that fill them are compiled.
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


def new_table(rows: int, width: int):
    """Room for about ``rows`` unique rows of ``width`` words: (keys (rows, width) int32,
    slots, a power of two at least twice as many, -1 where empty).  Made here by numpy,
    which asks for huge pages (numba's arrays take many more page faults)."""
    size = 16
    while size < 2 * rows:
        size *= 2
    return np.empty((max(rows, 1), width), np.int32), np.full(size, -1, np.int32)


def grown(keys: np.ndarray, slots: np.ndarray, n: int):
    """The table holding n rows, twice as large (its slots rebuilt)."""
    bigger, slots = new_table(2 * keys.shape[0], keys.shape[1])
    bigger[:n] = keys[:n]
    _rebuild(bigger, slots, n)
    return bigger, slots


@njit(cache=True, nogil=True)
def _rebuild(keys, slots, n):
    """Put rows 0 .. n - 1 of ``keys`` into the empty ``slots``."""
    mask = slots.size - 1
    for k in range(n):
        slot = _hash(keys[k]) & mask
        while slots[slot] >= 0:
            slot = (slot + 1) & mask
        slots[slot] = k


@njit(cache=True, forceinline=True)
def has_room(keys, slots, n):
    """Whether the table holding n rows takes one more (slots at most half full)."""
    return n < keys.shape[0] and 2 * (n + 1) <= slots.size


@njit(cache=True, forceinline=True)
def find_or_add(keys, slots, n, row):
    """The number of ``row`` among the n rows kept in ``keys``; if it is new it becomes
    row n (the caller counts it).  The table must have room (:func:`has_room`).  (The
    copies are loops: numba's slice assignment takes seconds to compile.)"""
    mask = slots.size - 1
    slot = _hash(row) & mask
    while True:
        k = slots[slot]
        if k < 0:
            for c in range(row.size):
                keys[n, c] = row[c]
            slots[slot] = n
            return n
        same = True
        for c in range(row.size):
            if keys[k, c] != row[c]:
                same = False
                break
        if same:
            return k
        slot = (slot + 1) & mask


@njit(cache=True, nogil=True)
def _index_rows(bits, keys, slots, indices, r, n):
    """Index rows r .. of ``bits`` until the table is full: returns (next row, n)."""
    while r < bits.shape[0] and has_room(keys, slots, n):
        k = find_or_add(keys, slots, n, bits[r])
        n += k == n
        indices[r] = k
        r += 1
    return r, n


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
    bits = soup.view(np.int32)
    keys, slots = new_table(min(m, 1 << 16), k)
    indices = np.empty(m, np.uint32)
    r = n = 0
    while r < m:
        if r:  # it stopped because the table is full
            keys, slots = grown(keys, slots, n)
        r, n = _index_rows(bits, keys, slots, indices, r, n)
    return keys[:n].view(np.float32).copy(), indices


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
