"""What a log's columns hold: the column map and scaling of a drive's own log.

A drive logs what it has: two phase currents, duty cycles (0 to 1, or timer compare
counts) with the DC-link voltage, in SI units, per unit of base values, or ADC counts
with a gain and an offset. A :class:`LogFormat` says, for each quantity
:func:`imekf.logs.reading.read_log` knows (:data:`QUANTITIES`), which column holds it and how
to scale it: value (SI) = scale * (logged - offset); unmapped quantities go by their own
names. In a TOML file, a ``[log]`` table (:func:`read_log_format`;
:func:`log_format_toml` writes one)::

    [log]
    adc_bits = 12            # counts of the currents within 0 .. 4095
    timer_period = 3750      # duty cycles logged as compare counts, 0 .. 3750
    dead_time = 2e-6         # s, taken out of the voltage of the duty cycles
    [log.columns]
    t = "time"
    i_a = { column = "IA", unit = "counts", scale = 0.00732, offset = 2048 }
    d_a = { column = "CMPA", unit = "counts" }

A count that is not whole or out of range, a duty cycle outside [0, 1] is refused naming
the file, the column and the row.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from imekf.errors import InputDataError
from imekf.io.toml_file import (
    INTEGER,
    NUMBER,
    STRING,
    TABLE,
    read_toml,
    typed_value,
    typed_values,
)

__all__ = ["COUNTS", "DUTY_QUANTITIES", "MAX_TIME_TOLERANCE", "PER_UNIT", "QUANTITIES",
           "VOLTAGE_ERROR_KEYS", "Channel", "LogFormat", "log_format_from_table",
           "log_format_toml", "logged_values", "read_log_format"]

QUANTITIES = {
    "t": "s", "u_alpha": "V", "u_beta": "V", "u_a": "V", "u_b": "V", "u_c": "V",
    "d_a": "1", "d_b": "1", "d_c": "1", "u_dc": "V",
    "i_alpha": "A", "i_beta": "A", "i_a": "A", "i_b": "A", "i_c": "A", "speed_rpm": "rpm",
}
"""The quantities a log may hold and their SI units (``1``: a duty cycle, 0 to 1)."""
DUTY_QUANTITIES = ("d_a", "d_b", "d_c")
"""Duty cycles: the share of the period each leg's upper switch is on, 0 to 1."""
PER_UNIT = "pu"
"""A channel's ``unit``: per unit of ``scale`` (or the table's ``voltage_base`` /
``current_base``)."""
COUNTS = "counts"
"""A channel's ``unit``: whole counts (ADC codes, timer compare values)."""
VOLTAGE_ERROR_KEYS = ("dead_time", "current_sign_band", "threshold_voltage",
                      "on_state_resistance")
"""Keys of ``[log]`` for the voltage of duty-cycle logs (s, A, V, ohm; see
:class:`imekf.inverter.reconstruction.VoltageErrors`)."""
MAX_TIME_TOLERANCE = 0.5
"""Largest relative jitter of the time steps accepted (``time_tolerance``)."""

_TABLE_KINDS = {"columns": TABLE, "time_unit": STRING, "time_tolerance": NUMBER,
                "adc_bits": INTEGER, "timer_period": NUMBER, "voltage_base": NUMBER,
                "current_base": NUMBER, **{key: NUMBER for key in VOLTAGE_ERROR_KEYS}}
