"""Wavefront OBJ + MTL loader (the seed's "Wavefront Loader").

The seed reads the file twice: once to count v/vt/vn/f lines, once to fill its vectors,
then expands every face corner into an 8-float vertex (x y z, u v, nx ny nz) and hands
that "soup" to the VBO indexer.  This loader produces the same vertices, but:

1. One Python loop over the lines only *tokenizes*: it files each record's tokens into a
   list per record type (v, vt, vn, f) and notes o/g/usemtl changes.
2. Everything else is numpy on whole arrays: number parsing (``np.fromstring``), index
   resolution (negative indices, range checks), triangulation bookkeeping (fans),
   normal generation, and deduplication (:func:`softxenon.indexer.index_vertices`).
   Only concave polygons (rare) are ear-clipped one at a time.

Errors (a bad index, a bad number, an unreadable file) raise
:class:`softxenon.errors.ObjError` with ``path:line: reason``; oddities that still give a
usable mesh (unknown records, short faces, missing materials, non-finite numbers) become
``Mesh.warnings``.  The decisions are listed in docs/loader.md.
"""

from __future__ import annotations

import pathlib
import re
from dataclasses import dataclass, field

import numpy as np

from softxenon import normals as _normals
from softxenon.errors import ObjError
from softxenon.indexer import index_vertices

# --------------------------------------------------------------------------- data types


@dataclass
class Material:
    name: str
    ambient: tuple[float, float, float] = (0.1, 0.1, 0.1)  # Ka
    diffuse: tuple[float, float, float] = (0.7, 0.7, 0.7)  # Kd
    specular: tuple[float, float, float] = (0.5, 0.5, 0.5)  # Ks
    shininess: float = 32.0  # Ns
    texture: pathlib.Path | None = None  # map_Kd, resolved relative to the MTL file


@dataclass
class Part:
    """A contiguous run of triangles sharing one object/group name and one material."""

    name: str  # the latest "o" or "g" name ("" before any)
    material: str | None  # the latest "usemtl" name (None before any)
    first: int  # first index into Mesh.indices (a multiple of 3)
    count: int  # number of indices (a multiple of 3)


@dataclass
class Mesh:
    path: pathlib.Path
    vertices: np.ndarray  # float32 (N, 8): x y z, u v, nx ny nz
    indices: np.ndarray  # uint32 (3T,): triangles, counter-clockwise as in the file
    colors: np.ndarray | None  # float32 (N, 3) if the file had `v x y z r g b`, else None
    parts: list[Part]  # cover `indices` in order, without gaps
    materials: dict[str, Material]
    stats: dict  # what `softxenon info` prints
    warnings: list[str] = field(default_factory=list)
    # (first, count) -> (vertices, indices) of one part with only its own vertices
    # (scene.part_arrays fills it, once per part)
    part_cache: dict = field(default_factory=dict, repr=False, compare=False)


# ------------------------------------------------------------------------ reading text


# Bigger OBJ/MTL files are refused, not read: loading needs about 25 times the file's size
# in memory at its peak (docs/robustness.md), so this limit already means ~6 GB.
MAX_FILE_BYTES = 256 * 2**20


def _read_text(path: pathlib.Path) -> str:
    """The file's text: UTF-8 (BOM optional) or UTF-16 with a BOM.  ObjError otherwise."""
    try:
        size = path.stat().st_size
    except OSError:
        size = 0  # read_bytes below says what is wrong
    if size > MAX_FILE_BYTES:
        raise ObjError(path, None, f"file is too large ({size / 2**20:.0f} MiB; the limit is "
                                   f"{MAX_FILE_BYTES / 2**20:.0f} MiB, softxenon.obj.MAX_FILE_BYTES)")
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ObjError(path, None, "no such file") from None
    except IsADirectoryError:
        raise ObjError(path, None, "is a directory, not a file") from None
    except OSError as exc:
        raise ObjError(path, None, f"cannot read: {exc.strerror or exc}") from None
    return _decode(data, path)


def _is_file(path: pathlib.Path) -> bool:
    """Path.is_file(), but False (not OSError) for a name the system refuses, such as one
    longer than NAME_MAX: MTL and texture names come from the file being read."""
    try:
        return path.is_file()
    except OSError:
        return False


