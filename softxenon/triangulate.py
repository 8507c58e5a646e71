"""Polygons to triangles, compiled (used by the OBJ loader).

A polygon with a corner turning against its Newell normal is concave and is ear-clipped
in its plane (a 2-D basis with u x w = normal, so the winding survives the projection);
all others, and all triangles, are fanned from their first corner.  Either way each
triangle has the polygon's winding, and a concave polygon never covers its notch.

The arithmetic is the numpy code's this replaced, rounding for rounding, so that every
ear is cut where it was: the convexity test sums as ``np.einsum`` does, and the
projection uses fused multiply-adds where ``np.linalg.norm`` and ``points @ u`` called
OpenBLAS (ddot and dgemv, whose kernels fuse them).  Near-collinear corners in a tilted
plane decide differently otherwise.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from softxenon.normals import cross, newell_normal
from softxenon.raster.jit import fma, njit


@njit(cache=True, forceinline=True)
def _length(x, y, z):
    """sqrt((x*x + y*y) + z*z): np.linalg.norm along an axis (np.add.reduce)."""
    return math.sqrt((x * x + y * y) + z * z)


@njit(cache=True, forceinline=True, error_model="numpy")
def is_concave(positions, corner_v, start, count, nx, ny, nz):
    """Whether the polygon has a corner that turns against the normal (nx, ny, nz) by
    more than a relative tolerance (collinear corners, turn ~ 0, are not a notch).
    (One way out of the loop: an early return kept numba counting references to the
    arrays at every call, see softxenon/objscan.py.)"""
    n_length = _length(nx, ny, nz)
    concave = False
    k = 0
    while k < count and not concave:
        p = corner_v[start + k]
        q = corner_v[start + (k - 1 if k > 0 else count - 1)]  # previous corner
        r = corner_v[start + (k + 1 if k + 1 < count else 0)]  # next corner
        ix, iy, iz = (positions[p, 0] - positions[q, 0], positions[p, 1] - positions[q, 1],
                      positions[p, 2] - positions[q, 2])
        ox, oy, oz = (positions[r, 0] - positions[p, 0], positions[r, 1] - positions[p, 1],
                      positions[r, 2] - positions[p, 2])
        cx, cy, cz = cross(ix, iy, iz, ox, oy, oz)
        turn = (cx * nx + cz * nz) + cy * ny
        if turn < 0.0:  # the tolerance is below zero: only then is the scale needed
            scale = (_length(ix, iy, iz) * _length(ox, oy, oz)) * n_length
            concave = turn < -1e-9 * scale
        k += 1
    return concave


@njit(cache=True, forceinline=True)
def _blas_length(x, y, z):
    """np.linalg.norm of one 3-vector: the square root of OpenBLAS's ddot."""
    return math.sqrt(fma(z, z, fma(y, y, x * x)))


@njit(cache=True, forceinline=True, error_model="numpy")
def _project(positions, corner_v, start, count, nx, ny, nz, pts):
    """The polygon's corners in a 2-D basis (u, w) of its plane, u x w = normal, into
    pts[:count]: counter-clockwise around the normal stays counter-clockwise."""
    length = _blas_length(nx, ny, nz)
    zx, zy, zz = nx / length, ny / length, nz / length
    hx, hy, hz = (1.0, 0.0, 0.0) if abs(zx) < 0.9 else (0.0, 1.0, 0.0)
    ux, uy, uz = cross(hx, hy, hz, zx, zy, zz)
    length = _blas_length(ux, uy, uz)
    ux, uy, uz = ux / length, uy / length, uz / length
    wx, wy, wz = cross(zx, zy, zz, ux, uy, uz)
    for k in range(count):
        p = corner_v[start + k]
        x, y, z = positions[p, 0], positions[p, 1], positions[p, 2]
        pts[k, 0] = fma(z, uz, fma(x, ux, y * uy))  # dgemv's order
        pts[k, 1] = fma(z, wz, fma(x, wx, y * wy))


@njit(cache=True, forceinline=True)
def _turn(pts, a, b, c):
    """The 2-D cross product (b - a) x (c - a): > 0 where a, b, c turn left."""
    return ((pts[b, 0] - pts[a, 0]) * (pts[c, 1] - pts[a, 1])
            - (pts[b, 1] - pts[a, 1]) * (pts[c, 0] - pts[a, 0]))


@njit(cache=True, forceinline=True)
def _same_point(pts, p, q):
    return pts[p, 0] == pts[q, 0] and pts[p, 1] == pts[q, 1]


@njit(cache=True, forceinline=True)
def _inside(pts, a, b, c, q):
    """Whether q lies in the triangle a, b, c or on its edges (and is not a copy of a corner)."""
    if _same_point(pts, q, a) or _same_point(pts, q, b) or _same_point(pts, q, c):
        return False
    return _turn(pts, a, b, q) >= 0 and _turn(pts, b, c, q) >= 0 and _turn(pts, c, a, q) >= 0


