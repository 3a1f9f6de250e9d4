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

    [motor.rated]      # optional: the nameplate
    power = 2200       # W
    voltage = 400      # V line-to-line rms
    current = 5.0      # A rms
    speed = 1438       # rpm
    frequency = 50     # Hz
    connection = "star"  # optional, "star" (default) or "delta"

    [motor.saturation]  # optional: a saturable magnetizing inductance (off without it)
    unsaturated_inductance = 0.30  # H, L_M0
    flux_coefficient = 0.9         # 1/Wb, beta
    exponent = 7                   # S: L_M(psi) = L_M0 / (1 + (beta |psi_r|)^S)

The ``[motor.saturation]`` table needs the inverse-Gamma circuit
(``rotor_inductance`` = ``magnetizing_inductance``); ``magnetizing_inductance`` is then
the constant value of what does not use the curve (give the curve's value at rated
flux); see :class:`imekf.motor.parameters.SaturationCurve` and docs/model.md,
"Magnetic saturation".

The ``[motor.rated]`` table is optional: the circuit is complete without it
(``imekf identify`` writes none unless given ``--rated``). Without it
``imekf motor`` skips the nameplate check, ``estimate`` and ``identify`` work
as with one, and a simulated drive needs the settings otherwise derived from
the nameplate (see :meth:`imekf.simulation.drive.DriveConfig.resolve`).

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
    shipped_names,
    typed_values,
)
from imekf.motor.parameters import MotorParameters, RatedValues, SaturationCurve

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
SATURATION_KEYS = ("unsaturated_inductance", "flux_coefficient", "exponent")


def preset_names() -> list[str]:
    """Names of the shipped motor presets."""
    return shipped_names("imekf.motor", "presets")


def preset_path(name: str) -> Path:
    """Where a shipped preset's file is (to copy and edit as a motor file of one's own)."""
    from importlib import resources

    return Path(str(resources.files("imekf.motor") / "presets" / f"{name}.toml"))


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
    kinds.update(name=STRING, source=STRING, rated=TABLE, saturation=TABLE)
    table = typed_values(data["motor"], kinds, f"{where} [motor]", required=MOTOR_KEYS)
    rated = None
    if "rated" in table:  # optional: a motor without a nameplate (e.g. identified)
        rated_kinds = dict.fromkeys(RATED_KEYS, NUMBER)
        rated_kinds.update(connection=STRING)
        rated = typed_values(table.pop("rated"), rated_kinds, f"{where} [motor.rated]",
                             required=RATED_KEYS)
    curve = None
    if "saturation" in table:  # optional: a saturable magnetizing inductance
        values = typed_values(table.pop("saturation"), dict.fromkeys(SATURATION_KEYS, NUMBER),
                              f"{where} [motor.saturation]", required=SATURATION_KEYS)
        try:
            curve = SaturationCurve(**values)
        except ParameterError as exc:
            raise ParameterError(f"{where} [motor.saturation]: {exc}") from None
    try:
        rated_values = None if rated is None else RatedValues(**rated)
        motor = MotorParameters(
            name=str(table.get("name", where)),
            source=str(table.get("source", where)),
            rated=rated_values,
            saturation=curve,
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
        if name.startswith("rated") and not motor.has_nameplate:
            continue
        try:
            value = float(getattr(motor, name))
        except ArithmeticError:
            value = math.nan
        if not math.isfinite(value):
            raise ParameterError(
                f"{where} [motor]: the {name.replace('_', ' ')} derived from these values is "
                f"not a finite number; check the magnitudes (SI units: ohm, H, kg m^2, W, V, A)"
            )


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


def _toml_string(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ")
    return f'"{escaped}"'


def motor_to_toml(motor: MotorParameters, header: str = "",
                  comments: dict[str, str] | None = None) -> str:
    """A motor file's text (the format above) for ``motor``, readable by :func:`load_motor`.

    Parameters
    ----------
    motor : MotorParameters
        The motor; its ``[motor.rated]`` table is written only if it has a nameplate.
    header : str
        Comment lines for the top of the file (``# `` is added).
    comments : dict of str to str, optional
        End-of-line comments by motor key (units are added by default).
    """
    units = {"stator_resistance": "ohm", "rotor_resistance": "ohm, referred to the stator",
             "stator_inductance": "H", "rotor_inductance": "H",
             "magnetizing_inductance": "H", "inertia": "kg m^2", "friction": "N m s/rad"}
    comments = {} if comments is None else comments
    lines = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    lines += ["[motor]", f"name = {_toml_string(motor.name)}",
              f"source = {_toml_string(motor.source)}"]
    for key in MOTOR_KEYS:
        value = getattr(motor, key)
        text = f"{key} = {value}" if key == "pole_pairs" else f"{key} = {float(value)!r}"
        note = comments.get(key, units.get(key, ""))
        lines.append(f"{text:40} # {note}" if note else text)
    if motor.rated is not None:
        r = motor.rated
        lines += ["", "[motor.rated]", f"power = {float(r.power)!r}  # W",
                  f"voltage = {float(r.voltage)!r}  # V line-to-line rms",
                  f"current = {float(r.current)!r}  # A rms", f"speed = {float(r.speed)!r}  # rpm",
                  f"frequency = {float(r.frequency)!r}  # Hz",
                  f"connection = {_toml_string(r.connection)}"]
    if motor.saturation is not None:
        c = motor.saturation
        lines += ["", "[motor.saturation]",
                  f"unsaturated_inductance = {float(c.unsaturated_inductance)!r}  # H",
                  f"flux_coefficient = {float(c.flux_coefficient)!r}  # 1/Wb",
                  f"exponent = {float(c.exponent)!r}"]
    return "\n".join(lines) + "\n"
