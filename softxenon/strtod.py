"""Decimal numbers in bytes to float64, compiled, for the OBJ scanner (softxenon/objscan.py).

:func:`parse_decimal` reads ``[+-]digits[.digits][(e|E)[+-]digits]`` (or ``.digits``) and
computes the value exactly when Clinger's fast path applies: the significant digits form
an integer m <= 2**53 and the decimal exponent e has |e| <= 22, so m and 10**|e| are both
exact doubles and one multiplication or division rounds the result correctly, as
``float()`` and ``np.fromstring`` do.  Every other well-formed number (more digits, a larger
exponent, ``nan``/``inf`` spellings) is reported as SLOW: the caller parses it exactly
with numpy.  Anything else is BAD.
"""

from __future__ import annotations

from softxenon.raster.jit import njit

FAST, SLOW, BAD = 0, 1, 2

_MAX_EXACT = 2**53  # the largest integer below which every integer is a double
_POWERS_OF_TEN = tuple(float(10**k) for k in range(23))  # each one exact


def _word(text: str) -> int:
    """Up to 8 lower-case letters as one integer, a byte each."""
    return int.from_bytes(text.encode(), "big")


_NAN, _INF, _INFINITY = _word("nan"), _word("inf"), _word("infinity")
_MAX_DIGITS = 18  # digits that fit the int64 mantissa (beyond: SLOW)


@njit(cache=True, forceinline=True)
def _lower(c):
    return c | 32 if 65 <= c <= 90 else c


@njit(cache=True, forceinline=True)
def parse_decimal(data, i, end):
    """The number at data[i:] (uint8 ASCII, up to ``end``): (value, how, stop) where stop
    is the first byte after it.  ``how`` is FAST (value is exact), SLOW (well-formed but
    outside the fast path: the caller parses data[i:stop] exactly) or BAD (no number
    starts at i).  The caller checks that the token ends at stop."""
    first = i
    negative = False
    if i < end and (data[i] == 43 or data[i] == 45):  # + -
        negative = data[i] == 45
        i += 1
    if i < end and (_lower(data[i]) == 110 or _lower(data[i]) == 105):  # n, i
        stop = i
        word = 0
        while stop < end and 97 <= _lower(data[stop]) <= 122 and stop - i < 8:
            word = word * 256 + _lower(data[stop])
            stop += 1
        if ((stop == end or not 97 <= _lower(data[stop]) <= 122)
                and (word == _NAN or word == _INF or word == _INFINITY)):
            return 0.0, SLOW, stop
        return 0.0, BAD, first
    # the digits, written out here: through a helper returning (i, mantissa) this loop
    # took twice as long.  More than _MAX_DIGITS of them overflow the mantissa: SLOW below.
    start = i
    mantissa = 0
    while i < end and 48 <= data[i] <= 57:
        mantissa = mantissa * 10 + (int(data[i]) - 48)
        i += 1
    digits = i - start  # leading zeros included: a bound, enough to rule out overflow
    exponent = 0
    if i < end and data[i] == 46:  # .
        i += 1
        start = i
        while i < end and 48 <= data[i] <= 57:
            mantissa = mantissa * 10 + (int(data[i]) - 48)
            i += 1
        exponent = start - i
        digits += i - start
    if digits == 0:
        return 0.0, BAD, first
    if i < end and (data[i] == 101 or data[i] == 69):  # e E
        i += 1
        exp_negative = False
        if i < end and (data[i] == 43 or data[i] == 45):
            exp_negative = data[i] == 45
            i += 1
        if i == end or not 48 <= data[i] <= 57:
            return 0.0, BAD, first
        written = 0
        while i < end and 48 <= data[i] <= 57:
            if written < 100000:  # beyond that the value is 0 or inf anyway: SLOW below
                written = written * 10 + (int(data[i]) - 48)
            i += 1
        exponent += -written if exp_negative else written
    if digits > _MAX_DIGITS:
        return 0.0, SLOW, i
    if mantissa == 0:
        value = 0.0
    elif mantissa > _MAX_EXACT or exponent > 22 or exponent < -22:
        return 0.0, SLOW, i
    elif exponent >= 0:
        value = float(mantissa) * _POWERS_OF_TEN[exponent]
    else:
        value = float(mantissa) / _POWERS_OF_TEN[-exponent]
    return (-value if negative else value), FAST, i
