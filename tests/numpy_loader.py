"""The loader's numpy back-end as it was before it was compiled (commit ad2d648): Newell
normals, the convexity test, ear clipping, per-corner attributes and ``np.unique``
indexing.  The oracle the compiled back-end (softxenon/triangulate.py, normals.py,
corners.py, indexer.py) is compared with, bit for bit."""

from __future__ import annotations

import numpy as np


def mesh_arrays(positions, texcoords, file_normals, colors, faces):
    """(vertices float32 (N, 8), indices uint32, colours or None, triangles' faces,
    concave faces, generated normals) as the old parse_obj computed them from the parsed
    records (``faces``: the dict of the old _parse_faces: v, vt, vn, counts, starts, face)."""
    face_normals = newell_normals(positions[faces["v"]], faces["starts"], faces["counts"])
    tri_corners, tri_face, concave = _triangulate(positions, faces, face_normals)
    soup, generated = _corner_attributes(positions, texcoords, file_normals, colors,
                                         faces, face_normals, tri_corners)
    unique, indices = index_vertices(soup)
    vertices = np.ascontiguousarray(unique[:, :8])
    vertex_colors = np.ascontiguousarray(unique[:, 8:11]) if colors is not None else None
    return vertices, indices, vertex_colors, tri_face, concave, generated


