"""The four electrical parameters the terminals determine, and the leakage split.

Stator voltage and current determine only four electrical parameters of the
five of the T circuit (Rs, Rr, Ls, Lr, Lm): scaling the rotor quantities by
any factor a (Lm -> a Lm, Lr -> a^2 Lr, Rr -> a^2 Rr) leaves the terminal
behaviour unchanged. The inverse-Gamma circuit fixes a by putting all the
leakage on the stator side; its parameters are unique:

    R_s,   L_sigma = sigma L_s,   L_M = L_m^2 / L_r,   R_R = R_r (L_m / L_r)^2

(so L_s = L_sigma + L_M and tau_r = L_r / R_r = L_M / R_R). The motor file
holds a T circuit, so a leakage split must be chosen (:data:`LEAKAGE_SPLITS`):

``"equal"`` (default, :data:`DEFAULT_LEAKAGE_SPLIT`)
    L_ls = L_lr (the usual assumption of IEEE Std 112 for design A/B
    machines, and the convention of the paper's and the Simscape motor):
    L_r = L_s, L_m = sqrt(L_M L_s), R_r = R_R (L_s / L_m)^2.
``"inverse-gamma"``
    L_lr = 0: L_r = L_m = L_M, R_r = R_R (motulator's convention).

Every split gives the same currents for the same voltages; only the rotor
flux the EKF reports is scaled (by L_m / L_r relative to the inverse-Gamma flux).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from imekf.errors import ParameterError
from imekf.motor.parameters import MotorParameters, RatedValues

LEAKAGE_SPLITS = ("equal", "inverse-gamma")
"""Accepted leakage splits (see the module docstring)."""
DEFAULT_LEAKAGE_SPLIT = "equal"
"""L_ls = L_lr: the split of IEEE Std 112 when nothing else is known."""
CONFIDENCE = 0.95
"""Level of the confidence intervals (normal approximation: +- 1.96 standard errors)."""
Z_95 = 1.959963984540054
"""Two-sided 95 % quantile of the standard normal distribution."""
POORLY_CONDITIONED = 0.10
"""Relative half-width of a 95 % interval above which an estimate is reported as
poorly determined (10 %)."""


@dataclass(frozen=True)
class Estimate:
    """An identified quantity with its 95 % confidence interval.

    Parameters
    ----------
    value : float
        The estimate, SI unit of the quantity.
    half_width : float
        Half-width of the 95 % confidence interval, same unit (inf if the fit
        cannot determine the quantity).
    unit : str
        SI unit, for reports.
    """

    value: float
    half_width: float
    unit: str = ""

    def __post_init__(self) -> None:
        if not math.isfinite(self.value):
            raise ParameterError(f"estimate value must be finite, got {self.value!r}")
        if math.isnan(self.half_width) or self.half_width < 0:
            object.__setattr__(self, "half_width", math.inf)

    @property
    def relative_half_width(self) -> float:
        """Half-width divided by |value| (inf for a zero value)."""
        return self.half_width / abs(self.value) if self.value else math.inf

    @property
    def well_determined(self) -> bool:
        """True when the relative half-width is below :data:`POORLY_CONDITIONED`."""
        return self.relative_half_width <= POORLY_CONDITIONED


@dataclass(frozen=True)
class InverseGamma:
    """Inverse-Gamma circuit parameters (SI units), the set the terminals determine.

    Parameters
    ----------
    stator_resistance : float
        R_s, ohm.
    rotor_resistance : float
        R_R = R_r (L_m / L_r)^2, ohm.
    leakage_inductance : float
        L_sigma = sigma L_s, H (the transient inductance).
    magnetizing_inductance : float
        L_M = L_m^2 / L_r, H.
    """

    stator_resistance: float
    rotor_resistance: float
    leakage_inductance: float
    magnetizing_inductance: float

    def __post_init__(self) -> None:
        for name in ("stator_resistance", "rotor_resistance", "leakage_inductance",
                     "magnetizing_inductance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f"inverse-Gamma {name} must be positive, got {value!r}")

    @property
    def stator_inductance(self) -> float:
        """L_s = L_sigma + L_M, H."""
        return self.leakage_inductance + self.magnetizing_inductance

    @property
    def rotor_time_constant(self) -> float:
        """tau_r = L_M / R_R, s."""
        return self.magnetizing_inductance / self.rotor_resistance

    @classmethod
    def from_motor(cls, motor: MotorParameters) -> InverseGamma:
        """The inverse-Gamma parameters of a T-circuit motor."""
        k = motor.magnetizing_inductance / motor.rotor_inductance
        return cls(
            stator_resistance=motor.stator_resistance,
            rotor_resistance=motor.rotor_resistance * k * k,
            leakage_inductance=motor.transient_inductance,
            magnetizing_inductance=motor.magnetizing_inductance * k,
        )

    def t_circuit(self, split: str = DEFAULT_LEAKAGE_SPLIT) -> dict[str, float]:
        """T-circuit values (motor-file keys, SI) for a leakage split.

        Parameters
        ----------
        split : str
            One of :data:`LEAKAGE_SPLITS`.
        """
        ls = self.stator_inductance
        if split == "inverse-gamma":
            lm = self.magnetizing_inductance
            lr = lm
            rr = self.rotor_resistance
        elif split == "equal":
            lm = math.sqrt(self.magnetizing_inductance * ls)
            lr = ls
            rr = self.rotor_resistance * (ls / lm) ** 2
        else:
            raise ParameterError(
                f"leakage split must be one of {', '.join(LEAKAGE_SPLITS)}, got {split!r}"
            )
        return {
            "stator_resistance": self.stator_resistance,
            "rotor_resistance": rr,
            "stator_inductance": ls,
            "rotor_inductance": lr,
            "magnetizing_inductance": lm,
        }

    def motor(self, name: str, pole_pairs: int, inertia: float, friction: float = 0.0,
              split: str = DEFAULT_LEAKAGE_SPLIT, rated: RatedValues | None = None,
              source: str = "") -> MotorParameters:
        """A :class:`MotorParameters` with these parameters and a leakage split."""
        return MotorParameters(name=name, pole_pairs=pole_pairs, inertia=inertia,
                               friction=friction, rated=rated, source=source,
                               **self.t_circuit(split))


SPLIT_DESCRIPTIONS = {
    "equal": "L_ls = L_lr (L_r = L_s, L_m = sqrt(L_M L_s), R_r = R_R (L_s/L_m)^2)",
    "inverse-gamma": "L_lr = 0 (L_r = L_m = L_M, R_r = R_R)",
}
"""One line per split, printed with the result."""