def _decode(data: bytes, path) -> str:
    if data.startswith(b"\xef\xbb\xbf"):
        encoding, body = "utf-8", data[3:]
    elif data.startswith((b"\xff\xfe", b"\xfe\xff")):
        encoding, body = "utf-16", data  # the "utf-16" codec reads and drops the BOM
    else:
        encoding, body = "utf-8", data
    try:
        return body.decode(encoding)
    except UnicodeDecodeError as exc:
        line = body[: exc.start].decode(encoding, errors="replace").count("\n") + 1
        raise ObjError(path, line, f"not {encoding.upper()} text (byte {exc.start})") from None


def _split_lines(text: str) -> tuple[list[str], list[int] | None]:
    """Logical lines and, if they differ from physical ones, each one's first line number.

    CRLF and lone CR count as line ends.  A backslash as the very last character of a line
    joins the next line onto it (with a space in between), also inside a comment; a
    backslash on the last line of the file is dropped.  Returns ``(lines, numbers)`` where
    ``numbers`` is None when line i is physical line i + 1 (the common, fast case).
    """
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    lines = text.split("\n")
    if "\\\n" not in text and not text.endswith("\\"):
        return lines, None
    merged: list[str] = []
    numbers: list[int] = []
    pending: list[str] = []  # pieces of a logical line still being continued
    start = 0
    for number, line in enumerate(lines, 1):
        if not pending:
            start = number
        if line.endswith("\\"):
            pending.append(line[:-1])
            continue
        merged.append(" ".join(pending + [line]) if pending else line)
        numbers.append(start)
        pending = []
    if pending:
        merged.append(" ".join(pending))
        numbers.append(start)
    return merged, numbers


# MSVC's printf spellings of non-finite numbers: 1.#INF, -1.#IND00, 1.#QNAN, ...
_MSVC_NONFINITE = re.compile(r"^([+-]?)\d+(?:\.\d*)?#(INF|IND|QNAN|SNAN|NAN)\d*$", re.I)


def _strip_comment(parts: list[str]) -> list[str]:
    """Cut a trailing comment (a token that starts with '#') and rewrite MSVC-style
    non-finite numbers ('1.#IND') as 'nan' / 'inf' so numpy can read them."""
    for k, token in enumerate(parts):
        if token.startswith("#"):
            parts = parts[:k]
            break
    for k, token in enumerate(parts):
        if "#" in token:
            m = _MSVC_NONFINITE.match(token)
            if m:
                parts[k] = m.group(1) + ("inf" if m.group(2).upper() == "INF" else "nan")
    return parts


# --------------------------------------------------------------------- parsing numbers

_FLOAT = re.compile(r"[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan)$", re.I)
_INT = re.compile(r"[+-]?\d+$")


def _floats(tokens: list[str], record_counts, record_lines, src) -> np.ndarray:
    """Parse number tokens in one go (C speed).  On a malformed token, raise ObjError
    naming the line of the record it came from: the record on line ``record_lines[k]``
    contributed ``record_counts[k]`` tokens."""
    if not tokens:
        return np.zeros(0)
    try:
        values = np.fromstring(" ".join(tokens), dtype=np.float64, sep=" ")
        if values.size == len(tokens):
            return values
    except ValueError:
        pass
    # Slow path, only to find and name the culprit.  (np.fromstring is strict: it
    # rejects "3.1+e2", "1_0", "0x10" and non-ASCII digits, all of which float() takes.)
    bad = next((k for k, t in enumerate(tokens) if not _FLOAT.match(t)), 0)
    record = int(np.searchsorted(np.cumsum(record_counts), bad, side="right"))
    raise ObjError(src.path, src.line_of(record_lines[record]),
                   f"malformed number {tokens[bad]!r}")


# ------------------------------------------------------------------------- the loader


class _Source:
    """The file being read: its path and how to turn a line index into a line number."""

    def __init__(self, path, numbers):
        self.path = path
        self._numbers = numbers

    def line_of(self, index: int) -> int:
        return self._numbers[index] if self._numbers is not None else index + 1


def load_obj(path) -> Mesh:
    """Load a Wavefront OBJ file (and the MTL files it names).  Raises ObjError."""
    path = pathlib.Path(path)
    return parse_obj(_read_text(path), path=path, base_dir=path.parent)


