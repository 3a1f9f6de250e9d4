"""Sinusoidal steady state from the per-phase T-equivalent circuit.

Independent of the dynamic model in :mod:`imekf.motor.model`: this is the
textbook circuit (stator resistance and leakage in series with the
magnetizing branch in parallel with the rotor leakage and R_r / s), and the
tests check the dynamic model against it.

All quantities are per phase of the equivalent star and rms, except where a
name says otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imekf.motor.parameters import MotorParameters


@dataclass(frozen=True)
class OperatingPoint:
    """Steady state at one slip.

    Attributes
    ----------
    slip : float
        s = (omega_s - omega_r) / omega_s.
    speed_rpm : float
        Mechanical speed, rpm.
    stator_current : complex
        Stator phase current phasor, A rms (phase voltage on the real axis).
    rotor_current : complex
        Rotor current referred to the stator, A rms.
    torque : float
        Electromagnetic torque, N m.
    power_factor : float
        cos(phi) of the stator.
    input_power : float
        Electrical input, W (three phases).
    air_gap_power : float
        W.
    mechanical_power : float
        Electromagnetic torque times mechanical speed, W.
    copper_losses : float
        Stator plus rotor copper losses, W.
    rotor_flux_rms : float
        Rotor flux linkage magnitude, Wb rms per phase
        (alpha-beta magnitude is sqrt(2) times this).
    """

    slip: float
    speed_rpm: float
    stator_current: complex
    rotor_current: complex
    torque: float
    power_factor: float
    input_power: float
    air_gap_power: float
    mechanical_power: float
    copper_losses: float
    rotor_flux_rms: float

    @property
    def stator_current_rms(self) -> float:
        """|I_s|, A rms."""
        return abs(self.stator_current)

    @property
    def efficiency(self) -> float:
        """Mechanical (electromagnetic) power over input power (copper losses only)."""
        return self.mechanical_power / self.input_power if self.input_power > 0 else float("nan")


def operating_point(
    motor: MotorParameters,
    slip: float,
    phase_voltage: float | None = None,
    frequency: float | None = None,
) -> OperatingPoint:
    """Solve the equivalent circuit at a slip.

    Parameters
    ----------
    motor : MotorParameters
        The motor.
    slip : float
        Slip s (0 = synchronous, 1 = standstill, negative = generating).
    phase_voltage : float, optional
        Phase voltage, V rms; rated by default.
    frequency : float, optional
        Supply frequency, Hz; rated by default.
    """
    if phase_voltage is None or frequency is None:
        rated = motor.nameplate("the rated voltage and frequency of the circuit")
    v = rated.phase_voltage if phase_voltage is None else phase_voltage
    f = rated.frequency if frequency is None else frequency
    w_s = 2.0 * math.pi * f
    z_stator = motor.stator_resistance + 1j * w_s * motor.stator_leakage_inductance
    z_mag = 1j * w_s * motor.magnetizing_inductance
    if slip == 0.0:
        z_total = z_stator + z_mag
        i_s = v / z_total
        i_r = 0.0j
    else:
        z_rotor = motor.rotor_resistance / slip + 1j * w_s * motor.rotor_leakage_inductance
        z_total = z_stator + z_mag * z_rotor / (z_mag + z_rotor)
        i_s = v / z_total
        i_r = i_s * z_mag / (z_mag + z_rotor)
    p = motor.pole_pairs
    air_gap = 3.0 * abs(i_r) ** 2 * motor.rotor_resistance / slip if slip != 0.0 else 0.0
    torque = air_gap * p / w_s
    # rotor flux linkage psi_r = Lm I_s + Lr I_r' with I_r' the current into the rotor branch
    # (the circuit's i_r flows out of the magnetizing node into the rotor, hence the sign)
    psi_r = motor.magnetizing_inductance * (i_s - i_r) - motor.rotor_leakage_inductance * i_r
    input_power = 3.0 * (v * i_s.conjugate()).real
    copper = 3.0 * (motor.stator_resistance * abs(i_s) ** 2
                    + motor.rotor_resistance * abs(i_r) ** 2)
    return OperatingPoint(
        slip=slip,
        speed_rpm=(1.0 - slip) * 60.0 * f / p,
        stator_current=complex(i_s),
        rotor_current=complex(i_r),
        torque=torque,
        power_factor=math.cos(np.angle(z_total)),
        input_power=input_power,
        air_gap_power=air_gap,
        mechanical_power=air_gap * (1.0 - slip),
        copper_losses=copper,
        rotor_flux_rms=abs(psi_r),
    )


def operating_point_at_speed(
    motor: MotorParameters,
    speed_rpm: float,
    phase_voltage: float | None = None,
    frequency: float | None = None,
) -> OperatingPoint:
    """:func:`operating_point` at a mechanical speed (rpm) instead of a slip."""
    f = motor.nameplate("the rated frequency").frequency if frequency is None else frequency
    synchronous = 60.0 * f / motor.pole_pairs
    return operating_point(motor, 1.0 - speed_rpm / synchronous, phase_voltage, frequency)


def torque_speed_curve(
    motor: MotorParameters,
    speeds_rpm: np.ndarray | None = None,
    phase_voltage: float | None = None,
    frequency: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Torque and current against speed at fixed voltage and frequency.

    Returns
    -------
    speeds_rpm : ndarray
        Mechanical speed, rpm (default: standstill to synchronous, 400 points).
    torque : ndarray
        N m.
    current : ndarray
        Stator current, A rms.
    """
    f = motor.nameplate("the rated frequency").frequency if frequency is None else frequency
    synchronous = 60.0 * f / motor.pole_pairs
    if speeds_rpm is None:
        speeds_rpm = np.linspace(0.0, synchronous, 400)
    points = [operating_point_at_speed(motor, s, phase_voltage, f) for s in speeds_rpm]
    return (
        np.asarray(speeds_rpm, dtype=float),
        np.array([pt.torque for pt in points]),
        np.array([pt.stator_current_rms for pt in points]),
    )


