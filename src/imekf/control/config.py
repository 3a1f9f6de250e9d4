"""The controller's settings as a drive engineer sets them up: :class:`ControllerConfig`
(the control loops and the flux they hold) and :class:`LimitsConfig` (what bounds the
torque and current, and the protection that ends a run).

The two groups are the two parameter menus of a drive: the loops are tuned (bandwidths,
speed-controller form, flux reference and its build-up, field weakening), the limits are
set from the motor's and the inverter's ratings (torque, current, breakdown slip, trips).
Checks that need another group's setting (the injection against the current limit or
the sample rate) are in :class:`imekf.simulation.drive.DriveConfig`. The defaults left
as None come from the motor (:meth:`imekf.simulation.drive.DriveConfig.resolve`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from imekf.errors import ParameterError
from imekf.motor.parameters import MotorParameters
from imekf.validation import check_choice, check_flag, check_number

SPEED_CONTROLLERS = ("ip", "2dof")
"""Speed-controller forms: ``"ip"`` (proportional part on the measurement only,
reference gain 0) and ``"2dof"`` (motulator's 2DOF PI, reference gain alpha_s J)."""

DEFAULT_CURRENT_BANDWIDTH = 2.0 * math.pi * 200.0
"""rad/s (200 Hz): four times the rated 50 Hz and 1/50 of the sampling rate.
The DSP's delay of 1.5 T costs 1.5 T alpha_c = 11 degrees of the loop's 90, so
the phase margin is 79 degrees. Not higher because kp = alpha_c sigma L_s puts
current-sensor noise on the voltage: 279 V/A on the paper's motor (sigma L_s
= 0.22 H), so 0.02 A of noise is about 6 V, against the 14 V of headroom at
1500 rpm (26 V/A on the motulator machine)."""
DEFAULT_SPEED_BANDWIDTH = 2.0 * math.pi * 5.0
"""rad/s (5 Hz): critically damped speed loop, within 2 % of a step after
5.83 / alpha_s = 0.19 s; slow enough for the EKF speed estimate, whose noise the
loop would otherwise amplify; ratio 80 to the current loop."""
DEFAULT_VOLTAGE_UTILISATION = 0.95
"""k_u of field weakening: i_d* is lowered when the current PIs ask for more than
k_u x the voltage limit (the SVM linear-range radius, or the hexagon with
overmodulation). 0.95 is motulator's default: it keeps 5 % of the voltage for the
current PIs, so that the currents still follow their references in field weakening
(measured on the field-weakening scenario: with k_u = 1 the PIs sit on the limit and
i_d is 1.81 A for a 1.73 A reference; with 0.95 both are 1.671 A)."""
DEFAULT_FLUX_MARGIN = 0.95
"""Flux reference = this x the no-load rotor flux at rated voltage and frequency.
5 % below rated flux leaves voltage room for the current controllers: at
1500 rpm the paper's motor needs about 297 V at 0.82 Wb of the 310 V that the
default 537 V link allows (the full 0.86 Wb would need 310 V), and the
motulator machine carries rated torque at 1400 rpm with about 322 V of 327 V."""
DEFAULT_FLUX_RAMP_TIME = 0.3
"""s. With the forcing term the d current during the ramp is
(psi* + tau_r psi_ref / t_ramp) / L_m, at most 5.9 A on the paper's motor
(tau_r 1.43 s), within its 9.5 A limit (5.5 A of 10.6 A on the motulator
machine)."""
DEFAULT_MAGNETIZING_TIME = 0.4
"""s: the flux ramp plus 0.1 s for the current step at the ramp's end and the
EKF's flux estimate to settle."""
DEFAULT_FLUX_INJECTION_FREQUENCY = 5.0
"""Frequency of the flux-reference ripple, Hz (``ControllerConfig.flux_injection_frequency``):
a few times the rotor's corner frequency 1 / (2 pi tau_r) (1.5 Hz nominal, 2.2 Hz hot
on motulator-2.2kw), where the flux ripple is already attenuated (less torque-current
compensation, less loss) and the rotor time constant still shows in the flux's phase;
measured against 0.5 to 20 Hz in docs/compare.md ("The warm motor")."""

TORQUE_LIMIT_FACTOR = 2.0
"""Torque limit = this x rated torque (the usual short-time overload of a
standard drive). The paper's motor cannot produce it (breakdown about 5 N m,
docs/motors.md): there the current and voltage limits bind first."""
DEFAULT_BREAKDOWN_FACTOR = 1.0
"""Fraction of the breakdown point the q current may reach at the present flux
estimate and d reference, |i_q*| <= factor (psi_R / L_sigma + i_d*) (the stator flux
at most 45 deg ahead of the rotor flux; in steady state the breakdown slip
R_r / (sigma L_r); :func:`imekf.control.foc.breakdown_current`, motulator's
current-vector limit). 1 never binds in normal operation of a magnetised motor (rated
slip is a small fraction of it) and holds the torque demand to what the fluxes can
carry while the rotor flux builds; 0 switches the limit off."""
CURRENT_LIMIT_FACTOR = 1.5
"""Current limit = this x rated peak current (the usual 150 % overload of an
inverter rating)."""
OVERCURRENT_TRIP_FACTOR = 2.2
"""Overcurrent trip = this x rated peak current (a measured phase current above it ends
the run with a named fault): above the 1.5 x current limit and its transients, below
the 2.5 x range of the ADC that must see it (drives trip at about 2 to 2.5 x rated)."""
OVERSPEED_TRIP_FACTOR = 1.25
"""Overspeed trip = this x the larger of rated speed and the run's largest speed
reference, applied to the controller's output frequency (all a sensorless drive knows
of its speed; slip included): drives set it 10 to 50 % above the top speed."""

CONTROLLER = "drive.controller"
LIMITS = "drive.limits"
"""How messages name these settings (the scenario tables ``[drive.controller]`` and
``[drive.limits]``)."""


def default_field_weakening_gain(motor: MotorParameters) -> float:
    """k_fw = 2 R_R / (omega_nom L_sigma^2), A/(V s): motulator's default
    (R_R = R_r (L_m/L_r)^2, L_sigma = sigma L_s, omega_nom the rated angular frequency)."""
    r_big = motor.rotor_resistance * (motor.magnetizing_inductance / motor.rotor_inductance) ** 2
    omega_nom = 2.0 * math.pi * motor.rated.frequency
    return 2.0 * r_big / (omega_nom * motor.transient_inductance ** 2)


@dataclass(frozen=True)
class ControllerConfig:
    """The control loops: current and speed PIs, the flux they hold, field weakening and
    the flux-reference injection (SI units; validated when built).

    Parameters
    ----------
    current_bandwidth : float
        alpha_c, rad/s (:data:`DEFAULT_CURRENT_BANDWIDTH`); gains
        kp = alpha_c sigma L_s, ki = alpha_c R_sigma.
    speed_bandwidth : float or None
        alpha_s, rad/s; gains kp = 2 alpha_s J, ki = alpha_s^2 J. None (default):
        :data:`DEFAULT_SPEED_BANDWIDTH`, filled in by
        :meth:`imekf.simulation.drive.DriveConfig.resolve`, unless the gains are given.
    speed_kp, speed_ki : float or None
        The speed PI's gains given directly instead of by ``speed_bandwidth`` (both or
        neither; not with ``speed_bandwidth``): k_p in N m s/rad (N m per mechanical
        rad/s), k_i in N m/rad (N m per mechanical rad), the units of
        :class:`imekf.control.foc.ControllerSettings`. The ``"2dof"`` form's reference
        gain is then k_t = k_p / 2 (alpha_s J of the bandwidth form). None (default): the
        bandwidth form.
    speed_controller : str
        ``"ip"`` (default: proportional part on the measurement only, the speed
        follows a step as alpha_s^2 / (s + alpha_s)^2) or ``"2dof"`` (motulator's 2DOF
        PI with reference gain k_t = alpha_s J: alpha_s / (s + alpha_s));
        :func:`imekf.control.foc.speed_reference_gain`.
    acceleration_feedforward : bool
        True (default): the speed reference's slope is fed forward (J a* and the
        integrator term that removes the ramp lag); False: the controller alone.
    field_weakening : bool
        True (default): where the voltage does not fit (above base speed, and at rated
        load near it) i_d* is lowered until it does
        (:func:`imekf.control.foc.field_weakening_step`), as a drive does; False: the
        flux stays at its reference and the voltage saturates (the paper's experiment).
    field_weakening_gain : float or None
        k_fw, A/(V s); None: :func:`default_field_weakening_gain` of the motor.
    voltage_utilisation : float
        k_u of field weakening, in (0, 1] (:data:`DEFAULT_VOLTAGE_UTILISATION`).
    flux_reference : float or None
        psi_ref, Wb; None: ``flux_margin`` x the no-load rotor flux of the motor
        (:func:`imekf.simulation.drive.no_load_rotor_flux`).
    flux_margin : float
        Factor for the default flux reference (:data:`DEFAULT_FLUX_MARGIN`).
    flux_ramp_time : float
        Ramp of psi* from 0 to psi_ref, s (:data:`DEFAULT_FLUX_RAMP_TIME`); zero:
        psi_ref from the start (for a flying start).
    magnetizing_time : float
        The speed reference is held at zero before this time, s
        (:data:`DEFAULT_MAGNETIZING_TIME`); not shorter than ``flux_ramp_time``,
        except 0: no magnetising phase (a flying start).
    flux_injection_amplitude : float
        Peak of a sinusoid added to the d-current reference after magnetising, A (0,
        default: off): the low-frequency flux ripple that makes the rotor resistance
        observable sensorless (``ekf-rs-rr``; :func:`imekf.control.foc.flux_injection`;
        Sugimoto and Tamai, IEEE Trans. Ind. Appl. 23(2), 1987). At most half the
        current limit (checked by the drive, which holds both).
    flux_injection_frequency : float
        Its frequency, Hz (:data:`DEFAULT_FLUX_INJECTION_FREQUENCY`); below half the
        sample rate (checked by the drive).
    magnetizing_boost : bool
        While magnetising, force the flux toward psi* with the d current the rotor
        equation asks for to close the gap in :data:`~imekf.control.foc.FLUX_FORCING_TIME`
        (up to the current limit) when that is more than the reference's own (default
        False): the flux of a start from zero is built in the magnetising time instead
        of the rotor time constant (:func:`imekf.control.foc.flux_forcing_current`).
    """

    current_bandwidth: float = DEFAULT_CURRENT_BANDWIDTH
    speed_bandwidth: float | None = None
    speed_kp: float | None = None
    speed_ki: float | None = None
    speed_controller: str = "ip"
    acceleration_feedforward: bool = True
    field_weakening: bool = True
    field_weakening_gain: float | None = None
    voltage_utilisation: float = DEFAULT_VOLTAGE_UTILISATION
    flux_reference: float | None = None
    flux_margin: float = DEFAULT_FLUX_MARGIN
    flux_ramp_time: float = DEFAULT_FLUX_RAMP_TIME
    magnetizing_time: float = DEFAULT_MAGNETIZING_TIME
    flux_injection_amplitude: float = 0.0
    flux_injection_frequency: float = DEFAULT_FLUX_INJECTION_FREQUENCY
    magnetizing_boost: bool = False

    def __post_init__(self) -> None:
        for name in ("current_bandwidth", "flux_margin", "flux_injection_frequency"):
            check_number(CONTROLLER, name, getattr(self, name))
        for name in ("speed_bandwidth", "speed_kp", "speed_ki"):
            check_number(CONTROLLER, name, getattr(self, name), allow_none=True)
        if (self.speed_kp is None) != (self.speed_ki is None):
            raise ParameterError(f"{CONTROLLER}.speed_kp and speed_ki are given together "
                                 "(the speed PI's gains), or neither (speed_bandwidth)")
        if self.speed_kp is not None and self.speed_bandwidth is not None:
            raise ParameterError(f"{CONTROLLER}: give speed_bandwidth or speed_kp and "
                                 "speed_ki, not both (two settings of the same speed PI)")
        for name in ("flux_ramp_time", "magnetizing_time", "flux_injection_amplitude"):
            check_number(CONTROLLER, name, getattr(self, name), allow_zero=True)
        for name in ("flux_reference", "field_weakening_gain"):
            check_number(CONTROLLER, name, getattr(self, name), allow_none=True)
        check_choice(CONTROLLER, "speed_controller", self.speed_controller, SPEED_CONTROLLERS)
        check_flag(CONTROLLER, "acceleration_feedforward", self.acceleration_feedforward)
        check_flag(CONTROLLER, "field_weakening", self.field_weakening)
        check_flag(CONTROLLER, "magnetizing_boost", self.magnetizing_boost)
        check_number(CONTROLLER, "voltage_utilisation", self.voltage_utilisation,
                     positive=False)
        if not 0.0 < self.voltage_utilisation <= 1.0:
            raise ParameterError(f"{CONTROLLER}.voltage_utilisation must be in (0, 1], got "
                                 f"{self.voltage_utilisation!r}")
        if 0 < self.magnetizing_time < self.flux_ramp_time:
            raise ParameterError(
                f"{CONTROLLER}.magnetizing_time ({self.magnetizing_time!r} s) must not be "
                f"shorter than flux_ramp_time ({self.flux_ramp_time!r} s): the speed loop "
                "would start before the flux reference is reached (0: no magnetising "
                "phase, for a flying start)"
            )


@dataclass(frozen=True)
class LimitsConfig:
    """What bounds the torque and the current, and the protection trips (SI units;
    validated when built).

    Parameters
    ----------
    torque_limit : float or None
        N m; None: :data:`TORQUE_LIMIT_FACTOR` x rated torque.
    torque_limited : bool
        True (default): T* is limited to ``torque_limit``; False: the torque limit is
        off and only the current and breakdown limits bound the torque.
    breakdown_factor : float
        |i_q*| <= factor (psi_R / L_sigma + i_d*) at the present flux feedback
        (psi_R = (L_m/L_r) |psi_r|, L_sigma = sigma L_s; factor |psi_r| / (sigma L_m)
        in steady state)
        (:data:`DEFAULT_BREAKDOWN_FACTOR`; 0 switches the limit off; at most 10).
    current_limit : float or None
        |i_dq*| limit, A peak; None: :data:`CURRENT_LIMIT_FACTOR` x rated peak current.
    overcurrent_trip : float or None
        Protection: a measured phase current above this, A peak, ends the run with a
        named fault (:attr:`imekf.simulation.drive.DriveResult.fault`). None:
        :data:`OVERCURRENT_TRIP_FACTOR` x rated peak current (off for a motor without a
        nameplate); 0: off.
    overspeed_trip : float or None
        Protection: an output (synchronous) frequency of the controller above this
        speed, mechanical rpm, ends the run with a named fault. None:
        :data:`OVERSPEED_TRIP_FACTOR` x the larger of rated speed and the run's largest
        speed reference; 0: off.
    """

    torque_limit: float | None = None
    torque_limited: bool = True
    breakdown_factor: float = DEFAULT_BREAKDOWN_FACTOR
    current_limit: float | None = None
    overcurrent_trip: float | None = None
    overspeed_trip: float | None = None

    def __post_init__(self) -> None:
        for name in ("torque_limit", "current_limit"):
            check_number(LIMITS, name, getattr(self, name), allow_none=True)
        check_flag(LIMITS, "torque_limited", self.torque_limited)
        check_number(LIMITS, "breakdown_factor", self.breakdown_factor, positive=False)
        if not 0.0 <= self.breakdown_factor <= 10.0:
            raise ParameterError(f"{LIMITS}.breakdown_factor must be in 0..10 (0: off), got "
                                 f"{self.breakdown_factor!r}")
        for name in ("overcurrent_trip", "overspeed_trip"):
            check_number(LIMITS, name, getattr(self, name), allow_zero=True, allow_none=True)
