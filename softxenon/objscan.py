"""The compiled OBJ scanner: a file's bytes to arrays of v / vt / vn / f records.

It reads the common forms the way the Python tokenizer in softxenon/objtext.py does
(lines end at LF, CRLF or CR; fields are split at ASCII whitespace; a token starting
with '#' ends the record) and resolves face indices (negative ones count back from the
records before the face; positive ones are checked against the totals at the end).  One
pass over the bytes: :func:`_fill` writes records until an array is full, then
:func:`scan` doubles that array and lets it go on from the line it stopped at (growing
arrays inside the loop itself made it twice as slow).

It does not guess: anything it does not handle exactly as the Python path would -- a
continuation backslash, a '#' inside a token, a byte outside ASCII in a record, a token
that is not a plain number or index, or any error at all -- makes :func:`scan` return
FALLBACK, and the loader parses the file with the Python path, which also writes the
error message.  Lines other than v, vt, vn, f, s, l and p (o, g, usemtl, mtllib, unknown
keywords, anything outside ASCII) are handed back to Python as spans of bytes.

Numbers outside the exact fast path of softxenon/strtod.py (``nan``, 17 digits, ...)
are copied, space-separated, into a text buffer with where each belongs; the loader
parses that buffer with ``np.fromstring``, the parser the Python path uses.
"""

from __future__ import annotations

import numpy as np

from softxenon.raster.jit import njit
from softxenon.strtod import BAD, SLOW, parse_decimal

OK, FALLBACK = 0, 1
# why _fill stopped before the end: which arrays need more room
_FULL_V, _FULL_VT, _FULL_VN, _FULL_FACES, _FULL_CORNERS, _FULL_OTHER, _FULL_SLOW, _COLORS = \
    range(2, 10)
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


@njit(cache=True, forceinline=True)
def _is_blank(c):
    """ASCII whitespace for str.split(), less the line ends."""
    return c == 32 or c == 9 or c == 11 or c == 12 or 28 <= c <= 31


@njit(cache=True, forceinline=True)
def _line_end(data, i):
    n = data.size
    while i < n and data[i] != 10 and data[i] != 13:
        i += 1
    return i


@njit(cache=True, forceinline=True)
def _next_line(data, end):
    """The start of the line after the one that ends at ``end`` (CRLF is one line end)."""
    if end + 1 < data.size and data[end] == 13 and data[end + 1] == 10:
        return end + 2
    return end + 1


@njit(cache=True, forceinline=True)
def _skip_blanks(data, i):
    while i < data.size and _is_blank(data[i]):
        i += 1
    return i


@njit(cache=True, forceinline=True)
def _ends_token(c):
    return _is_blank(c) or c == 10 or c == 13


@njit(cache=True, forceinline=True)
def _token_end(data, i):
    while i < data.size and not _ends_token(data[i]):
        i += 1
    return i


@njit(cache=True, forceinline=True)
def _in_record(data, i):
    """Whether a record's tokens go on at i: not at the line's end or at a comment."""
    return i < data.size and data[i] != 10 and data[i] != 13 and data[i] != 35


@njit(cache=True, forceinline=True)
def _keyword(data, i, j):
    """What the line whose first token is data[i:j] is."""
    if data[i] == 35:  # '#'
        return _COMMENT
    for k in range(i, j):
        if data[k] >= 128:
            return _OTHER  # Python splits at non-ASCII spaces too: let it decide
    a = data[i]
    if j - i == 1:
        if a == 118:
            return _V
        if a == 102:
            return _F
        if a == 115:
            return _S
        if a == 108:
            return _L
        if a == 112:
            return _P
    elif j - i == 2 and a == 118:
        if data[i + 1] == 116:
            return _VT
        if data[i + 1] == 110:
            return _VN
    return _OTHER


@njit(cache=True)
def _count_tokens(data, i):
    """Tokens from i to the end of the line or the first token starting with '#'."""
    count = 0
    i = _skip_blanks(data, i)
    while _in_record(data, i):
        count += 1
        i = _skip_blanks(data, _token_end(data, i))
    return count


@njit(cache=True, forceinline=True)
def _numbers(data, i, values, spans):
    """The number tokens of a v / vt / vn record, from i to the line end or a comment,
    into ``values``.  Returns (count, slow, ok, where it stopped): bit k of ``slow`` marks
    a token for the exact parser (its value is 0 here, its bytes are spans[k]); ok is
    False for a token that is not a number, or one more than ``values`` holds."""
    count = 0
    slow = 0
    i = _skip_blanks(data, i)
    while _in_record(data, i):
        if count == values.size:
            return count, slow, False, i
        value, how, j = parse_decimal(data, i, data.size)
        if how == BAD or (j < data.size and not _ends_token(data[j])):
            return count, slow, False, i  # not a number, or more after it in the token
        if how == SLOW:
            slow |= 1 << count
            spans[count, 0], spans[count, 1] = i, j
        values[count] = value
        count += 1
        i = _skip_blanks(data, j)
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
def _doubled(buffer):
    grown = np.empty(2 * buffer.size, buffer.dtype)
    grown[:buffer.size] = buffer
    return grown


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
            i, j, used = spans[token, 0], spans[token, 1], at[_USED]
            text[used:used + j - i] = data[i:j]
            text[used + j - i] = 32
            at[_USED] += j - i + 1
            targets[at[_NSLOW]] = _target(kind, count, token, record)
            at[_NSLOW] += 1
    return True


@njit(cache=True, forceinline=True)
def _corner(data, k, before_v, before_vt, before_vn):
    """The face corner token at k: ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn`` (the vt and
    vn fields may be empty).  Returns its 0-based (v, vt, vn), -1 where absent, and where
    the token ends; v = -2 for anything else (no v, a third slash, a field that is not
    an index of at most 18 digits, index 0, a negative index before the first record).
    Positive indices may point past the records read so far: the caller checks them."""
    n = data.size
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