def breakdown_slip(
    motor: MotorParameters, frequency: float | None = None
) -> float:
    """Slip of maximum motoring torque of the equivalent circuit, in closed form.

    Seen from the rotor branch, the stator and magnetizing branches are the
    Thevenin impedance Z_th = j X_m (R_s + j X_ls) / (R_s + j (X_ls + X_m)); the
    air-gap power 3 |V_th|^2 (R_r/s) / |Z_th + j X_lr + R_r/s|^2 is largest when
    R_r/s = |Z_th + j X_lr| (maximum power transfer to a resistive load), so
    s_max = R_r / |Z_th + j X_lr|. Independent of the voltage. (Before, a numerical
    search with scipy's bounded minimizer; the test holds the two together.)

    Parameters
    ----------
    motor : MotorParameters
        The motor.
    frequency : float, optional
        Supply frequency, Hz; rated by default.
    """
    f = motor.nameplate("the rated frequency").frequency if frequency is None else frequency
    w_s = 2.0 * math.pi * f
    z_stator = motor.stator_resistance + 1j * w_s * motor.stator_leakage_inductance
    z_mag = 1j * w_s * motor.magnetizing_inductance
    z_th = z_mag * z_stator / (z_mag + z_stator)
    return motor.rotor_resistance / abs(z_th + 1j * w_s * motor.rotor_leakage_inductance)


def breakdown_point(
    motor: MotorParameters, phase_voltage: float | None = None, frequency: float | None = None
) -> OperatingPoint:
    """The motoring operating point of maximum torque (pull-out, breakdown):
    :func:`operating_point` at :func:`breakdown_slip`."""
    return operating_point(motor, breakdown_slip(motor, frequency), phase_voltage, frequency)


