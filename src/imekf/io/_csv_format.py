"""Compiled CSV formatting of float columns (``imekf estimate``'s ``--out`` CSV).

Two kinds of column, written by :func:`format_rows`:

Fixed-point (``--digits``)
    A column rounded to ``d`` decimal places (:func:`imekf.io.tables.round_to_digits`,
    ``np.round(x, d)`` = ``rint(x * 10**d) / 10**d``) is written as the decimal
    ``I / 10**d`` with ``I = rint(x * 10**d)``, an integer below 2**53, trailing zeros
    dropped. Reading that text gives the float64 nearest ``I / 10**d``, which is exactly
    the rounded value (IEEE division of two exact numbers is correctly rounded): the
    file reads back bit for bit what was rounded.

Shortest round trip (the exact columns: the time, every column at ``--digits 17``)
    The text pyarrow's CSV writer writes for a float64, byte for byte: the shortest
    decimal that reads back to the same float64 (the closest to it among the shortest),
    in plain notation when its leading digit is at 10**-6 to 10**9 (pyarrow's
    double-conversion settings), else ``1e-7`` / ``1.5e+10`` notation.
    :func:`shortest_digits` finds it, for the plain-notation range, as the first of the
    correctly rounded 15-, 16- and 17-significant-digit decimals of the value that
    reads back to it (exact 128-bit integer arithmetic, below). The values it leaves
    (exponent notation, non-finite, powers of two, ties and values exactly on a
    rounding boundary: their text is pyarrow's rule, not worth a second copy) come as
    pyarrow's text and are copied in.

Why the first round-tripping one of 15, 16, 17 digits is the shortest
---------------------------------------------------------------------
A float64 ``x = m 2**q`` (``2**52 <= m < 2**53``, not a power of two) is the value read
from every decimal within half an ulp, ``2**(q-1)``, of it (the boundaries included
for an even ``m``, by round-half-even; here they are left to pyarrow). Let ``D_n`` be
the ``n``-digit decimal nearest ``x``. If any decimal of at most ``n`` significant
digits reads back to ``x``, so does ``D_n`` (it is at least as close). For
``n <= 15`` there is at most one such decimal (two decimals of 15 digits are more than
an ulp apart: 10**-15 relative against 2**-52), so ``D_15`` with its trailing zeros
dropped is the shortest. Otherwise the shortest has 16 or 17 digits (17 always
suffice) and the nearest of that length is ``D_16`` or ``D_17``, which is what
pyarrow writes. With ``k = n - 1 - floor(log10 x)`` decimal places (``0 <= k <= 22``),
``x 10**k = m 5**k 2**(q+k)``: ``P = m 5**k`` fits 128 bits, ``D_n`` is ``P`` shifted
right by ``s = -(q + k)`` bits and rounded, and ``D_n`` reads back to ``x`` iff
``|D_n 2**s - P| < 5**k / 2``, all in integers. The tests hold the text to pyarrow's
for every value kind (hypothesis over random bits, decades, ties, powers of two).

The functions have fixed signatures of arrays and scalars (no optional arguments, no
Python objects), for ahead-of-time compilation; :data:`DISPATCHERS` lists them.
"""

from __future__ import annotations

import math

import numpy as np

from imekf.precompiled import njit

MAX_DECIMALS = 17
"""Most decimal places written by the fixed-point path; beyond, the column is exact."""
EXACT_INTEGER = 2.0**53
"""Fixed-point values ``rint(x * 10**d)`` must stay below this (integers exact in float64)."""
SHORTEST_BYTES = 25
"""Most bytes of a value written by the shortest round trip (sign, 17 digits, ``0.``
and five zeros)."""
_PLAIN_LOW, _PLAIN_HIGH = -6, 9
"""Decimal exponents of the leading digit pyarrow writes in plain notation (10**-6 to
10**9: ``0.000001`` and ``1234567890.5``, but ``1e-7`` and ``1e+10``)."""
_MISS = -1
"""``places`` of a value :func:`shortest_digits` leaves to pyarrow's text."""