@njit(cache=True)
def _all_below(indices, count, total):
    for k in range(count):
        if indices[k] >= total:
            return False
    return True


@njit(cache=True)
def _fill(data, at, positions, colors, v_lines, texcoords, vt_lines, normals, vn_lines,
          face_counts, face_lines, corner_v, corner_vt, corner_vn, other, counters, text,
          targets, values, spans):
    """Read records from the line at ``at`` on, into the arrays (2-D ones flat).  Returns
    OK at the end of the file, FALLBACK where the Python path must take over, or which
    array is full (``at`` then holds the start of the line to go on from).  ``counters``:
    short faces, the first one's line, l, p, v with colours."""
    start, line = at[_START], at[_LINE]
    iv, ivt, ivn, iface, icorner, iother = (at[_IV], at[_IVT], at[_IVN], at[_IFACE],
                                            at[_ICORNER], at[_IOTHER])
    status = OK
    while True:
        i = _skip_blanks(data, start)
        j = _token_end(data, i)
        kind = _keyword(data, i, j) if j > i else _BLANK
        if kind == _V or kind == _VT or kind == _VN:
            count, slow, ok, i = _numbers(data, j, values, spans)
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
            i = _skip_blanks(data, j)
            while _in_record(data, i):
                v, vt, vn, i = _corner(data, i, iv, ivt, ivn)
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
                i = _skip_blanks(data, i)
            if status != OK:
                break
            if count < 0 and _count_tokens(data, j) >= 3:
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
        end = _line_end(data, i)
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
        if end >= data.size:
            break
        start = _next_line(data, end)
        line += 1
    at[_START], at[_LINE] = start, line
    at[_IV], at[_IVT], at[_IVN], at[_IFACE], at[_ICORNER], at[_IOTHER] = (
        iv, ivt, ivn, iface, icorner, iother)
    return status


@njit(cache=True)
def scan(data):
    """Returns (status, positions (P, 3), colors (P, 3) or (0, 3), texcoords (T, 2),
    normals (N, 3), the line of each v / vt / vn record, per face its corner count and
    line, per corner v / vt / vn (0-based, -1 absent), the other lines (line, first byte,
    end byte, faces before it), counts (short faces, the first one's line, l, p, v with
    colours), and the slow numbers (text, targets))."""
    room = max(64, data.size // 256)  # a first guess of the records of each kind
    positions = np.empty(3 * room)
    colors = np.empty(0)  # made at the first v with a colour (white before it)
    v_lines = np.empty(room, np.int32)
    texcoords = np.empty(2 * room)
    vt_lines = np.empty(room, np.int32)
    normals = np.empty(3 * room)
    vn_lines = np.empty(room, np.int32)
    face_counts = np.empty(room, np.int32)
    face_lines = np.empty(room, np.int32)
    corner_v = np.empty(3 * room, np.int32)
    corner_vt = np.empty(3 * room, np.int32)
    corner_vn = np.empty(3 * room, np.int32)
    other = np.empty(4 * 64, np.int64)
    counters = np.zeros(5, np.int64)
    text = np.empty(256, np.uint8)
    targets = np.empty(2 * _MAX_NUMBERS, np.int64)
    values = np.zeros(_MAX_NUMBERS)
    spans = np.zeros((_MAX_NUMBERS, 2), np.int64)
    at = np.zeros(10, np.int64)
    while True:
        status = _fill(data, at, positions, colors, v_lines, texcoords, vt_lines, normals,
                       vn_lines, face_counts, face_lines, corner_v, corner_vt, corner_vn,
                       other, counters, text, targets, values, spans)
        if status == OK or status == FALLBACK:
            break
        if status == _FULL_V:
            positions, v_lines = _doubled(positions), _doubled(v_lines)
            if colors.size:
                colors = _doubled(colors)
        elif status == _COLORS:
            colors = np.ones(positions.size)
        elif status == _FULL_VT:
            texcoords, vt_lines = _doubled(texcoords), _doubled(vt_lines)
        elif status == _FULL_VN:
            normals, vn_lines = _doubled(normals), _doubled(vn_lines)
        elif status == _FULL_FACES:
            face_counts, face_lines = _doubled(face_counts), _doubled(face_lines)
        elif status == _FULL_CORNERS:
            corner_v, corner_vt = _doubled(corner_v), _doubled(corner_vt)
            corner_vn = _doubled(corner_vn)
        elif status == _FULL_OTHER:
            other = _doubled(other)
        else:  # _FULL_SLOW
            text, targets = _doubled(text), _doubled(targets)
    iv, ivt, ivn, icorner, iface, iother = (at[_IV], at[_IVT], at[_IVN], at[_ICORNER],
                                            at[_IFACE], at[_IOTHER])
    # positive indices may name records defined later: check them against the totals
    if not (_all_below(corner_v, icorner, iv) and _all_below(corner_vt, icorner, ivt)
            and _all_below(corner_vn, icorner, ivn)):
        status = FALLBACK
    return (status, positions[:3 * iv].reshape(iv, 3).copy(),
            colors[:3 * iv].reshape(-1, 3).copy(), texcoords[:2 * ivt].reshape(ivt, 2).copy(),
            normals[:3 * ivn].reshape(ivn, 3).copy(), v_lines[:iv], vt_lines[:ivt],
            vn_lines[:ivn], face_counts[:iface], face_lines[:iface], corner_v[:icorner],
            corner_vt[:icorner], corner_vn[:icorner], other[:4 * iother].reshape(iother, 4),
            counters, text[:at[_USED]], targets[:at[_NSLOW]])
