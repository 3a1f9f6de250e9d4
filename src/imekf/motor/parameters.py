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
SAT_INDUCTANCE = 8  # unsaturated magnetizing inductance L_M0 of the curve, H
SAT_COEFFICIENT = 9  # flux coefficient beta of the curve, 1/Wb (0: no saturation)
SAT_EXPONENT = 10  # exponent S of the curve
N_PACKED = 11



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


MAX_SATURATION_EXPONENT = 50.0
"""Largest exponent S of a saturation curve (above it the curve is a step for any flux)."""


@dataclass(frozen=True)
class SaturationCurve:
    """A saturable magnetizing inductance: L_M(psi) = L_M0 / (1 + (beta |psi|)^S).

    The form of motulator's saturated 2.2 kW example (there on the stator inductance
    of the Gamma model, after Qu, Ranta, Hinkkanen and Luomi, "Loss-minimizing flux
    level control of induction motor drives", IEEE Trans. Ind. Appl. 48(3), 2012).
    imekf applies it to the magnetizing inductance of the inverse-Gamma circuit
    (rotor leakage zero, L_r = L_m), as a function of the rotor flux magnitude
    psi = |psi_R|, which is that circuit's magnetizing flux (docs/model.md,
    "Magnetic saturation"). The magnetizing current psi / L_M(psi) =
    psi (1 + (beta psi)^S) / L_M0 rises with psi for any beta, S > 0, so the curve
    is a valid magnetization curve.

    Parameters
    ----------
    unsaturated_inductance : float
        L_M0, H: the inductance at zero flux.
    flux_coefficient : float
        beta, 1/Wb: 1/beta is the flux at which L_M has fallen to L_M0 / 2.
    exponent : float
        S, dimensionless, 1 to :data:`MAX_SATURATION_EXPONENT`: how sharp the knee is.
    """

    unsaturated_inductance: float
    flux_coefficient: float
    exponent: float

    def __post_init__(self) -> None:
        for name in ("unsaturated_inductance", "flux_coefficient", "exponent"):
            _check_finite_positive("motor.saturation", name, getattr(self, name))
        if not 1.0 <= self.exponent <= MAX_SATURATION_EXPONENT:
            raise ParameterError(
                f"motor.saturation.exponent must be between 1 and "
                f"{MAX_SATURATION_EXPONENT:g}, got {self.exponent!r}")

    def inductance(self, flux):
        """L_M at the flux magnitude ``flux`` (Wb, arrays too), H."""
        return self.unsaturated_inductance / (
            1.0 + (self.flux_coefficient * abs(flux)) ** self.exponent)

    def flux_at_inductance(self, inductance: float) -> float:
        """The flux magnitude (Wb) at which L_M equals ``inductance`` (H, below L_M0)."""
        ratio = self.unsaturated_inductance / inductance - 1.0
        if not ratio > 0.0:
            raise ParameterError(
                f"motor.saturation: an inductance of {inductance!r} H is not below the "
                f"unsaturated {self.unsaturated_inductance!r} H")
        return ratio ** (1.0 / self.exponent) / self.flux_coefficient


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
    saturation : SaturationCurve or None
        The saturation curve of the magnetizing inductance, or None (default:
        linear magnetics, every shipped preset but ``motulator-2.2kw-saturated``).
        Needs the inverse-Gamma circuit (``rotor_inductance`` equal to
        ``magnetizing_inductance``). With a curve, the plant and the
        saturation-aware estimator (``ekf-sat``) use L_M(|psi_r|) of the curve
        (with L_s = L_ls + L_M and L_r = L_M), while ``magnetizing_inductance``
        stays the constant value of everything without the curve (the
        constant-L_m estimators, the equivalent circuit); a file gives it as the
        curve's value at rated flux, what a no-load test at rated voltage measures.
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
    saturation: SaturationCurve | None = None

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
        if self.saturation is not None:
            if not isinstance(self.saturation, SaturationCurve):
                raise ParameterError("motor.saturation must be a SaturationCurve or None")
            if self.rotor_inductance != self.magnetizing_inductance:
                raise ParameterError(
                    "motor.saturation needs the inverse-Gamma circuit: rotor_inductance "
                    f"({self.rotor_inductance!r} H) must equal magnetizing_inductance "
                    f"({self.magnetizing_inductance!r} H); convert a T circuit with "
                    "L_M = Lm^2/Lr, L_sigma = sigma Ls, R_R = Rr (Lm/Lr)^2")
            if not self.saturation.unsaturated_inductance > self.magnetizing_inductance:
                raise ParameterError(
                    "motor.saturation.unsaturated_inductance "
                    f"({self.saturation.unsaturated_inductance!r} H) must exceed "
                    f"magnetizing_inductance ({self.magnetizing_inductance!r} H), the curve's "
                    "value at rated flux (every value of the curve is below L_M0)")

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
        """Parameters as a float64 array for compiled kernels (slots RS..SAT_EXPONENT;
        without a saturation curve SAT_COEFFICIENT is 0)."""
        packed = np.empty(N_PACKED)
        packed[RS] = self.stator_resistance
        packed[RR] = self.rotor_resistance
        packed[LS] = self.stator_inductance
        packed[LR] = self.rotor_inductance
        packed[LM] = self.magnetizing_inductance
        packed[POLE_PAIRS] = self.pole_pairs
        packed[INERTIA] = self.inertia
        packed[FRICTION] = self.friction
        curve = self.saturation
        packed[SAT_INDUCTANCE] = self.magnetizing_inductance if curve is None \
            else curve.unsaturated_inductance
        packed[SAT_COEFFICIENT] = 0.0 if curve is None else curve.flux_coefficient
        packed[SAT_EXPONENT] = 1.0 if curve is None else curve.exponent
        return packed

    def with_changes(self, **changes) -> MotorParameters:
        """A copy with some fields replaced (validated again)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        unknown = set(changes) - set(values)
        if unknown:
            raise ParameterError(f"unknown motor field(s): {', '.join(sorted(unknown))}")
        values.update(changes)
        return MotorParameters(**values)