@njit(cache=True, nogil=True, inline="always")
def _shortest(x: float, pow5: np.ndarray, pow10: np.ndarray) -> tuple[int, int]:
    """(digits, decimal places) of the shortest round-trip plain text of ``|x|``, or
    (0, :data:`_MISS`) for a value left to pyarrow (module docstring)."""
    ax = abs(x)
    if ax == 0.0:
        return 0, 0
    if not (1e-7 < ax < 1e10):  # exponent notation, or not finite
        return 0, _MISS
    fraction, exponent = math.frexp(ax)
    m = np.uint64(fraction * 9007199254740992.0)  # 2**53: exact, m in [2**52, 2**53)
    if m == np.uint64(4503599627370496):  # a power of two: the half-ulps differ
        return 0, _MISS
    q = exponent - 53
    m_lo = m & np.uint64(0xFFFFFFFF)
    m_hi = m >> np.uint64(32)
    e10 = int(np.floor((exponent - 1) * 0.30102999566398120))  # floor(log10 x) or one less
    # P = m 5**k for the 15-digit candidate, the exponent settled so that floor(P / 2**s)
    # has 15 digits (then e10 = floor(log10 x) exactly); the 16- and 17-digit ones are
    # 5 P and 25 P, one place more each
    k = 0
    lo = hi = np.uint64(0)
    whole = rest = np.uint64(0)
    settled = False
    for _ in range(4):
        k = 14 - e10
        s = -(q + k)
        if k < 0 or k > 22 or s < 1 or s > 63:
            return 0, _MISS
        p = pow5[k]
        p_lo = p & np.uint64(0xFFFFFFFF)
        p_hi = p >> np.uint64(32)
        low = m_lo * p_lo
        mid = m_hi * p_lo + m_lo * p_hi + (low >> np.uint64(32))  # below 2**55
        lo = ((mid & np.uint64(0xFFFFFFFF)) << np.uint64(32)) | (low & np.uint64(0xFFFFFFFF))
        hi = m_hi * p_hi + (mid >> np.uint64(32))
        shift = np.uint64(s)
        whole = (hi << (np.uint64(64) - shift)) | (lo >> shift)  # P >> s (below 2**58)
        if whole >= pow10[15]:  # floor(x 10**k) has 15 digits iff e10 = floor(log10 x)
            e10 += 1
        elif whole < pow10[14]:
            e10 -= 1
        else:
            settled = True
            break
    if not settled:
        return 0, _MISS
    for n in range(15, 18):
        if n > 15:  # P times 5 (below 2**128: m 5**24 < 2**109), one more place
            k += 1
            low = (lo & np.uint64(0xFFFFFFFF)) * np.uint64(5)  # by 32-bit halves: no
            mid = (lo >> np.uint64(32)) * np.uint64(5) + (low >> np.uint64(32))  # overflow
            lo = ((mid & np.uint64(0xFFFFFFFF)) << np.uint64(32)) | (low & np.uint64(0xFFFFFFFF))
            hi = hi * np.uint64(5) + (mid >> np.uint64(32))
        s = -(q + k)
        if k > 22 or s < 1 or s > 63:
            return 0, _MISS
        shift = np.uint64(s)
        whole = (hi << (np.uint64(64) - shift)) | (lo >> shift)  # P >> s: n digits
        rest = lo & ((np.uint64(1) << shift) - np.uint64(1))
        half = np.uint64(1) << (shift - np.uint64(1))
        if rest == half:  # a tie: left to pyarrow
            return 0, _MISS
        digits = whole + np.uint64(1) if rest > half else whole  # may round up to 10**n
        lead = e10 + 1 if digits == pow10[n] else e10  # the text's leading digit's place
        if lead < _PLAIN_LOW or lead > _PLAIN_HIGH:
            return 0, _MISS
        error = rest if digits == whole else (np.uint64(1) << shift) - rest  # |D 2**s - P|
        twice = error + error
        five = pow5[k]
        if twice < five:
            return np.int64(digits), k
        if twice == five:  # on the boundary: round-half-even's business, left to pyarrow
            return 0, _MISS
    return 0, _MISS


