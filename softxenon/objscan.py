"""The compiled OBJ scanner: a file's bytes to arrays of v / vt / vn / f records.

It reads the common forms the way the Python tokenizer in softxenon/objtext.py does
(lines end at LF, CRLF or CR; fields are split at ASCII whitespace; a token starting
with '#' ends the record) and resolves face indices (negative ones count back from the
records before the face; positive ones are checked against the totals at the end).  One
pass over the bytes: :func:`_fill` writes records until an array is full, then
:func:`scan` (Python) grows that array and lets it go on from the line it stopped at
(growing arrays inside the compiled loop itself made it twice as slow).  A large file
is scanned as two halves at once, on two threads, and the halves' records are joined
(:func:`scan`).

It does not guess: anything it does not handle exactly as the Python path would -- a
continuation backslash, a '#' inside a token, a byte outside ASCII in a record, a token
that is not a plain number or index, or any error at all -- makes :func:`scan` return
None, and the loader parses the file with the Python path, which also writes the error
message.  Lines other than v, vt, vn, f, s, l and p (o, g, usemtl, mtllib, unknown
keywords, anything outside ASCII) are handed back to Python as spans of bytes.

Numbers outside the exact fast path of softxenon/strtod.py (``nan``, 17 digits, ...)
are copied, space-separated, into a text buffer with where each belongs; the loader
parses that buffer with ``np.fromstring``, the parser the Python path uses.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from softxenon.raster.jit import JIT_ENABLED, njit
from softxenon.strtod import BAD, SLOW, parse_decimal

OK, FALLBACK = 0, 1
# why _fill stopped before the end: which arrays need more room, or a pause to report
_FULL_V, _FULL_VT, _FULL_VN, _FULL_FACES, _FULL_CORNERS, _FULL_OTHER, _FULL_SLOW, _COLORS, \
    _PAUSE = range(2, 11)
_PAUSE_EVERY = 16 * 2**20  # bytes between two reports of progress
# the scan's position, kept in an int64 array between _fill calls
_START, _LINE, _IV, _IVT, _IVN, _IFACE, _ICORNER, _IOTHER, _USED, _NSLOW = range(10)

# what a line is, from its first token
_BLANK, _COMMENT, _V, _VT, _VN, _F, _S, _L, _P, _OTHER = range(10)

# where a number parsed later goes: TARGET_SHIFT * kind + index into that array's .ravel()
# (-1: nowhere, a w the loader drops)
POSITIONS, COLORS, TEXCOORDS, NORMALS = range(4)
TARGET_SHIFT = 1 << 40

_MAX_NUMBERS = 7  # one more than a record may have: the seventh is an error
_MAX_INDEX = 2**31 - 1  # indices are kept as int32 (a 256 MiB file has far fewer records)
_UNKNOWN_BEFORE = 2**40  # records "before" a file's tail: no negative index reaches one


if JIT_ENABLED:
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def _bytes_of(typingctx, array):
        """A pointer to the bytes of a uint8 array (numba indexes it as it does the array,
        unchecked: every read is guarded by the bytes' count)."""
        if not (isinstance(array, types.Array) and array.dtype == types.uint8):
            return None

        def codegen(context, builder, signature, args):
            return context.make_array(signature.args[0])(context, builder, args[0]).data
        return types.CPointer(types.uint8)(array), codegen
else:  # plain Python indexes the array itself
    def _bytes_of(array):
        return array


@njit(cache=True, forceinline=True)
def _is_blank(c):
    """ASCII whitespace for str.split(), less the line ends."""
    return c == 32 or c == 9 or c == 11 or c == 12 or 28 <= c <= 31


# The helpers below read the file through a pointer to its bytes (``data``, ``n`` of
# them: see _bytes_of), not through the array: numba counts the references to an array
# passed to a function (two atomic operations a call), which dominated the scan.
# The small loops (line end, blanks, token end) are inlined by numba itself
# (inline='always'): inlined by LLVM (forceinline), as the other helpers are, they ran
# at half the speed.
@njit(cache=True, inline='always')
def _line_end(data, n, i):
    while i < n and data[i] != 10 and data[i] != 13:
        i += 1
    return i


@njit(cache=True, forceinline=True)
def _next_line(data, n, end):
    """The start of the line after the one that ends at ``end`` (CRLF is one line end)."""
    crlf = end + 1 < n and data[end] == 13 and data[end + 1] == 10
    return end + 2 if crlf else end + 1


@njit(cache=True, inline='always')
def _skip_blanks(data, n, i):
    while i < n and _is_blank(data[i]):
        i += 1
    return i


@njit(cache=True, forceinline=True)
def _ends_token(c):
    return _is_blank(c) or c == 10 or c == 13


@njit(cache=True, inline='always')
def _token_end(data, n, i):
    while i < n and not _ends_token(data[i]):
        i += 1
    return i


@njit(cache=True, forceinline=True)
def _in_record(data, n, i):
    """Whether a record's tokens go on at i: not at the line's end or at a comment."""
    return i < n and data[i] != 10 and data[i] != 13 and data[i] != 35


@njit(cache=True, forceinline=True)
def _keyword(a, b, length):
    """What a line is whose first token has ``length`` bytes, the first two ``a`` and
    ``b`` (a token with bytes outside ASCII is _OTHER too: Python splits at non-ASCII
    spaces, so it decides what the line is)."""
    kind = _OTHER
    if a == 35:  # '#'
        kind = _COMMENT
    elif length == 1:
        if a == 118:
            kind = _V
        elif a == 102:
            kind = _F
        elif a == 115:
            kind = _S
        elif a == 108:
            kind = _L
        elif a == 112:
            kind = _P
    elif length == 2 and a == 118:
        if b == 116:
            kind = _VT
        elif b == 110:
            kind = _VN
    return kind


@njit(cache=True)
def _count_tokens(data, n, i):
    """Tokens from i to the end of the line or the first token starting with '#'."""
    count = 0
    i = _skip_blanks(data, n, i)
    while _in_record(data, n, i):
        count += 1
        i = _skip_blanks(data, n, _token_end(data, n, i))
    return count


@njit(cache=True, forceinline=True)
def _numbers(data, n, i, values, spans):
    """The number tokens of a v / vt / vn record, from i to the line end or a comment,
    into ``values``.  Returns (count, slow, ok, where it stopped): bit k of ``slow`` marks
    a token for the exact parser (its value is 0 here, its bytes are spans[k]); ok is
    False for a token that is not a number, or one more than ``values`` holds."""
    count = 0
    slow = 0
    i = _skip_blanks(data, n, i)
    while _in_record(data, n, i):
        if count == values.size:
            return count, slow, False, i
        value, how, j = parse_decimal(data, i, n)
        if how == BAD or (j < n and not _ends_token(data[j])):
            return count, slow, False, i  # not a number, or more after it in the token
        if how == SLOW:
            slow |= 1 << count
            spans[count, 0], spans[count, 1] = i, j
        values[count] = value
        count += 1
        i = _skip_blanks(data, n, j)
    return count, slow, True, i


@njit(cache=True)
def _target(kind, count, token, record):
    """Where token ``token`` of a record of ``count`` numbers goes (see TARGET_SHIFT)."""
    if kind == _V:
        if token < 3:
            return TARGET_SHIFT * POSITIONS + 3 * record + token
        if count == 6:
            return TARGET_SHIFT * COLORS + 3 * record + token - 3
        return -1  # w
    if kind == _VT:
        return TARGET_SHIFT * TEXCOORDS + 2 * record + token if token < 2 else -1
    return TARGET_SHIFT * NORMALS + 3 * record + token


@njit(cache=True)
def _keep_slow(data, spans, slow, count, kind, record, text, targets, at):
    """Copy a record's slow numbers into ``text`` (space-separated) and their targets
    into ``targets``; False (nothing copied) if either lacks the room."""
    size = 0
    for token in range(count):
        if slow & (1 << token):
            size += spans[token, 1] - spans[token, 0] + 1
    if at[_USED] + size > text.size or at[_NSLOW] + count > targets.size:
        return False
    for token in range(count):
        if slow & (1 << token):
            for k in range(spans[token, 0], spans[token, 1]):  # a loop: quicker to compile
                text[at[_USED]] = data[k]
                at[_USED] += 1
            text[at[_USED]] = 32
            at[_USED] += 1
            targets[at[_NSLOW]] = _target(kind, count, token, record)
            at[_NSLOW] += 1
    return True


@njit(cache=True, forceinline=True)
def _corner(data, n, k, before_v, before_vt, before_vn):
    """The face corner token at k: ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn`` (the vt and
    vn fields may be empty).  Returns its 0-based (v, vt, vn), -1 where absent, and where
    the token ends; v = -2 for anything else (no v, a third slash, a field that is not
    an index of at most 18 digits, index 0, a negative index before the first record).
    Positive indices may point past the records read so far: the caller checks them."""
    out_v = out_vt = out_vn = -1
    for field in range(3):
        negative = False
        if k < n and (data[k] == 43 or data[k] == 45):  # + -
            negative = data[k] == 45
            k += 1
            if k == n or not 48 <= data[k] <= 57:
                return -2, -1, -1, k
        raw = 0
        digits = 0
        while k < n and 48 <= data[k] <= 57:
            if digits == 18:
                return -2, -1, -1, k
            raw = raw * 10 + (int(data[k]) - 48)
            digits += 1
            k += 1
        if digits:
            if raw == 0:
                return -2, -1, -1, k
            before = before_v if field == 0 else before_vt if field == 1 else before_vn
            index = before - raw if negative else raw - 1
            if index < 0 or index >= _MAX_INDEX:
                return -2, -1, -1, k
            if field == 0:
                out_v = index
            elif field == 1:
                out_vt = index
            else:
                out_vn = index
        elif field == 0:
            return -2, -1, -1, k  # no vertex index
        if k == n or _ends_token(data[k]):
            return out_v, out_vt, out_vn, k
        if data[k] != 47 or field == 2:  # not '/', or a third one
            return -2, -1, -1, k
        k += 1
    return -2, -1, -1, k


@njit(cache=True, nogil=True)
def _fill(buffer, at, positions, colors, v_lines, texcoords, vt_lines, normals, vn_lines,
          face_counts, face_lines, corner_v, corner_vt, corner_vn, other, text, targets,
          counters, values, spans, pause_at, tail):
    """Read records from the line at ``at`` on, into the arrays (2-D ones flat).  Returns
    OK at the end of the file, FALLBACK where the Python path must take over, which array
    is full, or _PAUSE at the first line from byte ``pause_at`` on (``at`` then holds the
    start of the line to go on from).  ``counters``: short faces, the first one's line,
    l, p, v with colours.  ``tail``: ``buffer`` is the end of a file whose records before
    it are not known here, so a negative index (which counts back) is a FALLBACK."""
    unknown = _UNKNOWN_BEFORE if tail else 0  # a negative index then resolves below 0
    data, n = _bytes_of(buffer), buffer.size
    start, line = at[_START], at[_LINE]
    iv, ivt, ivn, iface, icorner, iother = (at[_IV], at[_IVT], at[_IVN], at[_IFACE],
                                            at[_ICORNER], at[_IOTHER])
    status = OK
    while True:
        if start >= pause_at:
            status = _PAUSE
            break
        i = _skip_blanks(data, n, start)
        j = _token_end(data, n, i)
        kind = _keyword(data[i], data[i + 1] if j - i > 1 else 0, j - i) if j > i else _BLANK
        if kind == _V or kind == _VT or kind == _VN:
            count, slow, ok, i = _numbers(data, n, j, values, spans)
            if kind == _V:
                if not ok or not (count == 3 or count == 4 or count == 6):
                    status = FALLBACK
                elif iv == v_lines.size:
                    status = _FULL_V
                elif count == 6 and colors.size == 0:
                    status = _COLORS
                else:
                    for c in range(3):
                        positions[3 * iv + c] = values[c]
                        if colors.size:
                            colors[3 * iv + c] = values[3 + c] if count == 6 else 1.0
                    v_lines[iv] = line
            elif kind == _VT:
                if not ok or count < 1 or count > 3:
                    status = FALLBACK
                elif ivt == vt_lines.size:
                    status = _FULL_VT
                else:
                    texcoords[2 * ivt] = values[0]
                    texcoords[2 * ivt + 1] = values[1] if count > 1 else 0.0
                    vt_lines[ivt] = line
            else:
                if not ok or count != 3:
                    status = FALLBACK
                elif ivn == vn_lines.size:
                    status = _FULL_VN
                else:
                    for c in range(3):
                        normals[3 * ivn + c] = values[c]
                    vn_lines[ivn] = line
            if status == OK and slow:
                record = iv if kind == _V else ivt if kind == _VT else ivn
                if not _keep_slow(data, spans, slow, count, kind, record, text, targets, at):
                    status = _FULL_SLOW
            if status != OK:
                break
            if kind == _V:
                iv += 1
                if count == 6:
                    counters[4] += 1
            elif kind == _VT:
                ivt += 1
            else:
                ivn += 1
        elif kind == _F:
            count = 0
            i = _skip_blanks(data, n, j)
            while _in_record(data, n, i):
                v, vt, vn, i = _corner(data, n, i, iv - unknown, ivt - unknown, ivn - unknown)
                if v < 0:
                    count = -1
                    break
                if icorner + count == corner_v.size:
                    status = _FULL_CORNERS
                    break
                corner_v[icorner + count] = v
                corner_vt[icorner + count] = vt
                corner_vn[icorner + count] = vn
                count += 1
                i = _skip_blanks(data, n, i)
            if status != OK:
                break
            if count < 0 and _count_tokens(data, n, j) >= 3:
                status = FALLBACK  # a bad corner (a short face's are not read)
                break
            if count < 3:
                if counters[0] == 0:
                    counters[1] = line
                counters[0] += 1
            elif iface == face_counts.size:
                status = _FULL_FACES
                break
            else:
                face_counts[iface] = count
                face_lines[iface] = line
                iface += 1
                icorner += count
        elif kind == _L:
            counters[2] += 1
        elif kind == _P:
            counters[3] += 1
        end = _line_end(data, n, i)
        if end > start and data[end - 1] == 92:  # a backslash continues the line
            status = FALLBACK
            break
        if kind == _OTHER:
            if 4 * iother == other.size:
                status = _FULL_OTHER
                break
            other[4 * iother], other[4 * iother + 1] = line, start
            other[4 * iother + 2], other[4 * iother + 3] = end, iface
            iother += 1
        if end >= n:
            break
        start = _next_line(data, n, end)
        line += 1
    at[_START], at[_LINE] = start, line
    at[_IV], at[_IVT], at[_IVN], at[_IFACE], at[_ICORNER], at[_IOTHER] = (
        iv, ivt, ivn, iface, icorner, iother)
    return status


# the arrays _fill writes, each with the records it holds per entry (flat 2-D ones), by
# the status that says they are full
_ARRAYS = {"positions": np.float64, "colors": np.float64, "v_lines": np.int32,
           "texcoords": np.float64, "vt_lines": np.int32, "normals": np.float64,
           "vn_lines": np.int32, "face_counts": np.int32, "face_lines": np.int32,
           "corner_v": np.int32, "corner_vt": np.int32, "corner_vn": np.int32,
           "other": np.int64, "text": np.uint8, "targets": np.int64}
_FULL = {_FULL_V: ("positions", "v_lines", "colors"), _FULL_VT: ("texcoords", "vt_lines"),
         _FULL_VN: ("normals", "vn_lines"), _FULL_FACES: ("face_counts", "face_lines"),
         _FULL_CORNERS: ("corner_v", "corner_vt", "corner_vn"), _FULL_OTHER: ("other",),
         _FULL_SLOW: ("text", "targets")}


@dataclass
class Scanned:
    """The records of a file the scanner read (line numbers are 0-based indices)."""

    positions: np.ndarray  # float64 (P, 3)
    colors: np.ndarray  # float64 (P, 3), white where a v has none; (0, 3) without colours
    texcoords: np.ndarray  # float64 (T, 2)
    normals: np.ndarray  # float64 (N, 3)
    v_lines: np.ndarray  # int32: the line of each record
    vt_lines: np.ndarray
    vn_lines: np.ndarray
    face_counts: np.ndarray  # int32 (F,)
    face_lines: np.ndarray  # int32 (F,)
    corner_v: np.ndarray  # int32 (C,): 0-based, -1 where absent
    corner_vt: np.ndarray
    corner_vn: np.ndarray
    other: np.ndarray  # int64 (L, 4): line, first byte, end byte, faces before it
    short_faces: int
    first_short_face: int  # its line
    lines_l: int
    lines_p: int
    colored: int  # v records with a colour
    slow_text: np.ndarray  # uint8: the numbers for the exact parser, space-separated
    slow_targets: np.ndarray  # int64: where each goes (TARGET_SHIFT), -1 nowhere


def on_disk() -> bool:
    """Whether numba has the scanner's machine code cached on disk (else the first scan
    compiles the loader's kernels: seconds)."""
    where = Path(getattr(_fill._cache, "_cache_path", None) or Path(__file__).parent / "__pycache__")
    return any(where.glob(f"{Path(__file__).stem}._fill-*.nbi"))


# Files from this size on are scanned in two halves at once, on two threads (_fill
# releases the GIL); tests set it to 0 to split every file.
SPLIT_FROM = 4 * 2**20
_LOOK_FOR_LINE_END = 2**16  # bytes searched past the middle for a line end


def scan(data: np.ndarray, tell=None) -> Scanned | None:
    """The records of the bytes ``data`` (uint8), or None where the Python path must
    read them.  ``tell(fraction)``, if given, hears how far it got every _PAUSE_EVERY
    bytes.  A large file is read as two halves split at a line start, the second on
    another thread, then joined: the same records as one scan.  Where the second half
    cannot be read on its own (a negative index, anything it gives up on), the first
    half's scan goes on over it instead."""
    middle = _middle(data)
    if middle == 0:
        first = _Scan(data.size)
        return first.result() if first.run(data, tell) else None
    second = _Scan(data.size - middle)
    thread = threading.Thread(target=second.run, args=(data[middle:], None, True))
    thread.start()
    first = _Scan(data.size)
    try:  # the halves go at one pace: the first one's progress is the file's
        read = first.run(data[:middle], tell)
    finally:
        thread.join()
    if not read:
        return None
    if second.read:
        first.append(second, middle)
    elif not first.run(data):  # on from the middle, as one scan would go
        return None
    return first.result()


def _middle(data: np.ndarray) -> int:
    """Where the second half of a large file starts: the line start after its middle
    (after a LF: CRLF is one line end, so a line starts there); 0 for no split."""
    if data.size < max(SPLIT_FROM, 2):
        return 0
    half = data.size // 2
    ends = np.flatnonzero(data[half:half + _LOOK_FOR_LINE_END] == 10)
    middle = half + int(ends[0]) + 1 if ends.size else 0
    return middle if 0 < middle < data.size else 0


class _Scan:
    """One scan of a file (or of its second half): the arrays _fill writes, grown as it
    asks, and where it is."""

    def __init__(self, size: int):
        # first guesses of the records of each kind, generous (pages not written cost no
        # memory): v / vt / vn lines of 32 bytes, faces of 16, corners of 6
        room, faces, corners = max(64, size // 32), max(64, size // 16), max(64, size // 6)
        sizes = {"positions": 3 * room, "colors": 0, "texcoords": 2 * room,
                 "normals": 3 * room, "face_counts": faces, "face_lines": faces,
                 "corner_v": corners, "corner_vt": corners, "corner_vn": corners,
                 "other": 4 * 64, "text": 256, "targets": 2 * _MAX_NUMBERS}
        self.a = {name: np.empty(sizes.get(name, room), dtype)
                  for name, dtype in _ARRAYS.items()}
        self.at = np.zeros(10, np.int64)
        self.counters = np.zeros(5, np.int64)  # short faces, first one's line, l, p, coloured v
        self.read = False  # whether it read to the end

    def run(self, data: np.ndarray, tell=None, tail=False) -> bool:
        """Read on to the end of ``data``: True if it did, False where it gave up
        (FALLBACK).  ``tail``: data is the second half of a file (see _fill)."""
        a, at = self.a, self.at
        values, spans = np.zeros(_MAX_NUMBERS), np.zeros((_MAX_NUMBERS, 2), np.int64)
        while True:
            pause_at = at[_START] + _PAUSE_EVERY if tell is not None else data.size + 1
            status = _fill(data, at, *a.values(), self.counters, values, spans,  # _ARRAYS' order
                           pause_at, tail)
            if status == OK:
                self.read = True
                return True
            if status == FALLBACK:
                return False
            if status == _PAUSE:
                tell(at[_START] / data.size)
            elif status == _COLORS:
                a["colors"] = np.ones(a["positions"].size)
            else:
                for name in _FULL[status]:
                    self._grow(name, a[name].size)

    def _grow(self, name: str, needed: int):
        """Make a[name] hold at least ``needed`` more entries than it does."""
        old = self.a[name]
        if not old.size:
            return  # colours not in use
        size = 4 * old.size  # 4 times as large: pages not written yet cost no memory
        while size < old.size + needed:
            size *= 4
        grown = np.empty(size, old.dtype)
        grown[:old.size] = old
        self.a[name] = grown

    def _used(self) -> dict:
        """How many entries of each array hold records."""
        at = self.at
        iv, ivt, ivn, ic = at[_IV], at[_IVT], at[_IVN], at[_ICORNER]
        return {"positions": 3 * iv, "colors": 3 * iv, "v_lines": iv, "texcoords": 2 * ivt,
                "vt_lines": ivt, "normals": 3 * ivn, "vn_lines": ivn,
                "face_counts": at[_IFACE], "face_lines": at[_IFACE], "corner_v": ic,
                "corner_vt": ic, "corner_vn": ic, "other": 4 * at[_IOTHER],
                "text": at[_USED], "targets": at[_NSLOW]}

    def append(self, tail: _Scan, start: int):
        """Add the records of the file's second half, from byte ``start``, read by
        ``tail``: its lines, records, faces and bytes counted on from this scan's.  An
        array of records of which this scan has none is taken, not copied (in most files
        one half has the v records, the other the faces)."""
        at, used, more = self.at, self._used(), tail._used()
        lines = at[_LINE]
        for name in ("v_lines", "vt_lines", "vn_lines", "face_lines"):
            tail.a[name][:more[name]] += lines
        tail.a["other"][:more["other"]].reshape(-1, 4)[:] += (lines, start, start, at[_IFACE])
        targets = tail.a["targets"][:more["targets"]]
        kept = targets >= 0  # the others are -1: nowhere
        records = np.array([3 * at[_IV], 3 * at[_IV], 2 * at[_IVT], 3 * at[_IVN]])
        targets[kept] += records[targets[kept] // TARGET_SHIFT]
        if tail.a["colors"].size and not self.a["colors"].size and used["colors"]:
            self.a["colors"] = np.ones(self.a["positions"].size)  # this half's v are white
        for name in _ARRAYS:
            values = tail.a[name][:more[name]]
            if name == "colors" and self.a["colors"].size and not tail.a["colors"].size:
                values = np.ones(more["colors"])  # the tail's v are white
            if not values.size:
                continue
            if not used[name]:  # (then values are the tail's own: white ones need a v here)
                self.a[name] = tail.a[name]
                continue
            if used[name] + values.size > self.a[name].size:
                self._grow(name, values.size)
            self.a[name][used[name]:used[name] + values.size] = values
        c, d = self.counters, tail.counters
        if not c[0] and d[0]:
            c[1] = d[1] + lines  # the first short face is the tail's
        c[0] += d[0]
        c[2:] += d[2:]
        for k, n in ((_LINE, tail.at[_LINE]), (_IV, more["v_lines"]), (_IVT, more["vt_lines"]),
                     (_IVN, more["vn_lines"]), (_IFACE, more["face_counts"]),
                     (_ICORNER, more["corner_v"]), (_IOTHER, more["other"] // 4),
                     (_USED, more["text"]), (_NSLOW, more["targets"])):
            at[k] += n
        at[_START] = start + tail.at[_START]

    def result(self) -> Scanned | None:
        """The records read, or None if a positive index names a record past the last."""
        a, at, counters = self.a, self.at, self.counters
        iv, ivt, ivn, ic = at[_IV], at[_IVT], at[_IVN], at[_ICORNER]
        corners = [a[name][:ic] for name in ("corner_v", "corner_vt", "corner_vn")]
        # positive indices may name records defined later: checked against the totals now
        if ic and not all(c.max() < total for c, total in zip(corners, (iv, ivt, ivn))):
            return None
        return Scanned(
            positions=a["positions"][:3 * iv].reshape(iv, 3),
            colors=a["colors"][:3 * iv].reshape(-1, 3),
            texcoords=a["texcoords"][:2 * ivt].reshape(ivt, 2),
            normals=a["normals"][:3 * ivn].reshape(ivn, 3), v_lines=a["v_lines"][:iv],
            vt_lines=a["vt_lines"][:ivt], vn_lines=a["vn_lines"][:ivn],
            face_counts=a["face_counts"][:at[_IFACE]], face_lines=a["face_lines"][:at[_IFACE]],
            corner_v=corners[0], corner_vt=corners[1], corner_vn=corners[2],
            other=a["other"][:4 * at[_IOTHER]].reshape(-1, 4),
            short_faces=int(counters[0]), first_short_face=int(counters[1]),
            lines_l=int(counters[2]), lines_p=int(counters[3]), colored=int(counters[4]),
            slow_text=a["text"][:at[_USED]], slow_targets=a["targets"][:at[_NSLOW]])