_CHANNEL_KINDS = {"column": STRING, "scale": NUMBER, "offset": NUMBER, "unit": STRING}

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Channel:
    """Where a quantity is logged and how it is scaled: ``scale * (logged - offset)``.

    Parameters
    ----------
    quantity : str
        One of :data:`QUANTITIES`.
    column : str
        The column's name in the file.
    scale : float
        SI units per logged unit (1 for SI; the base value for per unit; the gain per
        count for counts); non-zero and finite.
    offset : float
        The logged value at zero (an ADC's mid-scale code), in logged units.
    unit : str
        The logged unit: the quantity's SI unit, :data:`PER_UNIT` or :data:`COUNTS`
        (whole numbers only).
    """

    quantity: str
    column: str
    scale: float = 1.0
    offset: float = 0.0
    unit: str = ""

    def __post_init__(self) -> None:
        if self.quantity not in QUANTITIES:
            raise InputDataError(f"log format: unknown quantity {self.quantity!r}; known: "
                                 + ", ".join(QUANTITIES))
        si = QUANTITIES[self.quantity]
        if not self.unit:
            object.__setattr__(self, "unit", si)
        if self.unit not in (si, PER_UNIT, COUNTS):
            raise InputDataError(f"log format: {self.quantity}.unit = {self.unit!r}: use "
                                 f"{si!r}, {PER_UNIT!r} or {COUNTS!r}")
        for name in ("scale", "offset"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise InputDataError(f"log format: {self.quantity}.{name} must be a finite "
                                     f"number, got {value!r}")
        if self.scale == 0.0:
            raise InputDataError(f"log format: {self.quantity}.scale must not be zero")
        if self.quantity == "t" and (self.scale != 1.0 or self.offset != 0.0
                                     or self.unit != "s"):
            raise InputDataError("log format: the time column takes no scale, offset or "
                                 "unit (give time_unit)")

    @property
    def identity(self) -> bool:
        """Whether the logged values are the SI values."""
        return self.scale == 1.0 and self.offset == 0.0


@dataclass(frozen=True)
class LogFormat:
    """A log's column map and scaling (see the module); validated when built.

    Parameters
    ----------
    channels : mapping of str to Channel
        By quantity; the quantities not in it are looked up by their own names.
    time_unit : str or None
        Unit of the time column (``read_log``'s ``time_unit``); None: not given.
    time_tolerance : float or None
        Relative jitter of the time steps accepted, 0 to :data:`MAX_TIME_TOLERANCE`;
        None: not given (``read_log``'s default).
    adc_bits : int or None
        Counts of a current or voltage channel must lie in 0 .. 2**adc_bits - 1.
    timer_period : float or None
        Compare counts of a full period: duty cycles logged in counts are divided by it
        and must lie in 0 .. timer_period.
    voltage_errors : mapping of str to float
        The given keys of :data:`VOLTAGE_ERROR_KEYS` (s, A, V, ohm).
    source : str
        Where the format was read from, for messages (``fmt.toml [log]``).
    """

    channels: Mapping[str, Channel] = field(default_factory=dict)
    time_unit: str | None = None
    time_tolerance: float | None = None
    adc_bits: int | None = None
    timer_period: float | None = None
    voltage_errors: Mapping[str, float] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        where = self.source or "log format"
        for quantity, channel in self.channels.items():
            if channel.quantity != quantity:
                raise InputDataError(f"{where}: channel of {channel.quantity!r} filed under "
                                     f"{quantity!r}")
        names = [c.column for c in self.channels.values()]
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise InputDataError(f"{where}: column {repeated[0]!r} is mapped to two "
                                 "quantities")
        if self.time_tolerance is not None and not (
                0.0 <= self.time_tolerance <= MAX_TIME_TOLERANCE):
            raise InputDataError(f"{where}: time_tolerance = {self.time_tolerance!r}: give 0 "
                                 f"to {MAX_TIME_TOLERANCE:g} (a share of the median step)")
        if self.adc_bits is not None and not 2 <= self.adc_bits <= 32:
            raise InputDataError(f"{where}: adc_bits = {self.adc_bits!r}: give 2 to 32")
        if self.timer_period is not None and not self.timer_period > 0:
            raise InputDataError(f"{where}: timer_period = {self.timer_period!r}: give a "
                                 "positive count")
        for quantity, channel in self.channels.items():
            if channel.unit == COUNTS and quantity in DUTY_QUANTITIES \
                    and self.timer_period is None and channel.scale == 1.0:
                raise InputDataError(f"{where}: {quantity} is logged in counts: give "
                                     "timer_period (the compare counts of a period) or its "
                                     "scale")

    def column(self, quantity: str) -> str:
        """The file's column of ``quantity`` (its own name when it is not mapped)."""
        channel = self.channels.get(quantity)
        return quantity if channel is None else channel.column

    def channel(self, quantity: str) -> Channel:
        """The channel of ``quantity`` (SI, by its own name, when it is not mapped)."""
        return self.channels.get(quantity) or Channel(quantity, quantity)

    def physical(self, quantity: str, raw: FloatArray, name: str, label: str,
                 where: Callable[[int], str]) -> FloatArray:
        """The SI values of column ``name`` of file ``label`` (``where(i)``: the row of
        index i), its counts and duty cycles checked."""
        channel = self.channel(quantity)
        prefix = f"{label}: column {name!r}"
        if channel.unit == COUNTS:
            refuse(raw != np.round(raw), prefix, where, lambda i: f"value {raw[i]:.10g} is not "
                   f"a whole count (the column's unit is {COUNTS!r})")
            top = (self.timer_period if quantity in DUTY_QUANTITIES
                   else None if self.adc_bits is None else 2.0 ** self.adc_bits - 1)
            what = "timer_period" if quantity in DUTY_QUANTITIES else f"adc_bits = {self.adc_bits}"
            if top is not None:
                refuse((raw < 0) | (raw > top), prefix, where, lambda i: f"count {raw[i]:.10g} "
                       f"is out of range 0 .. {top:g} ({what})")
        values = raw if channel.identity else channel.scale * (raw - channel.offset)
        if quantity in DUTY_QUANTITIES:
            refuse((values < 0.0) | (values > 1.0), prefix, where, lambda i: f"duty cycle "
                   f"{values[i]:.10g} is outside 0 .. 1 (a wrong scale or timer_period?)")
        if quantity == "u_dc":
            refuse(values <= 0.0, prefix, where,
                   lambda i: f"DC-link voltage {values[i]:.6g} V is not positive")
        return values

    def logged(self, quantity: str, values: FloatArray) -> np.ndarray:
        """The logged values of SI ``values`` (the inverse of :meth:`physical`; counts as
        int64)."""
        channel = self.channel(quantity)
        raw = values if channel.identity else values / channel.scale + channel.offset
        return np.rint(raw).astype(np.int64) if channel.unit == COUNTS else raw


def refuse(bad: np.ndarray, prefix: str, where: Callable[[int], str],
           reason: Callable[[int], str]) -> None:
    """Raise InputDataError ``"{prefix}, {where(i)}: {reason(i)}"`` at the first ``bad[i]``."""
    hits = np.flatnonzero(bad)
    if hits.size:
        i = int(hits[0])
        raise InputDataError(f"{prefix}, {where(i)}: {reason(i)}")


def _channel(quantity: str, value, where: str, table: Mapping) -> Channel:
    """A ``[log.columns]`` entry: a column name, or a table of column, scale, offset, unit."""
    if quantity not in QUANTITIES:
        raise InputDataError(f"{where}: unknown quantity {quantity!r}; known: "
                             + ", ".join(QUANTITIES))
    if isinstance(value, str):
        return Channel(quantity, value.strip())
    entry = typed_values(value, _CHANNEL_KINDS, f"{where}.{quantity}", required=("column",))
    unit = entry.get("unit", QUANTITIES[quantity])
    scale = entry.get("scale")
    if scale is None and unit == PER_UNIT:
        base = {"V": "voltage_base", "A": "current_base"}.get(QUANTITIES[quantity])
        if base is None or base not in table:
            raise InputDataError(f"{where}.{quantity}: unit \"pu\" needs scale (the base "
                                 f"value, {QUANTITIES[quantity]})"
                                 + (f" or [log] {base}" if base else ""))
        scale = table[base]
    if scale is None and unit == COUNTS and quantity in DUTY_QUANTITIES \
            and "timer_period" in table:
        scale = 1.0 / table["timer_period"]
    if scale is None and unit == COUNTS and quantity not in DUTY_QUANTITIES:
        raise InputDataError(f"{where}.{quantity}: unit \"counts\" needs scale (the "
                             f"{QUANTITIES[quantity]} per count)")
    try:
        return Channel(quantity, entry["column"].strip(), 1.0 if scale is None else scale,
                       entry.get("offset", 0.0), unit)
    except InputDataError as exc:
        raise InputDataError(f"{where}.{quantity}: {str(exc).split(': ', 1)[1]}") from None


def log_format_from_table(table, where: str) -> LogFormat:
    """A :class:`LogFormat` from a parsed ``[log]`` table (``where``: file and table)."""
    values = typed_values(table, _TABLE_KINDS, where)
    columns = values.pop("columns", {})
    if not isinstance(columns, dict):
        raise InputDataError(f"{where}: columns must be a table")
    channels = {}
    for quantity, value in columns.items():
        if not isinstance(value, (str, dict)):
            typed_value(value, STRING, f"{where}.columns", quantity)  # names the type
        channels[quantity] = _channel(quantity, value, f"{where}.columns", values)
    errors = {key: values.pop(key) for key in VOLTAGE_ERROR_KEYS if key in values}
    values.pop("voltage_base", None)
    values.pop("current_base", None)
    return LogFormat(channels=channels, voltage_errors=errors, source=where, **values)


def read_log_format(path) -> LogFormat:
    """The ``[log]`` table of a TOML file as a :class:`LogFormat`; InputDataError naming
    the file, table and key for no table, an unknown key or quantity, a value of the
    wrong type, a per-unit or counts channel without its scale."""
    document = read_toml(path)
    if "log" not in document:
        raise InputDataError(f"{path}: no [log] table (the column map of a log)")
    return log_format_from_table(document["log"], f"{path} [log]")


def logged_values(physical: Mapping[str, FloatArray], fmt: LogFormat) -> dict[str, np.ndarray]:
    """The columns of a log in ``fmt`` (name: logged values) from SI values by quantity."""
    return {fmt.column(q): (v if q == "t" else fmt.logged(q, v)) for q, v in physical.items()}


def log_format_toml(fmt: LogFormat, comment: str = "") -> str:
    """The ``[log]`` table that reads a log written in ``fmt`` back (TOML text)."""
    lines = [f"# {line}" for line in comment.splitlines()]
    lines.append("[log]")
    for key in ("time_unit", "time_tolerance", "adc_bits", "timer_period"):
        value = getattr(fmt, key)
        if value is not None:
            lines.append(f"{key} = {value!r}" if not isinstance(value, str)
                         else f'{key} = "{value}"')
    lines += [f"{key} = {value!r}" for key, value in fmt.voltage_errors.items()]
    lines.append("[log.columns]")
    for quantity, c in fmt.channels.items():
        lines.append(f'{quantity} = {{ column = "{c.column}", unit = "{c.unit}", '
                     f"scale = {c.scale!r}, offset = {c.offset!r} }}")
    return "\n".join(lines) + "\n"
