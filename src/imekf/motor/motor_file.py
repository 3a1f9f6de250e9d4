"""Motor files (TOML) and the shipped presets.

Format (SI units; speed in rpm, voltage line-to-line rms, current rms)::

    [motor]
    name = "my-motor"
    source = "where the values come from"      # optional
    stator_resistance = 3.7        # ohm
    rotor_resistance = 2.1         # ohm, referred to the stator
    stator_inductance = 0.245      # H
    rotor_inductance = 0.224       # H
    magnetizing_inductance = 0.224 # H
    pole_pairs = 2
    inertia = 0.015                # kg m^2
    friction = 0.0                 # N m s / rad

    [motor.rated]
    power = 2200       # W
    voltage = 400      # V line-to-line rms
    current = 5.0      # A rms
    speed = 1438       # rpm
    frequency = 50     # Hz
    connection = "star"  # optional, "star" (default) or "delta"

Everywhere a motor is asked for, a preset name or a path to such a file is
accepted (:func:`load_motor`).
"""

from __future__ import annotations

import math
from pathlib import Path

from imekf.errors import InputDataError, ParameterError
from imekf.io.toml_file import (
    INTEGER,
    NUMBER,
    STRING,
    TABLE,
    check_keys,
    read_named_toml,
    read_toml,
    shipped_names,
    typed_values,
)
from imekf.motor.parameters import MotorParameters, RatedValues

MOTOR_KEYS = (
    "stator_resistance",
    "rotor_resistance",
    "stator_inductance",
    "rotor_inductance",
    "magnetizing_inductance",
    "pole_pairs",
    "inertia",
    "friction",
)
RATED_KEYS = ("power", "voltage", "current", "speed", "frequency")
_OPTIONAL_MOTOR_KEYS = ("name", "source", "rated")
_OPTIONAL_RATED_KEYS = ("connection",)


def preset_names() -> list[str]:
    """Names of the shipped motor presets."""
    return shipped_names("imekf.motor", "presets")


def motor_from_mapping(data: dict, where: str = "motor file") -> MotorParameters:
    """Build and validate a motor from a parsed TOML document (``{"motor": {...}}``).

    Every key is read with its type (:func:`imekf.io.toml_file.typed_values`):
    a boolean or a string is never taken as a number. Errors name the file
    (``where``), the table and the key; an unknown top-level table is an error,
    as in scenario files.
    """
    check_keys(data, ["motor"], where)
    if "motor" not in data:
        raise InputDataError(f"{where}: no [motor] table")
    kinds = {k: INTEGER if k == "pole_pairs" else NUMBER for k in MOTOR_KEYS}
    kinds.update(name=STRING, source=STRING, rated=TABLE)
    table = typed_values(data["motor"], kinds, f"{where} [motor]", required=MOTOR_KEYS)
    if "rated" not in table:
        raise InputDataError(f"{where}: no [motor.rated] table")
    rated_kinds = dict.fromkeys(RATED_KEYS, NUMBER)
    rated_kinds.update(connection=STRING)
    rated = typed_values(table.pop("rated"), rated_kinds, f"{where} [motor.rated]",
                         required=RATED_KEYS)
    try:
        rated_values = RatedValues(**rated)
        motor = MotorParameters(
            name=str(table.get("name", where)),
            source=str(table.get("source", where)),
            rated=rated_values,
            **{k: table[k] for k in MOTOR_KEYS},
        )
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    _check_derived(motor, where)
    return motor


_DERIVED = ("leakage_factor", "rotor_time_constant", "stator_time_constant",
            "transient_inductance", "rated_torque", "rated_slip", "rated_electrical_speed")


def _check_derived(motor: MotorParameters, where: str) -> None:
    """Refuse values whose derived quantities overflow (e.g. an inductance of 1e300 H)."""
    for name in _DERIVED:
        try:
            value = float(getattr(motor, name))
        except ArithmeticError:
            value = math.nan
        if not math.isfinite(value):
            raise ParameterError(
                f"{where} [motor]: the {name.replace('_', ' ')} derived from these values is "
                f"not a finite number; check the magnitudes (SI units: ohm, H, kg m^2, W, V, A)"
            )


def read_motor_file(path: str | Path) -> MotorParameters:
    """Read and validate a motor TOML file."""
    return motor_from_mapping(read_toml(path), where=str(path))


def load_motor(name_or_path: str | Path | MotorParameters) -> MotorParameters:
    """A motor from a preset name, a TOML path, or a MotorParameters (returned as is).

    Raises
    ------
    InputDataError
        For an unknown preset name (listing the presets) or a bad file.
    """
    if isinstance(name_or_path, MotorParameters):
        return name_or_path
    document, where, _ = read_named_toml(name_or_path, "imekf.motor", "presets", "motor")
    return motor_from_mapping(document, where)
