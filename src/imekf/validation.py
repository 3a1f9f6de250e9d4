"""One way to check a setting: the validators every frozen dataclass of imekf uses.

Each raises :class:`~imekf.errors.ParameterError` with ``owner.name``, what was
expected and the value given; a boolean is never taken as a number (TOML's ``true``
is not 1.0).
"""

from __future__ import annotations

import math
import numbers

from imekf.errors import ParameterError


def check_number(owner: str, name: str, value, *, positive: bool = True,
                 allow_zero: bool = False, allow_none: bool = False,
                 maximum: float | None = None, why: str = "") -> None:
    """A finite real number, positive (or zero or positive with ``allow_zero``; any
    sign with ``positive=False``), at most ``maximum`` in magnitude (``why`` says where
    that limit comes from); None only with ``allow_none``."""
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{owner}.{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{owner}.{name} must be finite, got {value!r}")
    if allow_zero and value < 0:
        raise ParameterError(f"{owner}.{name} must be zero or positive, got {value!r}")
    if positive and not allow_zero and not value > 0:
        raise ParameterError(f"{owner}.{name} must be positive, got {value!r}")
    if maximum is not None and abs(value) > maximum:
        raise ParameterError(f"{owner}.{name} = {value!r} is beyond reason: at most "
                             f"{maximum:g} in magnitude{f' ({why})' if why else ''}")


def check_integer(owner: str, name: str, value, *, minimum: int | None = None,
                  maximum: int | None = None, allow_none: bool = False) -> None:
    """An integer (not a boolean) within [minimum, maximum]; None only with ``allow_none``."""
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) \
            or (minimum is not None and value < minimum) \
            or (maximum is not None and value > maximum):
        low = "" if minimum is None else minimum
        high = "" if maximum is None else maximum
        bounds = "" if minimum is None and maximum is None else f" {low}..{high}"
        raise ParameterError(f"{owner}.{name} must be an integer{bounds}, got {value!r}")


def check_choice(owner: str, name: str, value, choices) -> None:
    """One of ``choices`` (the message lists them)."""
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(
            f"{owner}.{name} must be one of {', '.join(choices)}, got {value!r}")


def check_flag(owner: str, name: str, value) -> None:
    """True or False."""
    if not isinstance(value, bool) and type(value).__name__ != "bool_":
        raise ParameterError(f"{owner}.{name} must be true or false, got {value!r}")


def number_tuple(owner: str, name: str, value, length: int, *,
                 positive: bool = False) -> tuple[float, ...]:
    """``length`` finite numbers (positive ones with ``positive``) as a tuple of floats."""
    try:
        items = tuple(value)
    except TypeError:
        items = None
    if items is None or len(items) != length or not all(
            not isinstance(v, bool) and isinstance(v, numbers.Real) and math.isfinite(v)
            and (v > 0 or not positive) for v in items):
        what = "positive" if positive else "finite"
        raise ParameterError(f"{owner}.{name} must be {length} {what} numbers, got {value!r}")
    return tuple(float(v) for v in items)
