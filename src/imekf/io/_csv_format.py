"""Compiled CSV formatting of rounded float columns (``imekf estimate --digits``).

A column rounded to ``d`` decimal places (:func:`imekf.io.tables.round_to_digits`,
``np.round(x, d)`` = ``rint(x * 10**d) / 10**d``) is written as the decimal
``I / 10**d`` with ``I = rint(x * 10**d)``, an integer below 2**53, trailing zeros
dropped. Reading that text gives the float64 nearest ``I / 10**d``, which is exactly
the rounded value (IEEE division of two exact numbers is correctly rounded): the file
reads back bit for bit what was rounded, as with the shortest round-trip text of
pyarrow's writer, at a fraction of its cost. Columns that are not of that kind (the
exact time column, non-finite values, places beyond :data:`MAX_DECIMALS`) come as
text made by pyarrow and are copied in.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_DECIMALS = 17
"""Most decimal places written by the fixed-point path; beyond, the column is text."""
_EXACT_INTEGER = 2.0**53


@njit(cache=True, nogil=True)
def finite_peak(values: np.ndarray) -> float:
    """The largest magnitude of the finite values (0 when there is none)."""
    peak = 0.0
    for k in range(values.shape[0]):
        a = abs(values[k])
        if a > peak and a < np.inf:
            peak = a
    return peak


@njit(cache=True, nogil=True)
def fixed_point_ok(values: np.ndarray, decimals: int) -> bool:
    """Whether every value is finite and ``rint(value * 10**decimals)`` below 2**53."""
    if decimals < 0 or decimals > MAX_DECIMALS:
        return False
    scale = 10.0**decimals
    for k in range(values.shape[0]):
        y = values[k] * scale
        if not (abs(y) < _EXACT_INTEGER):  # also false for NaN
            return False
    return True


@njit(cache=True, nogil=True)
def format_rows(fixed: np.ndarray, first: int, stop: int, decimals: np.ndarray,
                text_index: np.ndarray, text: np.ndarray, text_offsets: np.ndarray,
                out: np.ndarray) -> int:
    """Write rows ``first`` to ``stop`` of CSV (no header) into ``out``; return the bytes
    written.

    Parameters
    ----------
    fixed : ndarray, shape (columns, rows), float64, C-contiguous
        The values of the fixed-point columns (those of the text columns unused).
    first, stop : int
        The rows to write (``stop`` excluded).
    decimals : ndarray, shape (columns,), int64
        Decimal places of each fixed-point column.
    text_index : ndarray, shape (columns,), int64
        For a column given as text, its row ``j`` in ``text_offsets``; -1 for the others.
    text : ndarray, uint8
        The text columns' bytes, one after the other.
    text_offsets : ndarray, shape (text columns, stop - first + 1), int64
        Where value ``first + k`` of text column ``j`` is:
        ``text[offsets[j, k]:offsets[j, k + 1]]``.
    out : ndarray, uint8
        Room for the rows (each fixed-point value takes at most ``decimals + 22`` bytes).
    """
    n_columns = fixed.shape[0]
    digits = np.empty(24, np.uint8)
    scales = np.empty(n_columns)
    for c in range(n_columns):
        scales[c] = 10.0 ** decimals[c]
    ten = np.uint64(10)
    pos = 0
    for row in range(first, stop):
        k = row - first
        for c in range(n_columns):
            if c > 0:
                out[pos] = 44  # ','
                pos += 1
            j = text_index[c]
            if j >= 0:
                for b in range(text_offsets[j, k], text_offsets[j, k + 1]):
                    out[pos] = text[b]
                    pos += 1
                continue
            d = decimals[c]
            x = fixed[c, row]
            y = np.rint(x * scales[c])
            if y < 0.0 or (y == 0.0 and np.signbit(y)):
                out[pos] = 45  # '-'
                pos += 1
                y = -y
            value = np.uint64(y)
            count = 0  # digits of value, least significant first
            while value > 0 or count <= d:
                rest = value // ten
                digits[count] = np.uint8(48 + (value - rest * ten))
                value = rest
                count += 1
            low = 0  # trailing zeros of the fraction, dropped
            while low < d and digits[low] == 48:
                low += 1
            for i in range(count - 1, d - 1, -1):  # the whole part (at least "0")
                out[pos] = digits[i]
                pos += 1
            if low < d:
                out[pos] = 46  # '.'
                pos += 1
                for i in range(d - 1, low - 1, -1):
                    out[pos] = digits[i]
                    pos += 1
        out[pos] = 10  # '\n'
        pos += 1
    return pos


def warm_up() -> None:
    """Compile (or load from the cache) the formatter's functions on two rows."""
    values = np.array([[0.5, -1.25]])
    fixed_point_ok(values[0], 2)
    finite_peak(values[0])
    format_rows(values, 0, 2, np.array([2], np.int64), np.full(1, -1, np.int64),
                np.zeros(1, np.uint8), np.zeros((0, 3), np.int64), np.empty(64, np.uint8))


PRECOMPILED = (
    (format_rows, "i8(f8[:, ::1], i8, i8, i8[::1], i8[::1], u1[::1], i8[:, ::1], u1[::1])"),
    (finite_peak, "f8(f8[::1])"),
    (fixed_point_ok, "b1(f8[::1], i8)"),
)
"""The compiled functions and their argument types when compiled ahead of time
(:mod:`imekf.precompiled`; arrays C-contiguous)."""

DISPATCHERS = tuple(function for function, _ in PRECOMPILED)
"""The compiled functions, for the first run's compile notice."""