def slip_for_torque(
    motor: MotorParameters,
    torque: float,
    phase_voltage: float | None = None,
    frequency: float | None = None,
) -> float | None:
    """The stable (low) slip at which the motor gives ``torque`` (N m), or None
    when that exceeds the breakdown torque."""
    peak = breakdown_point(motor, phase_voltage, frequency)
    if torque > peak.torque:
        return None
    lo, hi = 0.0, peak.slip
    for _ in range(200):  # bisection: torque rises monotonically with slip below breakdown
        mid = 0.5 * (lo + hi)
        if operating_point(motor, mid, phase_voltage, frequency).torque < torque:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class ConsistencyReport:
    """The motor's parameters checked against its own nameplate at rated voltage.

    Attributes
    ----------
    at_rated_speed : OperatingPoint
        Circuit solution at the nameplate speed.
    at_rated_torque : OperatingPoint or None
        Circuit solution where the torque equals rated torque (None if it never does).
    breakdown : OperatingPoint
        Maximum-torque point.
    no_load_current : float
        Stator current at synchronous speed, A rms.
    rated_torque : float
        Nameplate torque, N m.
    warnings : tuple of str
        Plain-language findings (empty when the set is consistent).
    """

    at_rated_speed: OperatingPoint
    at_rated_torque: OperatingPoint | None
    breakdown: OperatingPoint
    no_load_current: float
    rated_torque: float
    warnings: tuple[str, ...]

    @property
    def can_carry_rated_torque(self) -> bool:
        return self.breakdown.torque >= self.rated_torque


CURRENT_TOLERANCE = 0.25
"""Relative mismatch of the circuit's current at rated torque vs the nameplate
current above which the report warns."""
TORQUE_TOLERANCE = 0.25
"""Relative mismatch of the circuit's torque at rated speed vs rated torque
above which the report warns."""


def consistency_report(motor: MotorParameters) -> ConsistencyReport:
    """Check the circuit parameters against the nameplate (rated voltage, frequency).

    Raises
    ------
    ParameterError
        If the motor has no nameplate (``motor.rated`` is None).
    """
    motor.nameplate("the nameplate check")
    rated_torque = motor.rated_torque
    at_speed = operating_point_at_speed(motor, motor.rated.speed)
    breakdown = breakdown_point(motor)
    no_load = operating_point(motor, 0.0).stator_current_rms
    slip = slip_for_torque(motor, rated_torque)
    at_torque = None if slip is None else operating_point(motor, slip)
    warnings = []
    if breakdown.torque < rated_torque:
        warnings.append(
            f"cannot carry rated torque: breakdown torque {breakdown.torque:.2f} N m at "
            f"{breakdown.speed_rpm:.0f} rpm is below the rated {rated_torque:.2f} N m "
            f"at rated voltage; use it for no-load work only"
        )
    elif breakdown.torque < 1.5 * rated_torque:
        warnings.append(
            f"small overload margin: breakdown torque {breakdown.torque:.2f} N m is only "
            f"{breakdown.torque / rated_torque:.2f} x rated"
        )
    if abs(at_speed.torque - rated_torque) > TORQUE_TOLERANCE * rated_torque:
        warnings.append(
            f"torque at rated speed {motor.rated.speed:.0f} rpm is {at_speed.torque:.2f} N m, "
            f"not the rated {rated_torque:.2f} N m"
        )
    if at_torque is not None:
        mismatch = at_torque.stator_current_rms / motor.rated.current - 1.0
        if abs(mismatch) > CURRENT_TOLERANCE:
            warnings.append(
                f"current at rated torque is {at_torque.stator_current_rms:.2f} A, "
                f"{100 * mismatch:+.0f} % from the nameplate {motor.rated.current:.2f} A"
            )
        if abs(at_torque.speed_rpm - motor.rated.speed) > 0.5 * (
            motor.synchronous_speed_rpm - motor.rated.speed
        ):
            warnings.append(
                f"rated torque is reached at {at_torque.speed_rpm:.0f} rpm, "
                f"not the nameplate {motor.rated.speed:.0f} rpm"
            )
    return ConsistencyReport(
        at_rated_speed=at_speed,
        at_rated_torque=at_torque,
        breakdown=breakdown,
        no_load_current=no_load,
        rated_torque=rated_torque,
        warnings=tuple(warnings),
    )