# Non-finite and huge coordinates are loaded and reported (Mesh.warnings); numpy's own
# RuntimeWarnings about them would only reach the user as stray lines on stderr.
@np.errstate(invalid="ignore", over="ignore", divide="ignore")
def parse_obj(text: str, path="<string>", base_dir=None) -> Mesh:
    """Parse OBJ text.  ``path`` names the file in messages; MTL files named by
    ``mtllib`` are looked up in ``base_dir`` (default: the directory of ``path``)."""
    path = pathlib.Path(path)
    base_dir = pathlib.Path(base_dir) if base_dir is not None else path.parent
    if text.startswith("\ufeff"):
        text = text[1:]
    lines, numbers = _split_lines(text)
    src = _Source(path, numbers)
    rec = _tokenize(lines)
    warnings: list[str] = []

    positions, colors = _parse_positions(rec, src)
    texcoords = _parse_texcoords(rec, src)
    file_normals = _parse_normals(rec, src)
    faces = _parse_faces(rec, src, len(positions), len(texcoords), len(file_normals))

    face_normals = _normals.newell_normals(positions[faces["v"]], faces["starts"],
                                           faces["counts"])
    tri_corners, tri_face, concave = _triangulate(positions, faces, face_normals)
    soup, generated = _corner_attributes(positions, texcoords, file_normals, colors,
                                         faces, face_normals, tri_corners)
    unique, indices = index_vertices(soup)
    vertices = np.ascontiguousarray(unique[:, :8])
    vertex_colors = np.ascontiguousarray(unique[:, 8:11]) if colors is not None else None

    materials = _load_materials(rec, src, base_dir, warnings)
    parts = _make_parts(rec, tri_face, len(faces["counts"]))
    _check_materials(rec, src, materials, warnings)

    stats = _stats(rec, src, positions, texcoords, file_normals, colors, faces, tri_face,
                   concave, vertices, generated, materials, parts, warnings)
    return Mesh(path=path, vertices=vertices, indices=indices, colors=vertex_colors,
                parts=parts, materials=materials, stats=stats, warnings=warnings)


class _Records:
    """What the tokenizing loop collected (line numbers are indices into `lines`)."""

    def __init__(self):
        self.v_tokens, self.v_counts, self.v_lines = [], [], []
        self.vt_tokens, self.vt_counts, self.vt_lines = [], [], []
        self.vn_tokens, self.vn_counts, self.vn_lines = [], [], []
        self.f_tokens, self.f_counts, self.f_lines = [], [], []
        self.short_faces = []  # lines of faces with fewer than 3 vertices
        self.lines_l = self.lines_p = 0
        self.unknown: dict[str, list[int]] = {}  # keyword -> [count, first line]
        # (face number from which it holds, object/group name, material, line)
        self.states = [(0, "", None, 0)]
        self.usemtl = []  # (material name, line) of every usemtl record
        self.mtllibs = []  # (rest of the line, line)
        self.objects, self.groups = [], []  # names in order of first appearance


def _tokenize(lines: list[str]) -> _Records:
    """The one loop over lines: split, strip comments, file tokens by record type.
    (The hottest loop of the loader: the list methods are bound to locals for speed.)"""
    r = _Records()
    name, material = "", None
    v_tokens, v_counts, v_lines = r.v_tokens, r.v_counts.append, r.v_lines.append
    vt_tokens, vt_counts, vt_lines = r.vt_tokens, r.vt_counts.append, r.vt_lines.append
    vn_tokens, vn_counts, vn_lines = r.vn_tokens, r.vn_counts.append, r.vn_lines.append
    f_tokens, f_counts, f_lines = r.f_tokens, r.f_counts.append, r.f_lines.append
    for i, line in enumerate(lines):
        parts = line.split()
        if not parts:
            continue
        if "#" in line:
            if parts[0][0] == "#":
                continue
            parts = _strip_comment(parts)
        kw = parts[0]
        n = len(parts) - 1
        if kw == "v":
            v_tokens += parts[1:]
            v_counts(n)
            v_lines(i)
        elif kw == "f":
            if n < 3:
                r.short_faces.append(i)
                continue
            f_tokens += parts[1:]
            f_counts(n)
            f_lines(i)
        elif kw == "vt":
            vt_tokens += parts[1:]
            vt_counts(n)
            vt_lines(i)
        elif kw == "vn":
            vn_tokens += parts[1:]
            vn_counts(n)
            vn_lines(i)
        elif kw in ("o", "g"):
            name = " ".join(parts[1:])
            names = r.objects if kw == "o" else r.groups
            if name not in names:
                names.append(name)
            r.states.append((len(r.f_counts), name, material, i))
        elif kw == "usemtl":
            material = " ".join(parts[1:]) or None
            r.usemtl.append((material, i))
            r.states.append((len(r.f_counts), name, material, i))
        elif kw == "mtllib":
            r.mtllibs.append((line.split(None, 1)[1].strip() if n else "", i))
        elif kw == "s":
            pass  # smoothing groups: normals are per position index here (docs/loader.md)
        elif kw == "l":
            r.lines_l += 1
        elif kw == "p":
            r.lines_p += 1
        else:
            entry = r.unknown.setdefault(kw, [0, i])
            entry[0] += 1
    return r