@njit(cache=True, forceinline=True)
def _emit(triangles, tri_face, t, face, a, b, c):
    triangles[t, 0], triangles[t, 1], triangles[t, 2] = a, b, c
    tri_face[t] = face
    return t + 1


@njit(cache=True, forceinline=True)
def _ear_clip(pts, count, remaining, triangles, tri_face, t, face, start):
    """Ear-clip the simple polygon pts[:count], counter-clockwise, into triangles[t:]
    (corner numbers start + local corner), counter-clockwise too.  Returns the next t.
    The first ear found going round from the first corner is cut, then the search starts
    over; with no ear left (self-intersecting or degenerate) the rest is fanned."""
    for k in range(count):
        remaining[k] = k
    m = count
    while m > 3:
        cut = False
        for k in range(m):
            a = remaining[k - 1 if k > 0 else m - 1]
            b = remaining[k]
            c = remaining[k + 1 if k + 1 < m else 0]
            if _turn(pts, a, b, c) <= 0:
                continue  # reflex or degenerate corner: not an ear
            covers = False
            for r in range(m):
                q = remaining[r]
                if q != a and q != b and q != c and _inside(pts, a, b, c, q):
                    covers = True  # another corner inside: cutting here would cover it
                    break
            if covers:
                continue
            t = _emit(triangles, tri_face, t, face, start + a, start + b, start + c)
            for r in range(k, m - 1):
                remaining[r] = remaining[r + 1]
            m -= 1
            cut = True
            break
        if not cut:
            for j in range(1, m - 1):
                t = _emit(triangles, tri_face, t, face, start + remaining[0],
                          start + remaining[j], start + remaining[j + 1])
            return t
    return _emit(triangles, tri_face, t, face, start + remaining[0], start + remaining[1],
                 start + remaining[2])


# Meshes from this many faces on are triangulated in two halves at once, on two threads
# (the kernel releases the GIL; each face's triangles go where one pass would put them).
SPLIT_FROM = 100_000


def triangulate(positions: np.ndarray, corner_v: np.ndarray, counts: np.ndarray):
    """Triangles of every face, in file order: (triangles int32 (T, 3) of corner numbers,
    the face of each int32 (T,), how many faces were concave).  Face f has corners
    ``corner_v[start_f : start_f + counts[f]]``; every count >= 3.  (The arrays are made
    here, by numpy, which asks for huge pages: fewer page faults than numba's.)"""
    total = int(np.sum(counts, dtype=np.int64)) - 2 * len(counts)
    triangles = np.empty((total, 3), np.int32)
    tri_face = np.empty(total, np.int32)
    faces = len(counts)
    if faces < max(SPLIT_FROM, 2):
        concave = _triangulate(positions, corner_v, counts, 0, faces, 0, 0, triangles, tri_face)
        return triangles, tri_face, concave
    half = faces // 2
    start = int(np.sum(counts[:half], dtype=np.int64))  # the second half's first corner
    second = []
    thread = threading.Thread(target=lambda: second.append(_triangulate(
        positions, corner_v, counts, half, faces, start, start - 2 * half, triangles, tri_face)))
    thread.start()
    try:
        concave = _triangulate(positions, corner_v, counts, 0, half, 0, 0, triangles, tri_face)
    finally:
        thread.join()
    return triangles, tri_face, concave + second[0]


@njit(cache=True, nogil=True, error_model="numpy")
def _triangulate(positions, corner_v, counts, first, last, start, t, triangles, tri_face):
    """Faces first .. last - 1, the first of them starting at corner ``start``, into
    triangles[t:]: returns how many were concave."""
    largest = 0
    for f in range(first, last):
        largest = max(largest, counts[f])
    pts = np.empty((largest, 2))
    remaining = np.empty(largest, np.int64)
    # np.int64 where a plain number would be a literal: numba compiles a helper again for
    # each literal value it is given
    t = np.int64(t)
    start = np.int64(start)
    concave = 0
    for f in range(first, last):
        n = np.int64(counts[f])
        ear = False
        if n > 3:  # a triangle is never concave
            nx, ny, nz = newell_normal(positions, corner_v, start, n)
            ear = is_concave(positions, corner_v, start, n, nx, ny, nz)
            if ear:
                concave += 1
                _project(positions, corner_v, start, n, nx, ny, nz, pts)
                t = _ear_clip(pts, n, remaining, triangles, tri_face, t, f, start)
        if not ear:  # fan: triangles (0, j, j + 1) for j = 1 .. n - 2
            for j in range(1, n - 1):
                t = _emit(triangles, tri_face, t, f, start, start + j, start + j + 1)
        start += n
    return concave