@njit(cache=True, nogil=True)
def _power_tables() -> tuple[np.ndarray, np.ndarray]:
    """5**0..5**22 and 10**0..10**19 as uint64."""
    pow5 = np.empty(23, np.uint64)
    pow10 = np.empty(20, np.uint64)
    pow5[0] = np.uint64(1)
    pow10[0] = np.uint64(1)
    for i in range(1, 23):
        pow5[i] = pow5[i - 1] * np.uint64(5)
    for i in range(1, 20):
        pow10[i] = pow10[i - 1] * np.uint64(10)
    return pow5, pow10


@njit(cache=True, nogil=True)
def shortest_digits(values: np.ndarray, first: int, stop: int, digits: np.ndarray,
                    places: np.ndarray) -> int:
    """The shortest round-trip decimal of ``values[first:stop]``, as digits and places.

    Parameters
    ----------
    values : ndarray, shape (rows,), float64
        A column (any unit).
    first, stop : int
        The rows to do (``stop`` excluded).
    digits, places : ndarray, shape (stop - first,), int64
        Set to ``D`` and ``k`` such that the text is ``D / 10**k`` in plain notation,
        trailing zeros dropped; ``places`` is -1 for a value left to pyarrow's text.

    Returns
    -------
    int
        How many values were left to pyarrow.
    """
    pow5, pow10 = _power_tables()
    misses = 0
    for row in range(first, stop):
        d, k = _shortest(values[row], pow5, pow10)
        digits[row - first] = d
        places[row - first] = k
        if k < 0:
            misses += 1
    return misses


@njit(cache=True, nogil=True)
def _write_decimal(out: np.ndarray, pos: np.uint64, value: np.uint64, places: np.uint64,
                   pairs: np.ndarray, pow10: np.ndarray) -> np.uint64:
    """Write ``value / 10**places`` at ``out[pos]``, trailing zeros of the fraction dropped
    and at least ``0`` before the point; return the next position.

    Backwards from the end, two digits per division by 100 (``pairs``: "00" to "99");
    unsigned indices and a branch-free digit count (about 30 % faster than a digit per
    division into a buffer, measured on the estimate's columns).
    """
    one, ten, hundred = np.uint64(1), np.uint64(10), np.uint64(100)
    while places > np.uint64(0) and value % ten == np.uint64(0):
        value //= ten
        places -= one
    count = one  # digits of value
    for i in range(1, 20):
        count += np.uint64(value >= pow10[i])
    length = count if count > places else places + one  # digits written
    end = pos + length + (one if places > np.uint64(0) else np.uint64(0))
    p = end
    todo = places  # the fraction's digits, then (after the point) the whole part's
    for part in range(2):
        while todo >= np.uint64(2):
            rest = value // hundred
            pair = np.uint64(2) * (value - rest * hundred)
            out[p - one] = pairs[pair + one]
            out[p - np.uint64(2)] = pairs[pair]
            p -= np.uint64(2)
            todo -= np.uint64(2)
            value = rest
        if todo == one:
            rest = value // ten
            out[p - one] = np.uint64(48) + (value - rest * ten)
            p -= one
            value = rest
        if part == 0:
            if places > np.uint64(0):
                out[p - one] = 46  # '.'
                p -= one
            todo = length - places
    return end


