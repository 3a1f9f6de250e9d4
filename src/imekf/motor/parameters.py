"""Induction-motor parameters: the T-equivalent circuit referred to the stator.

The model, the derived quantities and the conventions are those of
``docs/model.md`` (not the paper's printed equations, which carry nine errors;
see ``docs/corrections.md``).

Compiled kernels take the parameters as one float64 array made by
:meth:`MotorParameters.pack`; the index constants below name its slots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from imekf.errors import ParameterError
from imekf.validation import check_number

# Slots of the packed parameter array (see MotorParameters.pack).
RS = 0  # stator resistance, ohm
RR = 1  # rotor resistance referred to the stator, ohm
LS = 2  # stator self inductance, H
LR = 3  # rotor self inductance, H
LM = 4  # magnetizing (mutual) inductance, H
POLE_PAIRS = 5  # number of pole pairs
INERTIA = 6  # rotor inertia, kg m^2
FRICTION = 7  # viscous friction coefficient, N m s / rad
N_PACKED = 8



def _check_finite_positive(owner: str, name: str, value: float, allow_zero: bool = False) -> None:
    check_number(owner, name, value, allow_zero=allow_zero)


@dataclass(frozen=True)
class RatedValues:
    """Nameplate (rated) values of an induction motor.

    Parameters
    ----------
    power : float
        Rated mechanical output power, W.
    voltage : float
        Rated line-to-line voltage, V rms.
    current : float
        Rated line current, A rms.
    speed : float
        Rated mechanical speed, rpm.
    frequency : float
        Rated supply frequency, Hz.
    connection : str
        Stator winding connection, ``"star"`` or ``"delta"``. The circuit
        parameters are per phase of the equivalent star.
    """

    power: float
    voltage: float
    current: float
    speed: float
    frequency: float
    connection: str = "star"

    def __post_init__(self) -> None:
        for name in ("power", "voltage", "current", "speed", "frequency"):
            _check_finite_positive("rated", name, getattr(self, name))
        if self.connection not in ("star", "delta"):
            raise ParameterError(
                f"rated.connection must be 'star' or 'delta', got {self.connection!r}"
            )

    @property
    def phase_voltage(self) -> float:
        """Phase voltage of the equivalent star, V rms (line voltage / sqrt 3)."""
        return self.voltage / math.sqrt(3.0)

    @property
    def torque(self) -> float:
        """Rated torque, N m (rated power / rated mechanical speed)."""
        return self.power / (self.speed * 2.0 * math.pi / 60.0)


@dataclass(frozen=True)
class MotorParameters:
    """Induction motor, T-equivalent circuit referred to the stator (SI units).

    Parameters
    ----------
    name : str
        A label for reports.
    stator_resistance : float
        R_s, ohm per phase.
    rotor_resistance : float
        R_r referred to the stator, ohm per phase.
    stator_inductance : float
        L_s = L_ls + L_m, H.
    rotor_inductance : float
        L_r = L_lr + L_m, H.
    magnetizing_inductance : float
        L_m, H; must be below both self inductances.
    pole_pairs : int
        p, number of pole pairs.
    inertia : float
        J, rotor (plus coupled load) inertia, kg m^2.
    friction : float
        B, viscous friction coefficient, N m s / rad (zero allowed).
    rated : RatedValues or None
        The nameplate, or None when it is not known (a motor file made by
        ``imekf identify`` without ``--rated``). The circuit is complete
        without it; what needs it (rated torque and speed, the nameplate
        check, the drive's nameplate-based defaults) raises
        :class:`~imekf.errors.ParameterError` naming what to give instead.
    source : str
        Where the values come from (printed in reports).
    """

    name: str
    stator_resistance: float
    rotor_resistance: float
    stator_inductance: float
    rotor_inductance: float
    magnetizing_inductance: float
    pole_pairs: int
    inertia: float
    friction: float
    rated: RatedValues | None = None
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        for name in (
            "stator_resistance",
            "rotor_resistance",
            "stator_inductance",
            "rotor_inductance",
            "magnetizing_inductance",
            "inertia",
        ):
            _check_finite_positive("motor", name, getattr(self, name))
        _check_finite_positive("motor", "friction", self.friction, allow_zero=True)
        p = self.pole_pairs
        if isinstance(p, bool) or not isinstance(p, (int, np.integer)) or p < 1:
            raise ParameterError(f"motor.pole_pairs must be a positive integer, got {p!r}")
        if not self.magnetizing_inductance < self.stator_inductance:
            raise ParameterError(
                "motor.magnetizing_inductance must be below stator_inductance "
                f"({self.magnetizing_inductance!r} >= {self.stator_inductance!r} H)"
            )
        if not self.magnetizing_inductance <= self.rotor_inductance:
            raise ParameterError(
                "motor.magnetizing_inductance must not exceed rotor_inductance "
                f"({self.magnetizing_inductance!r} > {self.rotor_inductance!r} H)"
            )
        if self.rated is not None and not isinstance(self.rated, RatedValues):
            raise ParameterError("motor.rated must be a RatedValues or None")

    @property
    def has_nameplate(self) -> bool:
        """True when the motor carries a nameplate (:attr:`rated` is not None)."""
        return self.rated is not None

    def nameplate(self, needed_for: str) -> RatedValues:
        """The nameplate, or a ParameterError saying what needs it.

        Parameters
        ----------
        needed_for : str
            What asks for it (for the message), e.g. ``"the rated torque"``.
        """
        if self.rated is None:
            raise ParameterError(
                f"motor {self.name!r} has no nameplate ([motor.rated] table): {needed_for} "
                "needs it; add one to the motor file (imekf identify --rated MOTOR copies one)"
            )
        return self.rated

    # Derived quantities (docs/model.md, "Parameters and derived constants") ----

    @property
    def leakage_factor(self) -> float:
        """sigma = 1 - L_m^2 / (L_s L_r), dimensionless."""
        return 1.0 - self.magnetizing_inductance**2 / (
            self.stator_inductance * self.rotor_inductance
        )

    @property
    def rotor_time_constant(self) -> float:
        """tau_r = L_r / R_r, s."""
        return self.rotor_inductance / self.rotor_resistance

    @property
    def stator_time_constant(self) -> float:
        """tau_s = L_s / R_s, s."""
        return self.stator_inductance / self.stator_resistance

    @property
    def transient_inductance(self) -> float:
        """sigma L_s, H (the inductance a fast current change sees)."""
        return self.leakage_factor * self.stator_inductance

    @property
    def stator_leakage_inductance(self) -> float:
        """L_ls = L_s - L_m, H."""
        return self.stator_inductance - self.magnetizing_inductance

    @property
    def rotor_leakage_inductance(self) -> float:
        """L_lr = L_r - L_m, H."""
        return self.rotor_inductance - self.magnetizing_inductance

    @property
    def rated_torque(self) -> float:
        """Rated torque from the nameplate, N m."""
        return self.nameplate("the rated torque").torque

    @property
    def synchronous_speed_rpm(self) -> float:
        """Synchronous speed at rated frequency, rpm."""
        return 60.0 * self.nameplate("the synchronous speed").frequency / self.pole_pairs

    @property
    def rated_slip(self) -> float:
        """Nameplate slip, dimensionless."""
        return 1.0 - self.nameplate("the rated slip").speed / self.synchronous_speed_rpm

    @property
    def rated_electrical_speed(self) -> float:
        """Rated rotor speed in electrical rad/s (omega_r = p omega_m)."""
        return (self.nameplate("the rated speed").speed * 2.0 * math.pi / 60.0
                * self.pole_pairs)

    def rpm_from_electrical(self, omega_r):
        """Mechanical rpm from electrical rad/s (works on arrays)."""
        return omega_r * 60.0 / (2.0 * math.pi * self.pole_pairs)

    def electrical_from_rpm(self, speed_rpm):
        """Electrical rad/s from mechanical rpm (works on arrays)."""
        return speed_rpm * 2.0 * math.pi * self.pole_pairs / 60.0

    def pack(self) -> np.ndarray:
        """Parameters as a float64 array for compiled kernels (slots RS..FRICTION)."""
        packed = np.empty(N_PACKED)
        packed[RS] = self.stator_resistance
        packed[RR] = self.rotor_resistance
        packed[LS] = self.stator_inductance
        packed[LR] = self.rotor_inductance
        packed[LM] = self.magnetizing_inductance
        packed[POLE_PAIRS] = self.pole_pairs
        packed[INERTIA] = self.inertia
        packed[FRICTION] = self.friction
        return packed

    def with_changes(self, **changes) -> MotorParameters:
        """A copy with some fields replaced (validated again)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        unknown = set(changes) - set(values)
        if unknown:
            raise ParameterError(f"unknown motor field(s): {', '.join(sorted(unknown))}")
        values.update(changes)
        return MotorParameters(**values)
