"""Normals for polygon meshes, compiled (used by the OBJ loader).

* :func:`newell_normal`: one polygon's normal, robust for non-planar and concave
  polygons; its length is twice the polygon's area, so it doubles as the area weight.
* :func:`smooth_normals`: area-weighted vertex normals per position index, the sum of the
  (unnormalised) cross products of every triangle that uses the position.
* :func:`unit`: a vector made unit length, with a zero-length one reported instead of
  divided by 0.

Each rounds exactly as the numpy code it replaced did (``np.add.reduceat``, ``np.cross``,
``np.bincount``, ``np.einsum``), so meshes load to the same bits as before.
"""

from __future__ import annotations

import math

import numpy as np

from softxenon.raster.jit import njit


@njit(cache=True, forceinline=True)
def _newell_term(positions, corner_v, start, count, k):
    """Newell's term for the edge from corner k (a corner number, start <= k < start +
    count) to the next one, wrapping round: the cross product terms written in the form
    that cancels a common offset well."""
    a = corner_v[k]
    b = corner_v[k + 1] if k + 1 < start + count else corner_v[start]
    p0, p1, p2 = positions[a, 0], positions[a, 1], positions[a, 2]
    q0, q1, q2 = positions[b, 0], positions[b, 1], positions[b, 2]
    return (p1 - q1) * (p2 + q2), (p2 - q2) * (p0 + q0), (p0 - q0) * (p1 + q1)


@njit(cache=True)
def _block_sum(positions, corner_v, start, count, lo, n):
    """The sum of terms of corners lo .. lo + n - 1 (n <= 128) as numpy's pairwise summation adds
    them: from -0.0 one by one below 8 terms, else in 8 running sums combined as a tree."""
    if n < 8:
        x = y = z = -0.0
        for k in range(lo, lo + n):
            tx, ty, tz = _newell_term(positions, corner_v, start, count, k)
            x += tx
            y += ty
            z += tz
        return x, y, z
    r = np.empty((8, 3))
    for j in range(8):
        r[j, 0], r[j, 1], r[j, 2] = _newell_term(positions, corner_v, start, count, lo + j)
    i = 8
    while i < n - n % 8:
        for j in range(8):
            tx, ty, tz = _newell_term(positions, corner_v, start, count, lo + i + j)
            r[j, 0] += tx
            r[j, 1] += ty
            r[j, 2] += tz
        i += 8
    s = np.empty(3)
    for c in range(3):
        s[c] = ((r[0, c] + r[1, c]) + (r[2, c] + r[3, c])) + ((r[4, c] + r[5, c])
                                                              + (r[6, c] + r[7, c]))
    while i < n:
        tx, ty, tz = _newell_term(positions, corner_v, start, count, lo + i)
        s[0] += tx
        s[1] += ty
        s[2] += tz
        i += 1
    return s[0], s[1], s[2]


@njit(cache=True)
def _pairwise(positions, corner_v, start, count, lo, n):
    """The sum of terms lo .. lo + n - 1 in numpy's pairwise order (np.add.reduce over a
    strided axis): blocks of up to 128 terms, longer runs split in two halves (the first
    a multiple of 8) and summed left + right.  The halving is walked with a stack, not by
    recursion (numba cannot cache recursive functions)."""
    if n <= 128:
        return _block_sum(positions, corner_v, start, count, lo, n)
    todo = np.empty((64, 3), np.int64)  # (lo, n, halves already pushed): depth <= 64
    sums = np.empty((64, 3))
    todo[0, 0], todo[0, 1], todo[0, 2] = lo, n, 0
    depth, values = 1, 0
    while depth:
        depth -= 1
        a, m, split = todo[depth, 0], todo[depth, 1], todo[depth, 2]
        if m <= 128:
            sums[values, 0], sums[values, 1], sums[values, 2] = _block_sum(
                positions, corner_v, start, count, a, m)
            values += 1
        elif split:  # both halves are summed: add them, left + right
            values -= 1
            for c in range(3):
                sums[values - 1, c] = sums[values - 1, c] + sums[values, c]
        else:
            half = m // 2
            half -= half % 8
            todo[depth, 2] = 1
            todo[depth + 1, 0], todo[depth + 1, 1], todo[depth + 1, 2] = a + half, m - half, 0
            todo[depth + 2, 0], todo[depth + 2, 1], todo[depth + 2, 2] = a, half, 0
            depth += 3  # the left half is on top: summed first
    return sums[0, 0], sums[0, 1], sums[0, 2]


@njit(cache=True, forceinline=True)
def newell_normal(positions, corner_v, start, count):
    """Newell's normal of the polygon with corners ``positions[corner_v[start:start +
    count]]`` in winding order: it points the way a counter-clockwise winding faces and
    is 2 * area long (for a triangle, cross(b - a, c - a)).  ``count`` >= 1.
    The first term plus the pairwise sum of the others: np.add.reduceat's order."""
    # (no literal numbers in these calls: numba compiles a function once per literal)
    x, y, z = _newell_term(positions, corner_v, start, count, start)
    # the others (none for count 1: x + -0.0 is x), in two arms that both read the
    # arrays: an arm that does not would keep numba counting references to them
    sx = sy = sz = -0.0
    if count <= 8:  # the usual polygon: one by one from -0.0, written out
        for k in range(start + 1, start + count):
            tx, ty, tz = _newell_term(positions, corner_v, start, count, k)
            sx, sy, sz = sx + tx, sy + ty, sz + tz
    else:
        sx, sy, sz = _pairwise(positions, corner_v, start, count, start + 1, count - 1)
    return x + sx, y + sy, z + sz


@njit(cache=True, forceinline=True)
def cross(a0, a1, a2, b0, b1, b2):
    """a x b, term by term as np.cross computes it."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, forceinline=True)
def unit(x, y, z):
    """(x, y, z) / its length, and whether the length was 0 (then the vector stays 0);
    the squares summed as np.einsum("ij,ij->i") sums them (x, z, then y)."""
    length = math.sqrt((x * x + z * z) + y * y)
    if length == 0.0:
        return x, y, z, True
    return x / length, y / length, z / length, False


def smooth_normals(positions: np.ndarray, corner_v: np.ndarray, triangles: np.ndarray):
    """Area-weighted vertex normals per position: float64 (P, 3), NOT normalised (zero
    where no non-degenerate triangle touches the position).  ``triangles`` (T, 3) are
    corner numbers (into ``corner_v``), counter-clockwise."""
    out = np.zeros((positions.shape[0], 3))
    _add_cross_products(positions, corner_v, triangles, out)
    return out


@njit(cache=True, nogil=True)
def _add_cross_products(positions, corner_v, triangles, out):
    for t in range(triangles.shape[0]):
        a, b, c = corner_v[triangles[t, 0]], corner_v[triangles[t, 1]], corner_v[triangles[t, 2]]
        # the cross product's length is twice the triangle's area: summing it unnormalised
        # is what makes the average area-weighted
        nx, ny, nz = cross(positions[b, 0] - positions[a, 0], positions[b, 1] - positions[a, 1],
                           positions[b, 2] - positions[a, 2], positions[c, 0] - positions[a, 0],
                           positions[c, 1] - positions[a, 1], positions[c, 2] - positions[a, 2])
        # a triangle with a non-finite corner adds nothing: its NaN would spread to the
        # normals of every good triangle sharing a position with it (the pipeline drops it)
        if not (math.isfinite(nx) and math.isfinite(ny) and math.isfinite(nz)):
            continue
        for p in (a, b, c):
            out[p, 0] += nx
            out[p, 1] += ny
            out[p, 2] += nz
