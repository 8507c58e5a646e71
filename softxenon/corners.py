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
from softxenon.normals import newell_normal, unit, unit_rows
from softxenon.raster.jit import float32_bits, njit


@njit(cache=True, error_model="numpy")
def corner_vertices(positions, texcoords, normals, colors, corner_v, corner_vt, corner_vn,
                    triangles, tri_face, face_starts, face_counts, smooth):
    """(keys, n, indices, generated): the unique rows are keys[:n], float32 bits (8 or 11
    columns); indices uint32 (3T,); generated: how many corners got a generated normal.  ``colors`` is (P, 3), or (0, 3) when the file has none; ``smooth``
    the unnormalised smooth normal of each position (it may be (0, 3) when every corner
    has a vn)."""
    width = 11 if colors.shape[0] else 8
    file_unit, file_zero = unit_rows(normals)
    smooth_unit, smooth_zero = unit_rows(smooth)
    keys, slots = new_table(min(3 * triangles.shape[0], positions.shape[0] + 16), width)
    indices = np.empty(3 * triangles.shape[0], np.uint32)
    recent = np.full((positions.shape[0], 3), -1, np.int32)  # per position: vt, vn, vertex
    row = np.empty(width, np.int32)
    n = np.int64(0)  # not a literal 0: the indexer's functions would be compiled for it
    generated = 0
    face = -1  # the face whose unit normal is in fx, fy, fz (computed when first needed)
    fx = fy = fz = 0.0
    for t in range(triangles.shape[0]):
        for j in range(3):
            c = triangles[t, j]
            v, vt, vn = corner_v[c], corner_vt[c], corner_vn[c]
            if vn < 0:
                generated += 1
            own = not (file_zero[vn] if vn >= 0 else smooth_zero[v])  # else the face's
            if own and recent[v, 2] >= 0 and recent[v, 0] == vt and recent[v, 1] == vn:
                indices[3 * t + j] = recent[v, 2]
                continue
            for axis in range(3):
                row[axis] = float32_bits(np.float32(positions[v, axis]))
            row[3] = float32_bits(np.float32(texcoords[vt, 0] if vt >= 0 else 0.0))
            row[4] = float32_bits(np.float32(texcoords[vt, 1] if vt >= 0 else 0.0))
            if own:
                normal, i = (file_unit, vn) if vn >= 0 else (smooth_unit, v)
                for axis in range(3):
                    row[5 + axis] = float32_bits(np.float32(normal[i, axis]))
            else:
                if face != tri_face[t]:
                    face = tri_face[t]
                    nx, ny, nz = newell_normal(positions, corner_v, face_starts[face],
                                               np.int64(face_counts[face]))
                    fx, fy, fz, _ = unit(nx, ny, nz)
                row[5] = float32_bits(np.float32(fx))
                row[6] = float32_bits(np.float32(fy))
                row[7] = float32_bits(np.float32(fz))
            if width == 11:
                for axis in range(3):
                    row[8 + axis] = float32_bits(np.float32(colors[v, axis]))
            if not has_room(keys, slots, n):
                keys, slots = grown(keys, slots, n)
            k = find_or_add(keys, slots, n, row)
            n += k == n
            indices[3 * t + j] = k
            if own:
                recent[v, 0], recent[v, 1], recent[v, 2] = vt, vn, k
    return keys, n, indices, generated