def _rows(flat: np.ndarray, counts: np.ndarray, columns: int) -> np.ndarray:
    """The first `columns` numbers of each record, as (records, columns); records with
    fewer numbers get zeros in the missing columns."""
    if counts.size and np.all(counts == counts[0]) and counts[0] >= columns:
        return flat.reshape(-1, counts[0])[:, :columns]
    out = np.zeros((counts.size, columns))
    offsets = np.cumsum(counts) - counts
    for c in range(columns):
        has = counts > c
        out[has, c] = flat[offsets[has] + c]
    return out


def _check_counts(counts, lines, allowed, src, message):
    bad = ~np.isin(counts, allowed)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise ObjError(src.path, src.line_of(lines[k]), f"{message} (got {counts[k]})")


def _parse_positions(r: _Records, src):
    counts = np.array(r.v_counts, dtype=np.int64)
    _check_counts(counts, r.v_lines, [3, 4, 6], src,
                  "a vertex needs x y z, x y z w, or x y z r g b")
    flat = _floats(r.v_tokens, counts, r.v_lines, src)
    positions = _rows(flat, counts, 3)
    colors = None
    if np.any(counts == 6):
        # Vertices without a colour (in a file where some have one) are white.
        colors = np.ones((counts.size, 3))
        with_color = counts == 6
        colors[with_color] = _rows(flat, counts, 6)[with_color, 3:6]
    return positions, colors


def _parse_texcoords(r: _Records, src):
    counts = np.array(r.vt_counts, dtype=np.int64)
    _check_counts(counts, r.vt_lines, [1, 2, 3], src, "a texture coordinate needs u [v [w]]")
    flat = _floats(r.vt_tokens, counts, r.vt_lines, src)
    return _rows(flat, counts, 2)  # w ignored; a missing v is 0


def _parse_normals(r: _Records, src):
    counts = np.array(r.vn_counts, dtype=np.int64)
    _check_counts(counts, r.vn_lines, [3], src, "a normal needs x y z")
    flat = _floats(r.vn_tokens, counts, r.vn_lines, src)
    return _rows(flat, counts, 3)


def _parse_faces(r: _Records, src, n_pos, n_tex, n_nrm) -> dict:
    """Resolve every face corner `v`, `v/vt`, `v//vn` or `v/vt/vn` to 0-based indices.

    Returns arrays over corners (``v``, ``vt``, ``vn``: int64, -1 where absent), over
    faces (``counts``, ``starts``, ``lines``), and the corner -> face map ``face``.
    """
    counts = np.array(r.f_counts, dtype=np.int64)
    starts = np.cumsum(counts) - counts
    face_lines = np.array(r.f_lines, dtype=np.int64)
    face_of_corner = np.repeat(np.arange(counts.size), counts)
    out = {"counts": counts, "starts": starts, "lines": face_lines, "face": face_of_corner}
    if counts.size == 0:
        for key in ("v", "vt", "vn"):
            out[key] = np.zeros(0, np.int64)
        return out

    def fail(corner: int, reason: str):
        line = int(face_lines[face_of_corner[corner]])
        raise ObjError(src.path, src.line_of(line), reason)

    fields = _corner_fields(r.f_tokens, fail)

    # How many v / vt / vn records precede each face: what negative indices count back from.
    before = {
        "v": np.searchsorted(np.array(r.v_lines, np.int64), face_lines),
        "vt": np.searchsorted(np.array(r.vt_lines, np.int64), face_lines),
        "vn": np.searchsorted(np.array(r.vn_lines, np.int64), face_lines),
    }
    totals = {"v": n_pos, "vt": n_tex, "vn": n_nrm}
    what = {"v": "vertex", "vt": "texture coordinate", "vn": "normal"}
    plural = {"v": "vertices", "vt": "texture coordinates", "vn": "normals"}
    for key, (raw, absent) in zip(("v", "vt", "vn"), fields):
        if np.any((raw == 0) & ~absent):
            k = int(np.argmax((raw == 0) & ~absent))
            fail(k, f"{what[key]} index 0 in {r.f_tokens[k]!r} (OBJ indices start at 1)")
        # 1-based from the start, or negative: counting back from the latest record.
        base = np.repeat(before[key], counts)
        index = np.where(raw > 0, raw - 1, base + raw)
        bad = ~absent & ((index < 0) | (index >= totals[key]))
        if np.any(bad):
            k = int(np.argmax(bad))
            total = totals[key]
            fail(k, f"{what[key]} index {int(raw[k])} in {r.f_tokens[k]!r} is out of range "
                    f"({total} {what[key] if total == 1 else plural[key]} in the file"
                    + (f", {int(base[k])} before this face)" if raw[k] < 0 else ")"))
        out[key] = np.where(absent, -1, index)
    return out


