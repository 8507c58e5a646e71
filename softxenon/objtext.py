"""OBJ text to records: the loader's Python path, and the records both paths produce.

The compiled scanner (softxenon/objscan.py) reads the common files; this path reads
every file, and is the one that names the line of an error.  One Python loop over the
lines *tokenizes*: it files each record's tokens into a list per record type (v, vt, vn,
f) and notes o/g/usemtl changes; numpy then parses each list in one go
(``np.fromstring``) and resolves the face indices.  Either path ends in a
:class:`Records` (what the lines said besides the geometry) and a :class:`Geometry`
(the v / vt / vn / f records as arrays), which softxenon/obj.py turns into a mesh.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from softxenon.errors import ObjError

# ------------------------------------------------------------------------------ lines


def split_lines(text: str) -> tuple[list[str], list[int] | None]:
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


def strip_comment(parts: list[str]) -> list[str]:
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


def line_tokens(line: str) -> list[str]:
    """The tokens of one line with its comment cut; [] for a blank or comment line."""
    parts = line.split()
    if parts and "#" in line:
        if parts[0][0] == "#":
            return []
        parts = strip_comment(parts)
    return parts


class Source:
    """The file being read: its path and how to turn a line index into a line number."""

    def __init__(self, path, numbers):
        self.path = path
        self._numbers = numbers

    def line_of(self, index: int) -> int:
        return self._numbers[index] if self._numbers is not None else index + 1


# ---------------------------------------------------------------------------- records

RECORDS = ("v", "vt", "vn", "f")  # the geometry; every other keyword is in Records


class Records:
    """What the lines said besides the geometry (line numbers are indices into the lines),
    and, on the Python path, the geometry records' tokens."""

    def __init__(self):
        self.v_tokens, self.v_counts, self.v_lines = [], [], []
        self.vt_tokens, self.vt_counts, self.vt_lines = [], [], []
        self.vn_tokens, self.vn_counts, self.vn_lines = [], [], []
        self.f_tokens, self.f_counts, self.f_lines = [], [], []
        self.short_faces = 0  # faces with fewer than 3 vertices, and the first one's line
        self.first_short_face = 0
        self.lines_l = self.lines_p = 0
        self.unknown: dict[str, list[int]] = {}  # keyword -> [count, first line]
        # (face number from which it holds, object/group name, material, line)
        self.states = [(0, "", None, 0)]
        self.usemtl = []  # (material name, line) of every usemtl record
        self.mtllibs = []  # (rest of the line, line)
        self.objects, self.groups = [], []  # names in order of first appearance
        self.name, self.material = "", None  # the current ones

    def short_face(self, i: int):
        if not self.short_faces:
            self.first_short_face = i
        self.short_faces += 1

    def other(self, parts: list[str], line: str, i: int, faces: int):
        """File a record that is not v, vt, vn or f: ``parts`` its tokens, ``line`` its
        text, ``i`` its line index, ``faces`` the number of faces before it."""
        kw, n = parts[0], len(parts) - 1
        if kw in ("o", "g"):
            self.name = " ".join(parts[1:])
            names = self.objects if kw == "o" else self.groups
            if self.name not in names:
                names.append(self.name)
            self.states.append((faces, self.name, self.material, i))
        elif kw == "usemtl":
            self.material = " ".join(parts[1:]) or None
            self.usemtl.append((self.material, i))
            self.states.append((faces, self.name, self.material, i))
        elif kw == "mtllib":
            self.mtllibs.append((line.split(None, 1)[1].strip() if n else "", i))
        elif kw == "s":
            pass  # smoothing groups: normals are per position index here (docs/loader.md)
        elif kw == "l":
            self.lines_l += 1
        elif kw == "p":
            self.lines_p += 1
        else:
            entry = self.unknown.setdefault(kw, [0, i])
            entry[0] += 1


