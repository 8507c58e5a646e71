"""Normals for polygon meshes, vectorised with numpy (used by the OBJ loader).

* :func:`newell_normals`: one normal per polygon, robust for non-planar and concave
  polygons; its length is twice the polygon's area, so it doubles as the area weight.
* :func:`smooth_normals`: area-weighted vertex normals per position index, the sum of the
  (unnormalised) cross products of every triangle that uses the position.
* :func:`normalize`: unit vectors, with zero-length rows reported instead of divided by 0.
"""

from __future__ import annotations

import numpy as np


def newell_normals(points: np.ndarray, starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Newell's normal of each polygon.

    ``points`` (C, 3) are the polygons' corners one polygon after another; polygon k is
    ``points[starts[k] : starts[k] + counts[k]]`` in winding order.  Returns float64 (F, 3),
    pointing the way a counter-clockwise winding faces, of length 2 * area (for a
    triangle it equals ``cross(b - a, c - a)``).  Every count must be >= 1.
    """
    points = np.asarray(points, dtype=np.float64)
    if len(counts) == 0:
        return np.zeros((0, 3))
    nxt = _next_corner(starts, counts)
    p, q = points, points[nxt]
    # Newell: sum over the edges (p -> q) of the cross product terms; it is exactly
    # sum(cross(p, q)), written in the form that cancels a common offset well.
    terms = np.stack(
        [
            (p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2]),
            (p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0]),
            (p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1]),
        ],
        axis=1,
    )
    return np.add.reduceat(terms, starts, axis=0)


def smooth_normals(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals per position: float64 (P, 3), NOT normalised
    (zero where no non-degenerate triangle touches the position).

    ``triangles`` is int (T, 3) of position indices, counter-clockwise.
    """
    positions = np.asarray(positions, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    a, b, c = (positions[triangles[:, k]] for k in range(3))
    # The cross product's length is twice the triangle's area: summing it unnormalised
    # is what makes the average area-weighted.
    cross = np.cross(b - a, c - a)
    # A triangle with a non-finite corner adds nothing: its NaN would spread to the
    # normals of every good triangle sharing a position with it (the pipeline drops it).
    cross[~np.isfinite(cross).all(axis=1)] = 0.0
    corners = triangles.ravel()
    out = np.empty((len(positions), 3))
    for axis in range(3):
        out[:, axis] = np.bincount(
            corners, weights=np.repeat(cross[:, axis], 3), minlength=len(positions)
        )
    return out


def normalize(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (unit vectors, mask of rows that had zero length).  Zero rows stay zero;
    non-finite rows stay non-finite."""
    vectors = np.asarray(vectors, dtype=np.float64)
    length = np.sqrt(np.einsum("ij,ij->i", vectors, vectors))
    zero = length == 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = vectors / np.where(zero, 1.0, length)[:, None]
    return unit, zero


def _next_corner(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """For corners laid out polygon after polygon, the index of each corner's successor
    (the last corner of a polygon wraps round to its first)."""
    total = int(np.sum(counts))
    nxt = np.arange(1, total + 1)
    ends = np.asarray(starts) + np.asarray(counts)
    nxt[ends - 1] = starts
    return nxt


def _prev_corner(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    total = int(np.sum(counts))
    prv = np.arange(-1, total - 1)
    prv[starts] = np.asarray(starts) + np.asarray(counts) - 1
    return prv