def _corner_fields(tokens: list[str], fail):
    """Split face corners ("v", "v/vt", "v//vn", "v/vt/vn") into three (int64 values,
    absent mask) pairs for v, vt and vn.  Raises through `fail(corner, reason)`."""
    n = len(tokens)
    joined = " ".join(tokens)
    # Fast path, the usual file: every corner has the same form and no empty field, so
    # the whole text parses as one run of integers, (slashes + 1) per corner.
    slashes = joined.count("/")
    form = slashes // n
    if slashes == form * n and form <= 2 and "//" not in joined and " /" not in joined \
            and "/ " not in joined and not joined.startswith("/") and not joined.endswith("/"):
        chars = np.frombuffer(joined.encode(), np.uint8)
        corner_starts = np.concatenate([[0], np.flatnonzero(chars == ord(" ")) + 1])
        per_corner = np.add.reduceat((chars == ord("/")).astype(np.int64), corner_starts)
        if np.all(per_corner == form):
            try:
                values = np.fromstring(joined.replace("/", " "), dtype=np.int64, sep=" ")
            except ValueError:
                values = None  # a malformed number: the general path below names it
            if values is not None and values.size == n * (form + 1):
                values = values.reshape(n, form + 1)
                present, absent = np.zeros(n, bool), np.ones(n, bool)
                return [(values[:, k], present) if k <= form else (np.zeros(n, np.int64), absent)
                        for k in range(3)]

    # General path: mixed forms and empty fields ("v//vn").
    corners = np.array(tokens)
    too_many = np.strings.count(corners, "/") > 2
    if np.any(too_many):
        k = int(np.argmax(too_many))
        fail(k, f"malformed face vertex {tokens[k]!r} (expected v, v/vt, v//vn or v/vt/vn)")
    f_v, _, rest = np.strings.partition(corners, "/")
    f_vt, _, f_vn = np.strings.partition(rest, "/")
    result = []
    for column in (f_v, f_vt, f_vn):
        absent = column == ""
        if column is f_v and np.any(absent):
            k = int(np.argmax(absent))
            fail(k, f"malformed face vertex {tokens[k]!r} (no vertex index)")
        text = np.where(absent, "1", column).tolist()
        try:
            values = np.fromstring(" ".join(text), dtype=np.int64, sep=" ")
        except ValueError:
            values = np.zeros(0, np.int64)
        if values.size != n:
            bad = next((k for k, t in enumerate(text) if not _INT.match(t)), 0)
            fail(bad, f"malformed index {str(column[bad])!r} in face vertex {tokens[bad]!r}")
        result.append((values, absent))
    return result


# ------------------------------------------------------------------------ triangulation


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
    prv = _normals._prev_corner(starts, counts)
    nxt = _normals._next_corner(starts, counts)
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
    face_unit, _ = _normals.normalize(face_normals)
    corner_face_normal = face_unit[faces["face"]]

    # Smooth normals per position index, over every triangle of the file.
    smooth, smooth_zero = _normals.normalize(
        _normals.smooth_normals(positions, v[tri_corners]))
    normal = smooth[v]
    normal[smooth_zero[v]] = corner_face_normal[smooth_zero[v]]
    has_vn = vn >= 0
    if np.any(has_vn):
        unit, zero = _normals.normalize(file_normals)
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


# ------------------------------------------------------------------ parts and materials


