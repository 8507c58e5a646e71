"""The loader's vertices: one row per triangle corner, deduplicated, compiled.

A row is ``x y z u v nx ny nz`` as float32 (plus ``r g b`` when the file has vertex
colours, so that colours take part in deduplication).  The normal is the corner's ``vn``
made unit length; without a ``vn``, the smooth normal of its position; and where either
is zero, the unit normal of its face.  Corners with the same (v, vt, vn) and their own
normal have the same row, so the last row made for each position is remembered: most
corners reuse it, and the others append a row.  The indexer (softxenon/indexer.py) then
keeps each distinct row once and the corners' numbers are renumbered: the result is
``index_vertices(soup)``'s without the soup's memory.
"""

from __future__ import annotations

import numpy as np

from softxenon.indexer import deduplicate, renumber
from softxenon.normals import newell_normal, unit
from softxenon.raster.jit import float32_bits, njit


def corner_vertices(positions, texcoords, normals, colors, corner_v, corner_vt, corner_vn,
                    triangles, tri_face, face_starts, face_counts, smooth):
    """(unique rows float32 (N, 8 or 11), indices uint32 (3T,), how many corners got a
    generated normal).  ``colors`` is (P, 3), or (0, 3) when the file has none;
    ``smooth`` the unnormalised smooth normal of each position (it may be (0, 3) when
    every corner has a vn).  The arrays are made here, by numpy (huge pages)."""
    corners = 3 * len(triangles)
    # rarely more rows than positions; if there are, the array grows
    rows = np.empty((max(min(corners, positions.shape[0] + 16), 1), 11 if len(colors) else 8),
                    np.int32)
    indices = np.empty(corners, np.uint32)
    recent = np.full((positions.shape[0], 3), -1, np.int32)  # per position: vt, vn, row
    k = n = generated = 0
    while k < corners:
        if k:  # it stopped because the rows are full
            bigger = np.empty((2 * rows.shape[0], rows.shape[1]), np.int32)
            bigger[:n] = rows[:n]
            rows = bigger
        k, n, generated = _corner_rows(positions, texcoords, normals, colors, corner_v,
                                       corner_vt, corner_vn, triangles, tri_face, face_starts,
                                       face_counts, smooth, rows, recent, indices, k, n,
                                       generated)
    kept, first = deduplicate(rows, n)
    if kept < n:
        renumber(indices, first)
    unique = rows[:kept] if 2 * kept >= n else rows[:kept].copy()  # the mesh keeps these
    return unique.view(np.float32), indices, generated


@njit(cache=True, nogil=True, error_model="numpy")
def _corner_rows(positions, texcoords, normals, colors, corner_v, corner_vt, corner_vn,
                 triangles, tri_face, face_starts, face_counts, smooth, rows, recent,
                 indices, k, n, generated):
    """Fill ``indices`` with row numbers and append the rows a corner cannot reuse to
    ``rows`` (n of them made), from corner k on, until ``rows`` is full: returns (next
    corner, n, generated)."""
    width = rows.shape[1]
    face = -1  # the face whose unit normal is in fx, fy, fz (computed when first needed)
    fx = fy = fz = 0.0
    corners = triangles.reshape(-1)  # corner k of the mesh is corner k % 3 of triangle k // 3
    while k < indices.size and n < rows.shape[0]:
        c = corners[k]
        v, vt, vn = corner_v[c], corner_vt[c], corner_vn[c]
        if vn < 0:
            generated += 1
        # only corners with their own normal are remembered: the same (v, vt, vn)
        # has its own normal too, hence the same row
        if recent[v, 2] >= 0 and recent[v, 0] == vt and recent[v, 1] == vn:
            indices[k] = recent[v, 2]
            k += 1
            continue
        if vn >= 0:
            nx, ny, nz, zero = unit(normals[vn, 0], normals[vn, 1], normals[vn, 2])
        else:
            nx, ny, nz, zero = unit(smooth[v, 0], smooth[v, 1], smooth[v, 2])
        if zero:  # the face's normal instead
            if face != tri_face[k // 3]:
                face = tri_face[k // 3]
                x, y, z = newell_normal(positions, corner_v, face_starts[face],
                                        np.int64(face_counts[face]))
                fx, fy, fz, _ = unit(x, y, z)
            nx, ny, nz = fx, fy, fz
        for axis in range(3):
            rows[n, axis] = float32_bits(np.float32(positions[v, axis]))
        rows[n, 3] = float32_bits(np.float32(texcoords[vt, 0] if vt >= 0 else 0.0))
        rows[n, 4] = float32_bits(np.float32(texcoords[vt, 1] if vt >= 0 else 0.0))
        rows[n, 5] = float32_bits(np.float32(nx))
        rows[n, 6] = float32_bits(np.float32(ny))
        rows[n, 7] = float32_bits(np.float32(nz))
        if width == 11:
            for axis in range(3):
                rows[n, 8 + axis] = float32_bits(np.float32(colors[v, axis]))
        indices[k] = n
        if not zero:
            recent[v, 0], recent[v, 1], recent[v, 2] = vt, vn, n
        n += 1
        k += 1
    return k, n, generated