@njit(cache=True, nogil=True)
def format_rows(fixed: np.ndarray, first: int, stop: int, decimals: np.ndarray,
                text_index: np.ndarray, short_digits: np.ndarray, short_places: np.ndarray,
                text: np.ndarray, text_offsets: np.ndarray, out: np.ndarray) -> int:
    """Write rows ``first`` to ``stop`` of CSV (no header) into ``out``; return the bytes
    written.

    Parameters
    ----------
    fixed : ndarray, shape (columns, rows), float64, C-contiguous
        The values (of a text column, only their sign is used).
    first, stop : int
        The rows to write (``stop`` excluded).
    decimals : ndarray, shape (columns,), int64
        Decimal places of each fixed-point column; ignored for the others.
    text_index : ndarray, shape (columns,), int64
        For a column written exactly, its row ``j`` in ``short_digits``, ``short_places``
        and ``text_offsets``; -1 for a fixed-point column.
    short_digits, short_places : ndarray, shape (exact columns, stop - first), int64
        The exact columns' values as :func:`shortest_digits` gives them (value
        ``first + k`` of column ``j`` at ``[j, k]``), for the rows without text.
    text : ndarray, uint8
        The text of the values given as text, one after the other.
    text_offsets : ndarray, shape (exact columns, stop - first + 1), int64
        Value ``first + k`` of exact column ``j`` is ``text[offsets[j, k]:offsets[j, k+1]]``
        when that is not empty, else the number of ``short_digits`` and ``short_places``.
    out : ndarray, uint8
        Room for the rows (each value takes at most ``decimals + 23`` bytes, or its
        text's length).
    """
    n_columns = fixed.shape[0]
    scales = np.empty(n_columns)
    for c in range(n_columns):
        scales[c] = 10.0 ** decimals[c] if text_index[c] < 0 else 1.0
    pairs = np.empty(200, np.uint8)
    for i in range(100):
        pairs[2 * i] = np.uint8(48 + i // 10)
        pairs[2 * i + 1] = np.uint8(48 + i % 10)
    pow10 = np.empty(20, np.uint64)
    pow10[0] = np.uint64(1)
    for i in range(1, 20):
        pow10[i] = pow10[i - 1] * np.uint64(10)
    one = np.uint64(1)
    pos = np.uint64(0)
    for row in range(first, stop):
        k = row - first
        for c in range(n_columns):
            if c > 0:
                out[pos] = 44  # ','
                pos += one
            x = fixed[c, row]
            j = text_index[c]
            if j >= 0:
                start, end = text_offsets[j, k], text_offsets[j, k + 1]
                if end > start:
                    for b in range(start, end):
                        out[pos] = text[b]
                        pos += one
                    continue
                out[pos] = 45  # '-', kept for a negative sign
                pos += np.uint64(np.signbit(x))
                pos = _write_decimal(out, pos, np.uint64(short_digits[j, k]),
                                     np.uint64(short_places[j, k]), pairs, pow10)
                continue
            y = np.rint(x * scales[c])
            out[pos] = 45  # '-', kept for a negative sign (-0 included)
            pos += np.uint64(np.signbit(y))
            pos = _write_decimal(out, pos, np.uint64(abs(y)), np.uint64(decimals[c]), pairs,
                                 pow10)
        out[pos] = 10  # '\n'
        pos += one
    return np.int64(pos)


def warm_up() -> None:
    """Compile (or load from the cache) the formatter's functions on two rows."""
    values = np.array([[0.5, -1.25], [1e-4, 3e-4]])
    digits, places = np.empty((1, 2), np.int64), np.empty((1, 2), np.int64)
    shortest_digits(values[1], 0, 2, digits[0], places[0])
    format_rows(values, 0, 2, np.array([2, 0], np.int64), np.array([-1, 0], np.int64),
                digits, places, np.zeros(1, np.uint8), np.zeros((1, 3), np.int64),
                np.empty(128, np.uint8))


PRECOMPILED = (
    (format_rows, "i8(f8[:, ::1], i8, i8, i8[::1], i8[::1], i8[:, ::1], i8[:, ::1], u1[::1], "
                  "i8[:, ::1], u1[::1])"),
    (shortest_digits, "i8(f8[::1], i8, i8, i8[::1], i8[::1])"),
)
"""The compiled functions and their argument types when compiled ahead of time
(:mod:`imekf.precompiled`; arrays C-contiguous)."""

DISPATCHERS = tuple(function for function, _ in PRECOMPILED)
"""The compiled functions, for the first run's compile notice."""