def _make_parts(r: _Records, tri_face: np.ndarray, n_faces: int) -> list[Part]:
    """One Part per run of faces with the same (name, material), empty runs dropped."""
    parts: list[Part] = []
    states = r.states
    for k, (face0, name, material, _) in enumerate(states):
        face1 = states[k + 1][0] if k + 1 < len(states) else n_faces
        t0, t1 = np.searchsorted(tri_face, [face0, face1])
        if t1 == t0:
            continue
        if parts and parts[-1].name == name and parts[-1].material == material:
            parts[-1].count += 3 * int(t1 - t0)
        else:
            parts.append(Part(name=name, material=material, first=3 * int(t0),
                              count=3 * int(t1 - t0)))
    return parts


def _load_materials(r: _Records, src, base_dir, warnings) -> dict[str, Material]:
    materials: dict[str, Material] = {}
    for rest, line in r.mtllibs:
        where = f"{src.path}:{src.line_of(line)}"
        for name in _mtllib_names(rest, base_dir):
            path = base_dir / name
            if _is_file(path):
                materials.update(load_mtl(path, warnings))  # later definitions win
            else:
                warnings.append(f"{where}: material library {name!r} not found in "
                                f"{base_dir}; using default materials")
    return materials


def _mtllib_names(rest: str, base_dir: pathlib.Path) -> list[str]:
    """`mtllib a.mtl b.mtl` names several files, but a name may contain spaces: if the
    whole rest of the line names a file, that is the one; otherwise each word is one."""
    rest = rest.replace("\\", "/")
    if not rest or _is_file(base_dir / rest):
        return [rest] if rest else []
    return rest.split()


def _check_materials(r: _Records, src, materials, warnings):
    """A material used but not defined gets the default values (and one warning)."""
    for name, line in r.usemtl:
        if name is not None and name not in materials:
            warnings.append(f"{src.path}:{src.line_of(line)}: material {name!r} is not "
                            "defined; using the default material")
            materials[name] = Material(name)


# ----------------------------------------------------------------------------- MTL


def load_mtl(path, warnings: list[str] | None = None) -> dict[str, Material]:
    """Read an MTL file: newmtl, Ka, Kd, Ks, Ns and map_Kd (texture paths relative to the
    MTL file).  Other keys are ignored.  Raises ObjError on unreadable files and
    malformed numbers; oddities are appended to `warnings` if given."""
    path = pathlib.Path(path)
    return parse_mtl(_read_text(path), path=path, base_dir=path.parent, warnings=warnings)


_COLOR_KEYS = {"Ka": "ambient", "Kd": "diffuse", "Ks": "specular"}


def parse_mtl(text: str, path="<string>", base_dir=None,
              warnings: list[str] | None = None) -> dict[str, Material]:
    path = pathlib.Path(path)
    base_dir = pathlib.Path(base_dir) if base_dir is not None else path.parent
    warnings = warnings if warnings is not None else []
    if text.startswith("\ufeff"):
        text = text[1:]
    lines, numbers = _split_lines(text)
    src = _Source(path, numbers)
    materials: dict[str, Material] = {}
    current: Material | None = None
    for i, line in enumerate(lines):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        if "#" in line and parts[0] != "map_Kd":  # '#' may be part of a file name
            parts = _strip_comment(parts)
        kw, where = parts[0], (src.path, src.line_of(i))
        if kw == "newmtl":
            name = " ".join(parts[1:])
            current = materials[name] = Material(name)
            continue
        if kw not in _COLOR_KEYS and kw not in ("Ns", "map_Kd"):
            continue  # d, Tr, illum, Ni, map_Bump, ...: not used by the renderer
        if current is None:
            raise ObjError(*where, f"{kw} before any newmtl")
        if kw in _COLOR_KEYS:
            if parts[1:2] in (["spectral"], ["xyz"]):
                warnings.append(f"{where[0]}:{where[1]}: {kw} {parts[1]} is not supported; "
                                "keeping the default")
                continue
            values = [_mtl_float(t, *where) for t in parts[1:]]
            if len(values) == 1:
                values *= 3  # "Kd 0.5" is grey
            if len(values) != 3:
                raise ObjError(*where, f"{kw} needs r g b (got {len(values)} numbers)")
            setattr(current, _COLOR_KEYS[kw], tuple(values))
        elif kw == "Ns":
            if len(parts) != 2:
                raise ObjError(*where, "Ns needs one number")
            current.shininess = _mtl_float(parts[1], *where)
        else:  # map_Kd
            current.texture = _texture_path(line, base_dir, where, warnings)
    return materials