@dataclass
class Geometry:
    """The v / vt / vn / f records as arrays, as both paths produce them."""

    positions: np.ndarray  # float64 (P, 3)
    colors: np.ndarray | None  # float64 (P, 3) (white where a v has none), None: no colours
    colored: int  # how many v records have a colour
    texcoords: np.ndarray  # float64 (T, 2): u v (a missing v is 0, w is dropped)
    normals: np.ndarray  # float64 (N, 3), as in the file
    record_lines: dict  # "v" / "vt" / "vn" -> line index of each record
    face_counts: np.ndarray  # int32 (F,): corners of each face, >= 3
    face_lines: np.ndarray  # int32 (F,): line index of each face
    corner_v: np.ndarray  # int32 (C,): 0-based index of each face corner's position
    corner_vt: np.ndarray  # int32 (C,): ... texture coordinate, -1 where absent
    corner_vn: np.ndarray  # int32 (C,): ... normal, -1 where absent


def read_records(lines: list[str], src) -> tuple[Records, Geometry]:
    """The Python path: tokenize, then parse numbers and faces with numpy.  Raises
    ObjError naming the line of the first problem."""
    r = tokenize(lines)
    positions, colors = _parse_positions(r, src)
    texcoords = _parse_texcoords(r, src)
    normals = _parse_normals(r, src)
    faces = _parse_faces(r, src, len(positions), len(texcoords), len(normals))
    colored = int(np.count_nonzero(np.array(r.v_counts) == 6)) if colors is not None else 0
    as_int32 = lambda a: np.ascontiguousarray(a, np.int32)  # noqa: E731
    geometry = Geometry(
        positions=np.ascontiguousarray(positions), colors=colors, colored=colored,
        texcoords=np.ascontiguousarray(texcoords), normals=np.ascontiguousarray(normals),
        record_lines={"v": r.v_lines, "vt": r.vt_lines, "vn": r.vn_lines},
        face_counts=as_int32(faces["counts"]), face_lines=as_int32(faces["lines"]),
        corner_v=as_int32(faces["v"]), corner_vt=as_int32(faces["vt"]),
        corner_vn=as_int32(faces["vn"]))
    return r, geometry


def tokenize(lines: list[str]) -> Records:
    """The one loop over lines: split, strip comments, file tokens by record type.
    (The hottest loop of this path: the list methods are bound to locals for speed.)"""
    r = Records()
    v_tokens, v_counts, v_lines = r.v_tokens, r.v_counts.append, r.v_lines.append
    vt_tokens, vt_counts, vt_lines = r.vt_tokens, r.vt_counts.append, r.vt_lines.append
    vn_tokens, vn_counts, vn_lines = r.vn_tokens, r.vn_counts.append, r.vn_lines.append
    f_tokens, f_counts, f_lines = r.f_tokens, r.f_counts.append, r.f_lines.append
    for i, line in enumerate(lines):
        parts = line_tokens(line)
        if not parts:
            continue
        kw = parts[0]
        n = len(parts) - 1
        if kw == "v":
            v_tokens += parts[1:]
            v_counts(n)
            v_lines(i)
        elif kw == "f":
            if n < 3:
                r.short_face(i)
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
        else:
            r.other(parts, line, i, len(r.f_counts))
    return r


# ---------------------------------------------------------------------- numbers, faces

FLOAT = re.compile(r"[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan)$", re.I)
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
    bad = next((k for k, t in enumerate(tokens) if not FLOAT.match(t)), 0)
    record = int(np.searchsorted(np.cumsum(record_counts), bad, side="right"))
    raise ObjError(src.path, src.line_of(record_lines[record]),
                   f"malformed number {tokens[bad]!r}")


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


def _parse_positions(r: Records, src):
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


def _parse_texcoords(r: Records, src):
    counts = np.array(r.vt_counts, dtype=np.int64)
    _check_counts(counts, r.vt_lines, [1, 2, 3], src, "a texture coordinate needs u [v [w]]")
    flat = _floats(r.vt_tokens, counts, r.vt_lines, src)
    return _rows(flat, counts, 2)  # w ignored; a missing v is 0


def _parse_normals(r: Records, src):
    counts = np.array(r.vn_counts, dtype=np.int64)
    _check_counts(counts, r.vn_lines, [3], src, "a normal needs x y z")
    flat = _floats(r.vn_tokens, counts, r.vn_lines, src)
    return _rows(flat, counts, 3)


def _parse_faces(r: Records, src, n_pos, n_tex, n_nrm) -> dict:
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
