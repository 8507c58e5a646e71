"""The loader's vertices: one row per triangle corner, deduplicated as it is made, compiled.

A row is ``x y z u v nx ny nz`` as float32 (plus ``r g b`` when the file has vertex
colours, so that colours take part in deduplication).  The normal is the corner's ``vn``
made unit length; without a ``vn``, the smooth normal of its position; and where either
is zero, the unit normal of its face.  The rows go straight into the indexer's hash table
(softxenon/indexer.py) instead of into a soup array first: the result is the same as
``index_vertices(soup)`` without the soup's memory.  Corners with the same (v, vt, vn)
and their own normal have the same row, so the last vertex made for each position is
remembered: most corners reuse it without a hash look-up (which, unlike it, touches
memory at random).
"""

from __future__ import annotations

import numpy as np

from softxenon.indexer import find_or_add, grown, has_room, new_table
from softxenon.normals import newell_normal, unit
from softxenon.raster.jit import float32_bits, njit


def corner_vertices(positions, texcoords, normals, colors, corner_v, corner_vt, corner_vn,
                    triangles, tri_face, face_starts, face_counts, smooth):
    """(unique rows float32 (N, 8 or 11), indices uint32 (3T,), how many corners got a
    generated normal).  ``colors`` is (P, 3), or (0, 3) when the file has none;
    ``smooth`` the unnormalised smooth normal of each position (it may be (0, 3) when
    every corner has a vn).  The arrays are made here, by numpy (huge pages)."""
    corners = 3 * len(triangles)
    # rarely more vertices than positions; if there are, the table grows
    keys, slots = new_table(min(corners, positions.shape[0] + 16), 11 if len(colors) else 8)
    indices = np.empty(corners, np.uint32)
    recent = np.full((positions.shape[0], 3), -1, np.int32)  # per position: vt, vn, vertex
    k = n = generated = 0
    while k < corners:
        if k:  # it stopped because the table is full
            keys, slots = grown(keys, slots, n)
        k, n, generated = _corner_rows(positions, texcoords, normals, colors, corner_v,
                                       corner_vt, corner_vn, triangles, tri_face, face_starts,
                                       face_counts, smooth, keys, slots, recent, indices,
                                       k, n, generated)
    return keys[:n].view(np.float32), indices, generated


@njit(cache=True, nogil=True, error_model="numpy")
def _corner_rows(positions, texcoords, normals, colors, corner_v, corner_vt, corner_vn,
                 triangles, tri_face, face_starts, face_counts, smooth, keys, slots, recent,
                 indices, k, n, generated):
    """Fill ``indices`` and the table (keys, slots, n rows kept) from corner k on, until
    the table is full: returns (next corner, n, generated)."""
    width = keys.shape[1]
    row = np.empty(width, np.int32)
    face = -1  # the face whose unit normal is in fx, fy, fz (computed when first needed)
    fx = fy = fz = 0.0
    while k < indices.size and has_room(keys, slots, n):
        t, j = k // 3, k % 3
        k += 1
        c = triangles[t, j]
        v, vt, vn = corner_v[c], corner_vt[c], corner_vn[c]
        if vn < 0:
            generated += 1
        # only corners with their own normal are remembered: the same (v, vt, vn)
        # has its own normal too, hence the same row
        if recent[v, 2] >= 0 and recent[v, 0] == vt and recent[v, 1] == vn:
            indices[3 * t + j] = recent[v, 2]
            continue
        if vn >= 0:
            nx, ny, nz, zero = unit(normals[vn, 0], normals[vn, 1], normals[vn, 2])
        else:
            nx, ny, nz, zero = unit(smooth[v, 0], smooth[v, 1], smooth[v, 2])
        if zero:  # the face's normal instead
            if face != tri_face[t]:
                face = tri_face[t]
                x, y, z = newell_normal(positions, corner_v, face_starts[face],
                                        np.int64(face_counts[face]))
                fx, fy, fz, _ = unit(x, y, z)
            nx, ny, nz = fx, fy, fz
        for axis in range(3):
            row[axis] = float32_bits(np.float32(positions[v, axis]))
        row[3] = float32_bits(np.float32(texcoords[vt, 0] if vt >= 0 else 0.0))
        row[4] = float32_bits(np.float32(texcoords[vt, 1] if vt >= 0 else 0.0))
        row[5] = float32_bits(np.float32(nx))
        row[6] = float32_bits(np.float32(ny))
        row[7] = float32_bits(np.float32(nz))
        if width == 11:
            for axis in range(3):
                row[8 + axis] = float32_bits(np.float32(colors[v, axis]))
        found = find_or_add(keys, slots, n, row)
        n += found == n
        indices[3 * t + j] = found
        if not zero:
            recent[v, 0], recent[v, 1], recent[v, 2] = vt, vn, found
    return k, n, generated