def _mtl_float(token: str, path, line) -> float:
    if not _FLOAT.match(token):
        raise ObjError(path, line, f"malformed number {token!r}")
    return float(token)


# map_Kd options and how many arguments each takes (-o/-s/-t take 1 to 3 numbers).
_MAP_OPTIONS = {"-blendu": 1, "-blendv": 1, "-boost": 1, "-mm": 2, "-o": 3, "-s": 3,
                "-t": 3, "-texres": 1, "-clamp": 1, "-bm": 1, "-imfchan": 1, "-type": 1,
                "-cc": 1}


def _texture_path(line: str, base_dir, where, warnings) -> pathlib.Path | None:
    """The file name of a `map_Kd [options] file name.png` line, options skipped, spaces
    and backslashes in the name accepted, resolved relative to the MTL's directory."""
    tokens = list(re.finditer(r"\S+", line))[1:]
    k = 0
    while k < len(tokens) and tokens[k].group() in _MAP_OPTIONS:
        n_args = _MAP_OPTIONS[tokens[k].group()]
        k += 1
        if n_args == 3:  # up to three numbers
            taken = 0
            while taken < 3 and k < len(tokens) - 1 and _FLOAT.match(tokens[k].group()):
                k += 1
                taken += 1
        else:
            k += n_args
    if k >= len(tokens):
        warnings.append(f"{where[0]}:{where[1]}: map_Kd without a file name")
        return None
    name = line[tokens[k].start():].strip().replace("\\", "/")
    texture = pathlib.Path(base_dir) / name
    if not _is_file(texture):
        warnings.append(f"{where[0]}:{where[1]}: texture {name!r} not found "
                        f"(looked for {texture})")
    return texture


# --------------------------------------------------------------------------- statistics


def _stats(r, src, positions, texcoords, file_normals, colors, faces, tri_face, concave,
           vertices, generated, materials, parts, warnings) -> dict:
    counts = faces["counts"]
    arity, how_many = np.unique(counts, return_counts=True)
    nonfinite = {
        "positions": int(np.count_nonzero(~np.isfinite(positions))),
        "texcoords": int(np.count_nonzero(~np.isfinite(texcoords))),
        "normals": int(np.count_nonzero(~np.isfinite(file_normals))),
    }
    for kind, array, lines in (("positions", positions, r.v_lines),
                               ("texcoords", texcoords, r.vt_lines),
                               ("normals", file_normals, r.vn_lines)):
        if nonfinite[kind]:
            row = int(np.argmax(~np.all(np.isfinite(array), axis=1)))
            warnings.append(f"{src.path}:{src.line_of(lines[row])}: {nonfinite[kind]} "
                            f"non-finite value(s) in {kind} (first here)")
    if r.short_faces:
        warnings.append(f"{src.path}:{src.line_of(r.short_faces[0])}: skipped "
                        f"{len(r.short_faces)} face(s) with fewer than 3 vertices")
    for kw, (n, line) in r.unknown.items():
        warnings.append(f"{src.path}:{src.line_of(line)}: skipped {n} unknown "
                        f"'{kw}' record(s)")
    if counts.size == 0:
        warnings.append(f"{src.path}: no faces")
    return {
        "positions": len(positions),
        "texcoords": len(texcoords),
        "normals": len(file_normals),
        "colors": int(np.count_nonzero(np.array(r.v_counts) == 6)) if colors is not None else 0,
        "faces": int(counts.size),
        "faces_by_arity": {int(a): int(n) for a, n in zip(arity, how_many)},
        "concave_faces": concave,
        "triangles": int(tri_face.size),
        "skipped_faces": len(r.short_faces),
        "lines": r.lines_l,
        "points": r.lines_p,
        "unknown_records": sum(n for n, _ in r.unknown.values()),
        "unknown_keywords": {kw: n for kw, (n, _) in r.unknown.items()},
        "unique_vertices": len(vertices),
        "generated_normals": generated,
        "objects": len(r.objects),
        "groups": len(r.groups),
        "parts": len(parts),
        "usemtl": len(r.usemtl),
        "materials": len(materials),
        "textures": {name: (str(m.texture) if m.texture else None)
                     for name, m in materials.items()},
        "nonfinite": nonfinite,
        "nonfinite_values": sum(nonfinite.values()),
    }
