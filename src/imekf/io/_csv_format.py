"""Compiled fixed-point CSV formatting of float columns (``imekf estimate --digits``).

A column rounded to ``d`` places (:func:`imekf.io.tables.round_to_digits`, ``rint(x *
10**d) / 10**d``) is written as the decimal ``I / 10**d``, ``I = rint(x * 10**d) <
2**53``, trailing zeros dropped; reading it gives the float64 nearest ``I / 10**d``,
the rounded value itself (a correctly rounded division of exact numbers). Other columns
come as text and are copied in. Fixed signatures, for ahead-of-time compilation
(:data:`PRECOMPILED`).
"""

from __future__ import annotations

import numpy as np

from imekf.precompiled import njit

MAX_DECIMALS = 17
"""Most decimal places written by the fixed-point path; beyond, the column is text."""
EXACT_INTEGER = 2.0**53
"""Fixed-point values ``rint(x * 10**d)`` must stay below this (integers exact in float64)."""


@njit(cache=True, nogil=True)
def _write_decimal(out: np.ndarray, pos: np.uint64, value: np.uint64, places: np.uint64,
                   pairs: np.ndarray, pow10: np.ndarray) -> np.uint64:
    """Write ``value / 10**places`` at ``out[pos]`` (trailing zeros dropped, ``0`` before
    the point); return the next position. Backwards, two digits per division by 100."""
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
def format_rows(fixed: np.ndarray, decimals: np.ndarray, text_index: np.ndarray,
                text: np.ndarray, text_offsets: np.ndarray, out: np.ndarray) -> int:
    """Write the rows of CSV (no header) into ``out``; return the bytes written.

    Parameters
    ----------
    fixed : ndarray, shape (columns, rows), float64, C-contiguous
        The values of the fixed-point columns (the rows of the others are not read).
    decimals : ndarray, shape (columns,), int64
        Decimal places of each fixed-point column.
    text_index : ndarray, shape (columns,), int64
        For a column written as text, its row ``j`` in ``text_offsets``; -1 for a
        fixed-point column.
    text : ndarray, uint8
        The text of the text columns' values, one after the other.
    text_offsets : ndarray, shape (text columns, rows + 1), int64
        Value ``k`` of text column ``j`` is ``text[offsets[j, k]:offsets[j, k + 1]]``.
    out : ndarray, uint8
        Room for the rows (a fixed-point value takes at most ``decimals + 22`` bytes, a
        text one its text's length, a row one more per column).
    """
    n_columns = fixed.shape[0]
    scales = np.empty(n_columns)
    for c in range(n_columns):
        scales[c] = 10.0 ** decimals[c]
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
    for row in range(fixed.shape[1]):
        for c in range(n_columns):
            if c > 0:
                out[pos] = 44  # ','
                pos += one
            j = text_index[c]
            if j >= 0:
                for b in range(text_offsets[j, row], text_offsets[j, row + 1]):
                    out[pos] = text[b]
                    pos += one
                continue
            y = np.rint(fixed[c, row] * scales[c])
            out[pos] = 45  # '-', kept for a negative sign (-0 included)
            pos += np.uint64(np.signbit(y))
            pos = _write_decimal(out, pos, np.uint64(abs(y)), np.uint64(decimals[c]), pairs,
                                 pow10)
        out[pos] = 10  # '\n'
        pos += one
    return np.int64(pos)


def warm_up() -> None:
    """Compile (or load from the cache) the formatter on two rows."""
    format_rows(np.array([[0.5, -1.25], [0.0, 0.0]]), np.array([2, 0], np.int64),
                np.array([-1, 0], np.int64), np.frombuffer(b"0.10.2", np.uint8),
                np.array([[0, 3, 6]], np.int64), np.empty(128, np.uint8))


PRECOMPILED = (
    (format_rows, "i8(f8[:, ::1], i8[::1], i8[::1], u1[::1], i8[:, ::1], u1[::1])"),
)
"""The compiled functions and their argument types ahead of time (:mod:`imekf.precompiled`)."""

DISPATCHERS = tuple(function for function, _ in PRECOMPILED)
"""The compiled functions, for the first run's compile notice."""