def index_vertices(soup: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rows of the float32 soup (M, K >= 1) deduplicated by their bits, in order of
    first occurrence, with np.unique: (unique, uint32 indices)."""
    soup = np.ascontiguousarray(soup, dtype=np.float32)
    m, k = soup.shape
    if m == 0:
        return soup.copy(), np.zeros(0, np.uint32)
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


def _triangulate(positions: np.ndarray, faces: dict, normal: np.ndarray):
    """Triangles as corner numbers (T, 3), the face each came from (T,), and how many
    faces were concave.  Convex polygons are fanned from their first corner; concave ones
    are ear-clipped in the plane of their Newell normal (`normal`, per face).  Both keep
    the winding."""
    counts, starts = faces["counts"], faces["starts"]
    if counts.size == 0:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64), 0
    points = positions[faces["v"]]
    concave = np.zeros(counts.size, bool)
    polygons = np.flatnonzero(counts > 3)  # triangles are never concave
    if polygons.size:
        p_counts = counts[polygons]
        p_starts = np.cumsum(p_counts) - p_counts
        p_corners = np.repeat(starts[polygons] - p_starts, p_counts) + np.arange(p_counts.sum())
        concave[polygons] = _concave_faces(points[p_corners], p_starts, p_counts,
                                           normal[polygons])

    # Fan: face with n corners -> triangles (0, j, j+1) for j = 1 .. n-2.
    fan_faces = np.flatnonzero(~concave)
    n_tri = counts[fan_faces] - 2
    tri_face = np.repeat(fan_faces, n_tri)
    j = np.arange(n_tri.sum()) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri) + 1
    first = starts[tri_face]
    tri = np.stack([first, first + j, first + j + 1], axis=1)

    ear_faces = np.flatnonzero(concave)
    if ear_faces.size:
        ear_tris, ear_of = [], []
        for f in ear_faces:
            s, n = int(starts[f]), int(counts[f])
            local = _ear_clip(points[s : s + n], normal[f])
            ear_tris.append(np.asarray(local, np.int64) + s)
            ear_of.append(np.full(len(local), f))
        tri = np.concatenate([tri] + ear_tris)
        tri_face = np.concatenate([tri_face] + ear_of)
        order = np.argsort(tri_face, kind="stable")  # back in file order
        tri, tri_face = tri[order], tri_face[order]
    return tri, tri_face, int(ear_faces.size)


def _concave_faces(points, starts, counts, normal) -> np.ndarray:
    """True for polygons (4+ corners) with a corner that turns against the normal."""
    prv = _prev_corner(starts, counts)
    nxt = _next_corner(starts, counts)
    e_in = points - points[prv]
    e_out = points[nxt] - points
    face_normal = np.repeat(normal, counts, axis=0)
    turn = np.einsum("ij,ij->i", np.cross(e_in, e_out), face_normal)
    scale = (np.linalg.norm(e_in, axis=1) * np.linalg.norm(e_out, axis=1)
             * np.linalg.norm(face_normal, axis=1))
    # Relative tolerance: collinear corners (turn ~ 0) are not a notch.
    reflex = turn < -1e-9 * scale
    return np.logical_or.reduceat(reflex, starts)


def _ear_clip(points3d: np.ndarray, normal: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear-clip one simple polygon, given in counter-clockwise order around `normal`.
    Returns triangles of local corner numbers, counter-clockwise too."""
    # A 2-D basis (u, w) of the polygon's plane with u x w = normal, so that
    # counter-clockwise around the normal stays counter-clockwise in 2-D.
    nz = normal / np.linalg.norm(normal)
    helper = np.array([1.0, 0, 0]) if abs(nz[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(helper, nz)
    u /= np.linalg.norm(u)
    w = np.cross(nz, u)
    pts = np.stack([points3d @ u, points3d @ w], axis=1)

    def cross(a, b, c):
        return (pts[b, 0] - pts[a, 0]) * (pts[c, 1] - pts[a, 1]) - (
            pts[b, 1] - pts[a, 1]) * (pts[c, 0] - pts[a, 0])

    remaining = list(range(len(pts)))
    triangles = []
    while len(remaining) > 3:
        m = len(remaining)
        for k in range(m):
            a, b, c = remaining[k - 1], remaining[k], remaining[(k + 1) % m]
            if cross(a, b, c) <= 0:
                continue  # reflex or degenerate corner: not an ear
            others = [q for q in remaining if q not in (a, b, c)
                      and not any(np.array_equal(pts[q], pts[x]) for x in (a, b, c))]
            if any(cross(a, b, q) >= 0 and cross(b, c, q) >= 0 and cross(c, a, q) >= 0
                   for q in others):
                continue  # another corner lies inside: cutting here would cover it
            triangles.append((a, b, c))
            del remaining[k]
            break
        else:
            # No ear left (self-intersecting or degenerate polygon): fan what remains.
            triangles += [(remaining[0], remaining[j], remaining[j + 1])
                          for j in range(1, len(remaining) - 1)]
            return triangles
    triangles.append(tuple(remaining))
    return triangles


# ----------------------------------------------------------------- per-corner vertices


def _corner_attributes(positions, texcoords, file_normals, colors, faces, face_normals,
                       tri_corners):
    """The vertex soup: one float32 row per triangle corner, x y z u v nx ny nz (+ r g b
    when the file has vertex colours, so that colours take part in deduplication).
    Also returns how many corners got a generated (smooth) normal."""
    v, vt, vn = faces["v"], faces["vt"], faces["vn"]
    corner = tri_corners.ravel()

    # Face normals: the fallback for zero normals.
    face_unit, _ = normalize(face_normals)
    corner_face_normal = face_unit[faces["face"]]

    # Smooth normals per position index, over every triangle of the file.
    smooth, smooth_zero = normalize(
        smooth_normals(positions, v[tri_corners]))
    normal = smooth[v]
    normal[smooth_zero[v]] = corner_face_normal[smooth_zero[v]]
    has_vn = vn >= 0
    if np.any(has_vn):
        unit, zero = normalize(file_normals)
        given = unit[vn[has_vn]]
        given_zero = zero[vn[has_vn]]
        given[given_zero] = corner_face_normal[has_vn][given_zero]
        normal[has_vn] = given

    uv = np.zeros((len(v), 2))
    has_vt = vt >= 0
    uv[has_vt] = texcoords[vt[has_vt]]

    columns = [positions[v], uv, normal]
    if colors is not None:
        columns.append(colors[v])
    soup = np.concatenate(columns, axis=1)[corner].astype(np.float32)
    generated = int(np.count_nonzero(~has_vn[corner]))
    return soup, generated


