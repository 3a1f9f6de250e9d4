"""The closed-loop drive: induction motor, inverter, current sensing, EKF and FOC.

:func:`simulate_drive` runs the compiled loop of :mod:`imekf.simulation.drive_loop`
(timing documented there) for a speed-reference and a load-torque
:class:`~imekf.simulation.profiles.Profile`, with the settings of a
:class:`DriveConfig`, and returns a :class:`DriveResult` of named arrays.

Every default of :class:`DriveConfig` is named below with its reason. Those
left as ``None`` depend on the motor and are filled in by
:meth:`DriveConfig.resolve` from the nameplate and circuit of the motor the
drive is set up for (``model_motor``, by default the plant motor).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace

import numpy as np

from imekf.control.foc import SPEED_CONTROLLERS, make_controller_state, pack_controller
from imekf.errors import DivergenceError, ParameterError
from imekf.estimators.ekf import DEFAULT_SAMPLE_PERIOD, EkfConfig
from imekf.estimators.registry import (
    EstimatorSettings,
    estimator_spec,
    loop_estimator,
    make_workspace,
)
from imekf.estimators.status import OK, status_message
from imekf.frames import angle_difference, polar
from imekf.inverter.svm import limit_voltage
from imekf.motor.parameters import MotorParameters
from imekf.motor.plant import substeps_for
from imekf.motor.steady_state import operating_point
from imekf.simulation import drive_loop as loop
from imekf.simulation.profiles import Profile, as_profile
from imekf.validation import (
    check_choice,
    check_flag,
    check_integer,
    check_number,
    number_tuple,
)

DEFAULT_DEAD_TIME = 2e-6
"""s: a typical interlock time of IGBT modules of a few kW."""
DEFAULT_CURRENT_NOISE = 0.02
"""A (std per phase): not in the paper; the value assumed for its experiment
(docs/corrections.md, "Values the paper does not give")."""
DEFAULT_ADC_BITS = 12
"""The ADC of a TMS320LF2407A (10 bits there; 12 bits is the common C2000 part
and the value assumed for the paper's experiment, docs/corrections.md)."""
ADC_FULL_SCALE_FACTOR = 2.5
"""ADC range +-(this x rated peak current): room for the 1.5 x rated current
limit and for transients, at about 8 mA per code on the 2.2 kW motors."""
TORQUE_LIMIT_FACTOR = 2.0
"""Torque limit = this x rated torque (the usual short-time overload of a
standard drive). The paper's motor cannot produce it (breakdown about 5 N m,
docs/motors.md): there the current and voltage limits bind first."""
DEFAULT_BREAKDOWN_FACTOR = 1.0
"""Fraction of the breakdown slip R_r / (sigma L_r) the q current may reach at the
present flux estimate (:func:`imekf.control.foc.breakdown_current`; motulator's
current-vector control holds i_q to the same breakdown-slip limit). 1 never binds in
normal operation of a magnetised motor (rated slip is a small fraction of it) and
holds the torque demand to what the flux can carry while it builds; 0 switches the
limit off."""
DEFAULT_VOLTAGE_UTILISATION = 0.95
"""k_u of field weakening: i_d* is lowered when the current PIs ask for more than
k_u x the voltage limit (the SVM linear-range radius, or the hexagon with
overmodulation). 0.95 is motulator's default: it keeps 5 % of the voltage for the
current PIs, so that the currents still follow their references in field weakening
(measured on the field-weakening scenario: with k_u = 1 the PIs sit on the limit and
i_d is 1.81 A for a 1.73 A reference; with 0.95 both are 1.671 A)."""


def default_field_weakening_gain(motor: MotorParameters) -> float:
    """k_fw = 2 R_R / (omega_nom L_sigma^2), A/(V s): motulator's default
    (R_R = R_r (L_m/L_r)^2, L_sigma = sigma L_s, omega_nom the rated angular frequency)."""
    r_big = motor.rotor_resistance * (motor.magnetizing_inductance / motor.rotor_inductance) ** 2
    omega_nom = 2.0 * math.pi * motor.rated.frequency
    return 2.0 * r_big / (omega_nom * motor.transient_inductance ** 2)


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
DEFAULT_FLUX_MARGIN = 0.95
"""Flux reference = this x the no-load rotor flux at rated voltage and frequency.
5 % below rated flux leaves voltage room for the current controllers: at
1500 rpm the paper's motor needs about 297 V at 0.82 Wb of the 310 V that the
default 537 V link allows (the full 0.86 Wb would need 310 V), and the
motulator machine carries rated torque at 1400 rpm with about 322 V of 327 V."""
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
DEFAULT_FLUX_RAMP_TIME = 0.3
"""s. With the forcing term the d current during the ramp is
(psi* + tau_r psi_ref / t_ramp) / L_m, at most 5.9 A on the paper's motor
(tau_r 1.43 s), within its 9.5 A limit (5.5 A of 10.6 A on the motulator
machine)."""
DEFAULT_MAGNETIZING_TIME = 0.4
"""s: the flux ramp plus 0.1 s for the current step at the ramp's end and the
EKF's flux estimate to settle."""
STANDSTILL_COVARIANCE = (0.1**2, 0.1**2, 1e-3**2, 1e-3**2, 1.0**2)
"""P0 diagonal (A^2, A^2, Wb^2, Wb^2, (electrical rad/s)^2) of the drive's default
EKF: a drive switched on knows its motor is de-energised and standing (the
default plant start), so the filter starts at zero with 0.1 A, 1 mWb and
1 rad/s of doubt instead of the wide P0 of :class:`EkfConfig` (meant for logs
of unknown start). With the wide P0 the unobservable speed at standstill
(zero stator frequency while magnetising) lets the estimate swing by 60 rpm
on the paper's motor, and the sensorless speed loop moves the rotor with it.
For a flying start give ``ekf`` a P0 that matches the initial estimate."""
DEFAULT_EKF = EkfConfig(initial_covariance=STANDSTILL_COVARIANCE)
"""The EKF settings of :class:`DriveConfig` by default: :class:`EkfConfig`'s Q, R
and filter model with :data:`STANDSTILL_COVARIANCE`."""
CHUNK_TIME = 0.1
"""s of simulated time per compiled call; ``progress`` is called between calls."""

INVERTERS = {"averaged": loop.INVERTER_AVERAGED, "switched": loop.INVERTER_SWITCHED}
PWM_UPDATES = {"single": 1, "double": 2}
"""PWM update modes and their samples (duty-cycle loads) per carrier period."""
ESTIMATOR_VOLTAGES = {"commanded": loop.FEED_COMMANDED, "true-average": loop.FEED_TRUE_AVERAGE,
                      "reconstructed": loop.FEED_RECONSTRUCTED}
DEFAULT_FLUX_INJECTION_FREQUENCY = 5.0
"""Frequency of the flux-reference ripple, Hz (``DriveConfig.flux_injection_frequency``):
a few times the rotor's corner frequency 1 / (2 pi tau_r) (1.5 Hz nominal, 2.2 Hz hot
on motulator-2.2kw), where the flux ripple is already attenuated (less torque-current
compensation, less loss) and the rotor time constant still shows in the flux's phase;
measured against 0.5 to 20 Hz in docs/compare.md ("The warm motor")."""
DEFAULT_COMPENSATION_BAND = 0.1
"""A: linear zone of the current sign used by the dead-time compensation and the voltage
reconstruction. A few times the current-sensor noise (0.02 to 0.03 A in the shipped
scenarios): a zone narrower than the noise makes the sign, and so the compensating
voltage of (T_d / T) u_dc = 10.7 V at 2 us and 100 us on 537 V, chatter near each zero
crossing; a much wider one leaves the dead time uncompensated near them."""


MAX_DC_LINK_VOLTAGE = 100e3
"""Largest DC-link voltage accepted, V: ten times the 10 kV of the largest medium-voltage
drives; the same bound as a log's voltages (``imekf.io.logs.MAX_ABS_VOLTAGE``). A larger
value is a typo, and overflows the drive's arithmetic."""

_NAMEPLATE_DEFAULTS = ("dc_link_voltage", "adc_full_scale", "torque_limit", "current_limit",
                       "flux_reference")
"""The DriveConfig settings whose defaults (None) come from the nameplate."""


def default_dc_link_voltage(motor: MotorParameters) -> float:
    """sqrt(2) x rated line voltage, rounded to the volt: the DC link of a
    diode-bridge rectifier at light load (537 V for 380 V, 566 V for 400 V)."""
    return float(round(math.sqrt(2.0) * motor.nameplate("the default DC link").voltage))


def no_load_rotor_flux(motor: MotorParameters) -> float:
    """Rotor flux of the equivalent circuit at zero slip, rated voltage and
    frequency, Wb peak (= alpha-beta magnitude)."""
    return operating_point(motor, 0.0).rotor_flux_rms * math.sqrt(2.0)


@dataclass(frozen=True)
class DriveConfig:
    """Settings of the closed-loop drive (SI units; validated when built).

    Parameters
    ----------
    sample_period : float
        T, s: sampling, control, PWM and estimator period
        (:data:`~imekf.estimators.ekf.DEFAULT_SAMPLE_PERIOD`). ``ekf.sample_period``
        must be unset (it then takes this one) or equal to it.
    dc_link_voltage : float or None
        u_dc, V; None: :func:`default_dc_link_voltage` of the nameplate.
    inverter : str
        ``"averaged"`` (each period's average voltage, default) or
        ``"switched"`` (the pole voltages of a center-aligned carrier with dead
        time, :func:`imekf.inverter.svm.switched_segments`).
    dead_time : float
        s, switched inverter only (:data:`DEFAULT_DEAD_TIME`).
    pwm_update : str
        ``"single"`` (default: the duty cycles are loaded and the currents sampled once
        per carrier period, at its valley: carrier period = ``sample_period``) or
        ``"double"`` (at the valley and at the peak: carrier period = 2
        ``sample_period``; the switched inverter then applies alternate halves of the
        carrier, :func:`imekf.inverter.svm.half_carrier_segments`).
    carrier_frequency : float or None
        f_c, Hz; None: the one ``sample_period`` and ``pwm_update`` imply
        (:attr:`resolved_carrier_frequency`). Given, it must agree with them
        (1 / T single, 1 / (2 T) double) or it is refused, naming both.
    estimator_voltage : str
        Voltage fed to the EKF: ``"commanded"`` (default: the reference sent to
        the inverter, known to the DSP, used for the period it was applied in)
        or ``"true-average"`` (the average the inverter really applied, as a
        voltage measurement would give: an oracle, kept as a reference line) or
        ``"reconstructed"`` (what a drive can compute: the duty cycles loaded for the
        period, the DC link, the dead time and the signs of the measured currents,
        :func:`imekf.inverter.svm.reconstructed_voltage`).
    dead_time_compensation : bool
        Feed the dead time forward into the duty cycles from the signs of the measured
        currents (:func:`imekf.inverter.svm.compensate_dead_time`); switched inverter
        with single update only. Default off.
    compensation_band : float
        Linear zone of the current sign of the compensation and the reconstruction, A
        (:data:`DEFAULT_COMPENSATION_BAND`).
    offset_calibration_samples : int
        Current-sensor offset calibration at power-up: this many ADC samples of each
        phase with the inverter off (zero current) are averaged before t = 0 and the
        mean is subtracted from every reading, as drives do. 0 (default): none.
    overcurrent_trip : float or None
        Protection: a measured phase current above this, A peak, ends the run with a
        named fault (:attr:`DriveResult.fault`). None: :data:`OVERCURRENT_TRIP_FACTOR` x
        rated peak current (off for a motor without a nameplate); 0: off.
    overspeed_trip : float or None
        Protection: an output (synchronous) frequency of the controller above this
        speed, mechanical rpm, ends the run with a named fault. None:
        :data:`OVERSPEED_TRIP_FACTOR` x the larger of rated speed and the run's largest
        speed reference; 0: off.
    current_noise : float
        Std of the current-sensor noise on each measured phase, A
        (:data:`DEFAULT_CURRENT_NOISE`); zero allowed.
    adc_bits : int or None
        ADC resolution (:data:`DEFAULT_ADC_BITS`); None: no quantisation.
    adc_full_scale : float or None
        ADC range +-full scale, A; None: :data:`ADC_FULL_SCALE_FACTOR` x rated
        peak current.
    adc_offset : tuple of 2 float
        Offset of the phase a and phase b current channels, A (default none).
    sensorless : bool
        True (default): the controller uses the EKF's flux angle and speed;
        False: the true rotor-flux angle and speed (ideal sensors).
    current_bandwidth : float
        alpha_c, rad/s (:data:`DEFAULT_CURRENT_BANDWIDTH`); gains
        kp = alpha_c sigma L_s, ki = alpha_c R_sigma.
    speed_bandwidth : float
        alpha_s, rad/s (:data:`DEFAULT_SPEED_BANDWIDTH`); gains
        kp = 2 alpha_s J, ki = alpha_s^2 J.
    speed_controller : str
        ``"ip"`` (default: proportional part on the measurement only, the speed
        follows a step as alpha_s^2 / (s + alpha_s)^2) or ``"2dof"`` (motulator's 2DOF
        PI with reference gain k_t = alpha_s J: alpha_s / (s + alpha_s));
        :func:`imekf.control.foc.speed_reference_gain`.
    acceleration_feedforward : bool
        True (default): the speed reference's slope is fed forward (J a* and the
        integrator term that removes the ramp lag); False: the controller alone.
    field_weakening : bool
        True: above base speed i_d* is lowered until the voltage fits
        (:func:`imekf.control.foc.field_weakening_step`); False (default): the flux
        stays at its reference and the voltage saturates. Off by default because,
        switched on, it also acts in the brief voltage saturations of fast transients
        below base speed, which changes the shipped results there (measured with
        ``imekf compare``, docs/drive.md).
    field_weakening_gain : float or None
        k_fw, A/(V s); None: :func:`default_field_weakening_gain`.
    voltage_utilisation : float
        k_u in (0, 1] (:data:`DEFAULT_VOLTAGE_UTILISATION`).
    overmodulation : bool
        False (default): the voltage is limited to the SVM's linear range,
        u_dc / sqrt(3); True: to the hexagon, what the DC link allows in each
        direction (up to 2 u_dc / 3 at the active vectors;
        :func:`imekf.inverter.svm.limit_voltage_hexagon`).
    flux_injection_amplitude : float
        Peak of a sinusoid added to the d-current reference after magnetising, A (0,
        default: off): the low-frequency flux ripple that makes the rotor resistance
        observable sensorless (``ekf-rs-rr``; :func:`imekf.control.foc.flux_injection`;
        Sugimoto and Tamai, IEEE Trans. Ind. Appl. 23(2), 1987). At most half the
        current limit.
    flux_injection_frequency : float
        Its frequency, Hz (:data:`DEFAULT_FLUX_INJECTION_FREQUENCY`); below half the
        sample rate.
    torque_limit : float or None
        N m; None: :data:`TORQUE_LIMIT_FACTOR` x rated torque.
    torque_limited : bool
        True (default): T* is limited to ``torque_limit``; False: the torque limit is
        off and only the current and breakdown limits bound the torque.
    breakdown_factor : float
        |i_q*| <= factor |psi_r| / (sigma L_m) at the present flux feedback
        (:data:`DEFAULT_BREAKDOWN_FACTOR`; 0 switches the limit off; at most 10).
    current_limit : float or None
        |i_dq*| limit, A peak; None: :data:`CURRENT_LIMIT_FACTOR` x rated peak current.
    flux_reference : float or None
        psi_ref, Wb; None: ``flux_margin`` x :func:`no_load_rotor_flux`.
    flux_margin : float
        Factor for the default flux reference (:data:`DEFAULT_FLUX_MARGIN`).
    flux_ramp_time : float
        Ramp of psi* from 0 to psi_ref, s (:data:`DEFAULT_FLUX_RAMP_TIME`); zero:
        psi_ref from the start (for a flying start).
    magnetizing_time : float
        The speed reference is held at zero before this time, s
        (:data:`DEFAULT_MAGNETIZING_TIME`); not shorter than ``flux_ramp_time``,
        except 0: no magnetising phase (a flying start).
    ekf : EkfConfig
        Q, R, P0, initial state and filter model of the EKF (default
        :data:`DEFAULT_EKF`: the P0 of a known standstill start).
    seed : int
        Seed of the current-sensor noise.
    estimator : str
        What gives the controller its flux angle and speed when ``sensorless``:
        a name of :data:`imekf.estimators.registry.REGISTRY` (default ``"ekf"``,
        the paper's filter). ``current-model`` uses the true speed.
    estimator_settings : EstimatorSettings
        Settings of the estimators other than the paper's EKF.
    """

    sample_period: float = DEFAULT_SAMPLE_PERIOD
    dc_link_voltage: float | None = None
    inverter: str = "averaged"
    dead_time: float = DEFAULT_DEAD_TIME
    pwm_update: str = "single"
    carrier_frequency: float | None = None
    estimator_voltage: str = "commanded"
    current_noise: float = DEFAULT_CURRENT_NOISE
    adc_bits: int | None = DEFAULT_ADC_BITS
    adc_full_scale: float | None = None
    adc_offset: tuple[float, float] = (0.0, 0.0)
    sensorless: bool = True
    current_bandwidth: float = DEFAULT_CURRENT_BANDWIDTH
    speed_bandwidth: float = DEFAULT_SPEED_BANDWIDTH
    speed_controller: str = "ip"
    acceleration_feedforward: bool = True
    field_weakening: bool = False
    field_weakening_gain: float | None = None
    voltage_utilisation: float = DEFAULT_VOLTAGE_UTILISATION
    overmodulation: bool = False
    dead_time_compensation: bool = False
    compensation_band: float = DEFAULT_COMPENSATION_BAND
    offset_calibration_samples: int = 0
    overcurrent_trip: float | None = None
    overspeed_trip: float | None = None
    flux_injection_amplitude: float = 0.0
    flux_injection_frequency: float = DEFAULT_FLUX_INJECTION_FREQUENCY
    torque_limit: float | None = None
    torque_limited: bool = True
    breakdown_factor: float = DEFAULT_BREAKDOWN_FACTOR
    current_limit: float | None = None
    flux_reference: float | None = None
    flux_margin: float = DEFAULT_FLUX_MARGIN
    flux_ramp_time: float = DEFAULT_FLUX_RAMP_TIME
    magnetizing_time: float = DEFAULT_MAGNETIZING_TIME
    ekf: EkfConfig = DEFAULT_EKF
    seed: int = 0
    estimator: str = "ekf"
    estimator_settings: EstimatorSettings = field(default_factory=EstimatorSettings)

    def __post_init__(self) -> None:
        check_number("drive", "sample_period", self.sample_period)
        for name in ("adc_full_scale", "torque_limit", "current_limit", "flux_reference"):
            check_number("drive", name, getattr(self, name), allow_none=True)
        check_number("drive", "dc_link_voltage", self.dc_link_voltage, allow_none=True,
                     maximum=MAX_DC_LINK_VOLTAGE, why="MAX_DC_LINK_VOLTAGE")
        for name in ("current_bandwidth", "speed_bandwidth", "flux_margin"):
            check_number("drive", name, getattr(self, name))
        for name in ("dead_time", "current_noise", "flux_ramp_time", "magnetizing_time"):
            check_number("drive", name, getattr(self, name), allow_zero=True)
        check_choice("drive", "inverter", self.inverter, list(INVERTERS))
        check_choice("drive", "pwm_update", self.pwm_update, list(PWM_UPDATES))
        check_number("drive", "carrier_frequency", self.carrier_frequency, allow_none=True)
        if self.carrier_frequency is not None and not math.isclose(
                self.carrier_frequency, self.resolved_carrier_frequency, rel_tol=1e-6):
            per = PWM_UPDATES[self.pwm_update]
            raise ParameterError(
                f"drive.carrier_frequency = {self.carrier_frequency!r} Hz contradicts "
                f"sample_period = {self.sample_period!r} s with {self.pwm_update} update "
                f"({per} sample(s) per carrier period: {self.resolved_carrier_frequency:g} "
                f"Hz); set sample_period = {1.0 / (per * self.carrier_frequency):.6g} s")
        check_choice("drive", "estimator_voltage", self.estimator_voltage,
                     list(ESTIMATOR_VOLTAGES))
        if 0 < self.magnetizing_time < self.flux_ramp_time:
            raise ParameterError(
                f"drive.magnetizing_time ({self.magnetizing_time!r} s) must not be shorter "
                f"than flux_ramp_time ({self.flux_ramp_time!r} s): the speed loop would "
                "start before the flux reference is reached (0: no magnetising phase, for "
                "a flying start)"
            )
        if not self.dead_time < self.sample_period:
            raise ParameterError(
                f"drive.dead_time ({self.dead_time!r} s) must be shorter than "
                f"sample_period ({self.sample_period!r} s)"
            )
        check_integer("drive", "adc_bits", self.adc_bits, minimum=2, maximum=32,
                      allow_none=True)
        object.__setattr__(self, "adc_offset",
                           number_tuple("drive", "adc_offset", self.adc_offset, 2))
        check_flag("drive", "sensorless", self.sensorless)
        check_flag("drive", "torque_limited", self.torque_limited)
        check_choice("drive", "speed_controller", self.speed_controller, SPEED_CONTROLLERS)
        check_flag("drive", "acceleration_feedforward", self.acceleration_feedforward)
        check_flag("drive", "field_weakening", self.field_weakening)
        check_flag("drive", "overmodulation", self.overmodulation)
        check_flag("drive", "dead_time_compensation", self.dead_time_compensation)
        check_number("drive", "compensation_band", self.compensation_band, allow_zero=True)
        check_integer("drive", "offset_calibration_samples", self.offset_calibration_samples,
                      minimum=0, maximum=10_000_000)
        check_number("drive", "overcurrent_trip", self.overcurrent_trip, allow_zero=True,
                     allow_none=True)
        check_number("drive", "overspeed_trip", self.overspeed_trip, allow_zero=True,
                     allow_none=True)
        if self.dead_time_compensation and (self.inverter != "switched"
                                            or self.pwm_update != "single"):
            raise ParameterError(
                "drive.dead_time_compensation needs inverter = \"switched\" and "
                f"pwm_update = \"single\", got {self.inverter!r} and {self.pwm_update!r}")
        check_number("drive", "field_weakening_gain", self.field_weakening_gain,
                     allow_none=True)
        check_number("drive", "flux_injection_amplitude", self.flux_injection_amplitude,
                     allow_zero=True)
        check_number("drive", "flux_injection_frequency", self.flux_injection_frequency)
        if not self.flux_injection_frequency < 0.5 / self.sample_period:
            raise ParameterError(
                f"drive.flux_injection_frequency ({self.flux_injection_frequency!r} Hz) must "
                f"be below half the sample rate ({0.5 / self.sample_period:g} Hz)")
        if self.current_limit is not None \
                and self.flux_injection_amplitude > 0.5 * self.current_limit:
            raise ParameterError(
                f"drive.flux_injection_amplitude ({self.flux_injection_amplitude!r} A) must "
                f"not exceed half the current limit ({0.5 * self.current_limit:g} A)")
        check_number("drive", "voltage_utilisation", self.voltage_utilisation, positive=False)
        if not 0.0 < self.voltage_utilisation <= 1.0:
            raise ParameterError(f"drive.voltage_utilisation must be in (0, 1], got "
                                 f"{self.voltage_utilisation!r}")
        check_number("drive", "breakdown_factor", self.breakdown_factor, positive=False)
        if not 0.0 <= self.breakdown_factor <= 10.0:
            raise ParameterError(f"drive.breakdown_factor must be in 0..10 (0: off), got "
                                 f"{self.breakdown_factor!r}")
        if not isinstance(self.ekf, EkfConfig):
            raise ParameterError(f"drive.ekf must be an EkfConfig, got {self.ekf!r}")
        # one sample period: the EKF runs at the drive's; an [ekf] one must be unset (it
        # then follows the drive's, also when the drive's is changed) or equal
        self.ekf.check_sample_period(self.sample_period, "the drive")
        if self.ekf.zoh_reuse_tolerance != 0.0:  # refused rather than silently not used
            raise ParameterError(
                f"ekf.zoh_reuse_tolerance = {self.ekf.zoh_reuse_tolerance!r}: the closed loop "
                "runs the exact ZOH step (the reuse is for records: imekf estimate, "
                "run_ekf); set it to 0 or remove it")
        estimator_spec(self.estimator, "drive.estimator")
        if not isinstance(self.estimator_settings, EstimatorSettings):
            raise ParameterError("drive.estimator_settings must be an EstimatorSettings")
        check_integer("drive", "seed", self.seed, minimum=0)

    @property
    def resolved_carrier_frequency(self) -> float:
        """f_c = 1 / (n T), Hz, with n = 1 (single update) or 2 (double update)."""
        return 1.0 / (PWM_UPDATES[self.pwm_update] * self.sample_period)

    def with_changes(self, **changes) -> DriveConfig:
        """A copy with some fields replaced (validated again)."""
        names = {f.name for f in fields(self)}
        unknown = set(changes) - names
        if unknown:
            raise ParameterError(f"unknown drive setting(s): {', '.join(sorted(unknown))}")
        if "sample_period" in changes and "ekf" not in changes \
                and self.ekf.sample_period == self.sample_period:
            # the EKF's period is the drive's (a resolved config): it follows the new one
            changes["ekf"] = self.ekf.with_changes(sample_period=None)
        return replace(self, **changes)

    def resolve(self, motor: MotorParameters) -> DriveConfig:
        """This config with every motor-dependent default (None) filled in for ``motor``.

        Raises
        ------
        ParameterError
            If ``motor`` has no nameplate and a default that comes from it
            (DC link, ADC range, torque and current limits, flux reference) is
            not given; the message lists the settings to give.
        The EKF's sample period is filled in too (the drive's), so that the resolved
        config (:attr:`DriveResult.config`) states every value the run used.
        """
        if self._resolved(motor):
            return self  # what the replace below would build, field for field
        ekf = self.ekf.at_sample_period(self.sample_period, "the drive")
        if not motor.has_nameplate:
            missing = [name for name in _NAMEPLATE_DEFAULTS if getattr(self, name) is None]
            if missing:
                raise ParameterError(
                    f"motor {motor.name!r} has no nameplate ([motor.rated]), from which the "
                    f"drive's defaults come: give drive.{', drive.'.join(missing)} "
                    "(or add a [motor.rated] table to the motor file)"
                )
            return replace(self, ekf=ekf, overcurrent_trip=(
                0.0 if self.overcurrent_trip is None else self.overcurrent_trip))
        peak_current = math.sqrt(2.0) * motor.rated.current
        return replace(
            self,
            ekf=ekf,
            dc_link_voltage=(default_dc_link_voltage(motor) if self.dc_link_voltage is None
                             else self.dc_link_voltage),
            adc_full_scale=(ADC_FULL_SCALE_FACTOR * peak_current if self.adc_full_scale is None
                            else self.adc_full_scale),
            torque_limit=(TORQUE_LIMIT_FACTOR * motor.rated_torque if self.torque_limit is None
                          else self.torque_limit),
            current_limit=(CURRENT_LIMIT_FACTOR * peak_current if self.current_limit is None
                           else self.current_limit),
            flux_reference=(self.flux_margin * no_load_rotor_flux(motor)
                            if self.flux_reference is None else self.flux_reference),
            field_weakening_gain=(default_field_weakening_gain(motor)
                                  if self.field_weakening_gain is None
                                  else self.field_weakening_gain),
            overcurrent_trip=(OVERCURRENT_TRIP_FACTOR * peak_current
                              if self.overcurrent_trip is None else self.overcurrent_trip),
        )

    def _resolved(self, motor: MotorParameters) -> bool:
        """True when :meth:`resolve` has nothing to fill in for ``motor`` (a resolved
        config: the sweep resolves each run's settings once, when it checks them)."""
        return (self.ekf.sample_period == float(self.sample_period)
                and self.overcurrent_trip is not None
                and all(getattr(self, name) is not None for name in _NAMEPLATE_DEFAULTS)
                and (self.field_weakening_gain is not None or not motor.has_nameplate))

    @property
    def voltage_limit(self) -> float:
        """Radius of the SVM linear range (u_dc / sqrt 3), V (resolved configs only)."""
        if self.dc_link_voltage is None:
            raise ParameterError("drive.dc_link_voltage is not resolved; call resolve(motor)")
        u_dc = float(self.dc_link_voltage)
        return float(limit_voltage(2.0 * u_dc, 0.0, u_dc)[0])


RUNAWAY_SPEED_FACTOR = 1.5
"""A run whose true speed exceeds this factor times its largest speed reference
has failed it (:attr:`DriveResult.runaway`). The project's choice: a drive's
overspeed trip is typically set 10 to 50 % above the top speed; 1.5 is the
lenient end, so that only a true runaway (not a transient overshoot) is flagged."""
RUNAWAY_MIN_LIMIT_RPM = 300.0
"""Lowest runaway limit, rpm, for runs whose reference is zero or small."""
TRACKING_LIMIT_FRACTION = 0.5
"""A run whose true speed ends (mean over the last ``FINAL_WINDOW_FRACTION``) further
from its reference than this fraction of the largest reference (at least
``RUNAWAY_MIN_LIMIT_RPM / RUNAWAY_SPEED_FACTOR``) failed it."""
FINAL_WINDOW_FRACTION = 0.1
"""Final part of a run over which the speed error is judged (last 10 %)."""


@dataclass(frozen=True)
class DriveResult:
    """A closed-loop run: one row per sample instant t_k = k T (N rows).

    Attributes
    ----------
    time : ndarray (N,)
        t_k, s.
    stator_current, rotor_flux : ndarray (N, 2)
        True alpha-beta stator current (A) and rotor flux (Wb) at t_k.
    electrical_speed, speed_rpm : ndarray (N,)
        True rotor speed, electrical rad/s and mechanical rpm.
    torque : ndarray (N,)
        True electromagnetic torque, N m.
    estimated_current, estimated_flux : ndarray (N, 2)
        EKF posterior at t_k, A and Wb.
    estimated_electrical_speed, estimated_speed_rpm : ndarray (N,)
        EKF speed, electrical rad/s and rpm.
    covariance_diagonal : ndarray (N, 5)
        Diagonal of the EKF covariance (A^2, Wb^2, (rad/s)^2).
    speed_reference_rpm : ndarray (N,)
        Speed reference the controller used (zero while magnetising), rpm.
    flux_reference : ndarray (N,)
        psi*, Wb.
    torque_reference : ndarray (N,)
        T* of the speed PI, N m.
    current_reference_dq, current_dq : ndarray (N, 2)
        i_d*, i_q* and the measured current in the controller's frame, A.
    voltage_reference : ndarray (N, 2)
        Limited alpha-beta voltage reference computed at t_k (applied over
        [t_k+1, t_k+2)), V.
    applied_voltage : ndarray (N, 2)
        Average alpha-beta voltage the inverter applied over [t_k, t_k+1), V.
    load_torque : ndarray (N,)
        Load torque over [t_k, t_k+1), N m.
    sampled_current : ndarray (N, 2)
        ADC current at t_k (noise, offset, quantisation), alpha-beta, A.
    estimated_extra : ndarray (N,)
        The extra state of an EKF variant (load torque, N m, or rotor
        resistance, ohm; :attr:`imekf.estimators.registry.EstimatorSpec.extra_quantity`), NaN
        for the other estimators.
    config : DriveConfig
        The resolved settings.
    pole_pairs : int
        Of the plant motor.
    diverged_at : int or None
        The period where the run stopped (EKF or plant failure), else None;
        the arrays then hold the rows before it.
    divergence_message : str or None
        What failed, with the index and time.
    fault : str or None
        The protection trip that ended the run (overcurrent, overspeed), with the row
        and time; the arrays then hold the rows before it. None: no trip.
    estimated_second_extra : ndarray (N,) or None
        The second extra state (``ekf-rs-rr``: rotor resistance, ohm;
        :attr:`imekf.estimators.registry.EstimatorSpec.second_quantity`), NaN for the
        other estimators.
    """

    time: np.ndarray
    stator_current: np.ndarray
    rotor_flux: np.ndarray
    electrical_speed: np.ndarray
    speed_rpm: np.ndarray
    torque: np.ndarray
    estimated_current: np.ndarray
    estimated_flux: np.ndarray
    estimated_electrical_speed: np.ndarray
    estimated_speed_rpm: np.ndarray
    covariance_diagonal: np.ndarray
    speed_reference_rpm: np.ndarray
    flux_reference: np.ndarray
    torque_reference: np.ndarray
    current_reference_dq: np.ndarray
    current_dq: np.ndarray
    voltage_reference: np.ndarray
    applied_voltage: np.ndarray
    load_torque: np.ndarray
    sampled_current: np.ndarray
    estimated_extra: np.ndarray
    config: DriveConfig = field(repr=False)
    pole_pairs: int = 2
    diverged_at: int | None = None
    divergence_message: str | None = None
    fault: str | None = None
    estimated_second_extra: np.ndarray | None = None

    @property
    def extra_states(self) -> dict[str, np.ndarray]:
        """The estimator's states beyond the paper's five by
        :attr:`~imekf.estimators.registry.ExtraState.key`, in the order of its
        :attr:`~imekf.estimators.registry.EstimatorSpec.extras` (empty for the others)."""
        extras = estimator_spec(self.config.estimator).extras
        return dict(zip((e.key for e in extras),
                        (self.estimated_extra, self.estimated_second_extra), strict=False))

    @property
    def diverged(self) -> bool:
        """True when the run stopped early."""
        return self.diverged_at is not None

    @property
    def runaway_limit_rpm(self) -> float:
        """Speed beyond which the run counts as a runaway, rpm.

        ``RUNAWAY_SPEED_FACTOR`` (1.5) times the largest speed reference of
        the run, but at least ``RUNAWAY_MIN_LIMIT_RPM`` (300 rpm, so that a
        standstill or a slow reference does not flag a small overshoot).
        """
        reference = np.abs(self.speed_reference_rpm)
        largest = float(reference.max()) if reference.size else 0.0
        return max(RUNAWAY_SPEED_FACTOR * largest, RUNAWAY_MIN_LIMIT_RPM)

    @property
    def runaway(self) -> bool:
        """True when the true speed left the reference far behind (the run failed it).

        A drive whose estimator model is badly off (e.g. the model's stator
        resistance 5 times and rotor resistance 0.2 times the real motor's)
        can accelerate the motor to several times its reference while every
        estimate looks fine; a real drive would trip on overspeed. Flagged when
        ``max |speed_rpm| > runaway_limit_rpm``.
        """
        speed = np.abs(self.speed_rpm)
        return bool(speed.size) and bool(np.nanmax(speed) > self.runaway_limit_rpm)

    @property
    def final_speed_error_rpm(self) -> float:
        """Mean |true speed - reference| over the last ``FINAL_WINDOW_FRACTION`` of the run, rpm."""
        n = self.speed_rpm.shape[0]
        if n == 0:
            return 0.0
        start = int(n * (1.0 - FINAL_WINDOW_FRACTION))
        error = np.abs(self.speed_rpm[start:] - self.speed_reference_rpm[start:])
        return float(np.mean(error))

    @property
    def tripped(self) -> bool:
        """True when the drive's protection ended the run (:attr:`fault` says why)."""
        return self.fault is not None

    @property
    def failed_reference(self) -> bool:
        """True when the run ran away (:attr:`runaway`) or ended far from its reference.

        "Far": the mean |true speed - reference| over the last
        ``FINAL_WINDOW_FRACTION`` (10 %) of the run exceeds
        ``TRACKING_LIMIT_FRACTION`` (0.5) of the largest reference (at least
        200 rpm): a motor stalled or driven backwards by
        its load. The shipped scenarios end within 90 rpm of their reference.
        """
        return (self.tripped or self.runaway
                or self.final_speed_error_rpm > self._tracking_limit_rpm)

    @property
    def _tracking_limit_rpm(self) -> float:
        return TRACKING_LIMIT_FRACTION * self.runaway_limit_rpm / RUNAWAY_SPEED_FACTOR

    @property
    def verdict(self) -> str:
        """"ok", "diverged" (stopped early), "tripped", "runaway" or "failed-reference"."""
        if self.tripped:
            return "tripped"
        if self.runaway:
            return "runaway"
        if self.failed_reference:
            return "failed-reference"
        return "diverged" if self.diverged else "ok"

    @property
    def runaway_message(self) -> str | None:
        """What failed the reference, where and when (rows counted from 1), then the likely
        causes, most likely first (:meth:`likely_causes`); None if nothing failed."""
        if self.tripped:
            observed = self.fault
        elif self.runaway:
            index = int(np.argmax(np.abs(self.speed_rpm) > self.runaway_limit_rpm))
            peak = float(np.nanmax(np.abs(self.speed_rpm)))
            observed = (f"the motor ran away: true speed {abs(self.speed_rpm[index]):.0f} rpm "
                        f"at row {index + 1} (t = {self.time[index]:.4g} s, rows counted from "
                        f"1) exceeds {self.runaway_limit_rpm:.0f} rpm ({RUNAWAY_SPEED_FACTOR:g} "
                        f"x the largest reference), peak {peak:.0f} rpm")
        elif self.failed_reference:
            observed = (f"the true speed ended {self.final_speed_error_rpm:.0f} rpm (mean over "
                        f"the last {FINAL_WINDOW_FRACTION:.0%} of the run) from its reference, "
                        f"more than {self._tracking_limit_rpm:.0f} rpm: stalled or driven by "
                        "its load")
        else:
            return None
        causes = self.likely_causes()
        return observed + "; likely causes, most likely first: " + "; ".join(
            f"({k}) {cause}" for k, cause in enumerate(causes, start=1))

    def likely_causes(self) -> list[str]:
        """What in this run's settings and traces can make a drive lose its reference,
        most likely first; the estimator's model of the motor last, as the cause left when
        the drive itself is sound."""
        config = self.config
        causes = []
        if config.inverter == "switched" and config.dead_time > 0 \
                and not config.dead_time_compensation:
            causes.append(f"the inverter's dead time of {config.dead_time * 1e6:.3g} us, not "
                          "compensated: the estimator is given a voltage the motor does not "
                          "get (drive.dead_time_compensation = true)")
        if any(config.adc_offset) and config.offset_calibration_samples == 0:
            causes.append(f"the current sensors' offsets {config.adc_offset} A, not "
                          "calibrated (drive.offset_calibration_samples)")
        if config.torque_limit is not None and len(self.load_torque) \
                and float(np.max(np.abs(self.load_torque))) > config.torque_limit:
            causes.append(f"a load of up to {np.max(np.abs(self.load_torque)):.3g} N m, above "
                          f"the drive's torque limit of {config.torque_limit:.3g} N m")
        model = "estimator" if config.sensorless else "controller"
        causes.append(f"the {model}'s model of the motor differs from the motor (detuned or "
                      "warm: imekf identify" + (", or an estimator with resistance states)"
                                                 if config.sensorless else ")"))
        return causes

    @property
    def flux_magnitude(self) -> np.ndarray:
        """True |psi_r|, Wb."""
        return polar(self.rotor_flux)[0]

    @property
    def flux_angle(self) -> np.ndarray:
        """True rotor-flux angle, rad in (-pi, pi]."""
        return polar(self.rotor_flux)[1]

    @property
    def estimated_flux_magnitude(self) -> np.ndarray:
        """Estimated |psi_r|, Wb."""
        return polar(self.estimated_flux)[0]

    @property
    def estimated_flux_angle(self) -> np.ndarray:
        """Estimated rotor-flux angle, rad in (-pi, pi]."""
        return polar(self.estimated_flux)[1]

    @property
    def flux_angle_error(self) -> np.ndarray:
        """Estimated minus true flux angle, wrapped to (-pi, pi], rad."""
        return angle_difference(self.estimated_flux_angle, self.flux_angle)

    @property
    def speed_error_rpm(self) -> np.ndarray:
        """Estimated minus true speed, rpm."""
        return self.estimated_speed_rpm - self.speed_rpm


def _state(name: str, value) -> np.ndarray:
    x = np.array(value, dtype=np.float64).reshape(-1)
    if x.shape != (5,) or not np.all(np.isfinite(x)):
        raise ParameterError(
            f"{name} must be 5 finite numbers [i_sa, i_sb, psi_ra, psi_rb, omega_r] "
            f"(A, Wb, electrical rad/s), got {value!r}"
        )
    return x


def calibrated_offsets(config: DriveConfig) -> tuple[float, float]:
    """The current-sensor offsets a power-up calibration measures, A (phases a, b).

    ``config.offset_calibration_samples`` ADC readings per phase at zero current (the
    inverter off), sensor noise and quantisation included, averaged; (0, 0) without a
    calibration. The noise comes from its own stream of the seed, so the run's noise is
    the same with and without it.
    """
    n = int(config.offset_calibration_samples)
    if n == 0:
        return 0.0, 0.0
    lsb, min_code, max_code = _adc_codes(config)
    noise = config.current_noise * np.random.default_rng([config.seed, 1]).standard_normal((n, 2))
    return tuple(
        float(np.mean([loop.adc_sample(0.0, noise[k, phase], config.adc_offset[phase], lsb,
                                       min_code, max_code) for k in range(n)]))
        for phase in (0, 1))


def _adc_codes(config: DriveConfig) -> tuple[float, float, float]:
    """(A per code, most negative code, most positive code); zeros without quantisation."""
    if config.adc_bits is None:
        return 0.0, 0.0, 0.0
    codes = 2 ** int(config.adc_bits)
    return 2.0 * config.adc_full_scale / codes, float(-codes // 2), float(codes // 2 - 1)


def _drive_settings(config: DriveConfig, overspeed_trip: float = 0.0) -> loop.DriveSettings:
    """The loop's settings of a resolved config; ``overspeed_trip`` in electrical rad/s."""
    spec = estimator_spec(config.estimator)
    lsb, min_code, max_code = _adc_codes(config)
    offsets = calibrated_offsets(config)
    return loop.DriveSettings(
        sample_period=float(config.sample_period),
        dc_link_voltage=float(config.dc_link_voltage),
        dead_time=float(config.dead_time),
        inverter=INVERTERS[config.inverter],
        estimator_voltage=ESTIMATOR_VOLTAGES[config.estimator_voltage],
        sensorless=bool(config.sensorless),
        discretization=config.ekf.discretization_code,
        substeps=substeps_for(config.sample_period),
        adc_lsb=float(lsb),
        adc_min_code=float(min_code),
        adc_max_code=float(max_code),
        offset_a=float(config.adc_offset[0]),
        offset_b=float(config.adc_offset[1]),
        estimator=spec.code,
        covariance_logged=min(5, spec.covariance_size),
        extra_logged=spec.extra_quantity is not None,
        second_extra_logged=spec.second_quantity is not None,
        double_update=config.pwm_update == "double",
        overmodulation=bool(config.overmodulation),
        dead_time_compensation=bool(config.dead_time_compensation),
        compensation_band=float(config.compensation_band),
        offset_correction_a=float(offsets[0]),
        offset_correction_b=float(offsets[1]),
        overcurrent_trip=float(config.overcurrent_trip or 0.0),
        overspeed_trip=float(overspeed_trip),
    )


def simulate_drive(
    plant_motor: MotorParameters,
    config: DriveConfig | None,
    speed_reference: Profile | float,
    load_torque: Profile | float,
    duration: float,
    model_motor: MotorParameters | None = None,
    plant_initial_state=None,
    estimator_initial_state=None,
    progress: Callable[[float], None] | None = None,
    raise_on_divergence: bool = True,
) -> DriveResult:
    """Simulate the speed-controlled drive in closed loop (compiled).

    Parameters
    ----------
    plant_motor : MotorParameters
        The true motor.
    config : DriveConfig or None
        Settings (defaults of :class:`DriveConfig` if None); motor-dependent
        defaults are resolved for ``model_motor``.
    speed_reference : Profile or float
        Mechanical speed reference, rpm, against time (s). It is overridden
        with zero before ``config.magnetizing_time``.
    load_torque : Profile or float
        Load torque, N m (positive opposes positive rotation).
    duration : float
        Simulated time, s (rounded to whole sample periods).
    model_motor : MotorParameters, optional
        What the controller and the EKF believe the motor is (default: the
        plant motor); for parameter-mismatch studies.
    plant_initial_state : array_like (5,), optional
        True [i_sa, i_sb, psi_ra, psi_rb, omega_r] at t = 0 (A, Wb, electrical
        rad/s); default zero (standstill, de-energised). For a flying start.
    estimator_initial_state : array_like (5,), optional
        EKF initial estimate; default ``config.ekf.initial_state``.
    progress : callable, optional
        Called with the fraction done (0 to 1) after each :data:`CHUNK_TIME`
        of simulated time.
    raise_on_divergence : bool
        If true (default) a failure of the EKF or the plant raises
        :class:`~imekf.errors.DivergenceError` with the sample index and time;
        if false the result is returned truncated, with ``diverged_at`` and
        ``divergence_message`` set.

    Returns
    -------
    DriveResult
    """
    if not isinstance(plant_motor, MotorParameters):
        raise ParameterError("plant_motor must be a MotorParameters")
    model_motor = plant_motor if model_motor is None else model_motor
    if not isinstance(model_motor, MotorParameters):
        raise ParameterError("model_motor must be a MotorParameters")
    config = (DriveConfig() if config is None else config).resolve(model_motor)
    speed_profile = as_profile("speed_reference", speed_reference)
    load_profile = as_profile("load_torque", load_torque)
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ParameterError(f"duration must be a positive number of seconds, got {duration!r}")
    T = config.sample_period
    n = max(1, int(round(duration / T)))

    model_params = model_motor.pack()
    plant_params = plant_motor.pack()
    controller = pack_controller(
        model_params, T, config.dc_link_voltage, config.current_bandwidth,
        config.speed_bandwidth, config.torque_limit, config.current_limit,
        config.flux_reference, config.flux_ramp_time, config.magnetizing_time,
        torque_limited=config.torque_limited, breakdown_factor=config.breakdown_factor,
        speed_controller=config.speed_controller,
        acceleration_feedforward=config.acceleration_feedforward,
        field_weakening_gain=config.field_weakening_gain if config.field_weakening else 0.0,
        voltage_utilisation=config.voltage_utilisation,
        overmodulation=config.overmodulation,
        injection_amplitude=config.flux_injection_amplitude,
        injection_frequency=config.flux_injection_frequency,
    )
    drive = _drive_settings(config, _overspeed_trip(config, model_motor, speed_profile))
    speed_times = speed_profile.times_array
    speed_values = model_motor.electrical_from_rpm(speed_profile.values_array)
    load_times = load_profile.times_array
    load_values = load_profile.values_array

    x = (np.zeros(5) if plant_initial_state is None
         else _state("plant_initial_state", plant_initial_state))
    x_hat = _state("estimator_initial_state",
                   config.ekf.initial_state if estimator_initial_state is None
                   else estimator_initial_state)
    workspace = make_workspace(config.estimator, config.ekf, config.estimator_settings,
                               model_motor, x_hat)
    references = loop.References(speed_times, speed_values, load_times, load_values)
    estimator = loop_estimator(int(drive.estimator))  # the loop compiled for it
    feedback_speed = x_hat[4] if config.sensorless else x[4]
    control_state = make_controller_state(controller, feedback_speed / model_motor.pole_pairs)
    memory = np.zeros(loop.N_MEMORY)
    block = np.zeros((min(n, loop.LOG_BLOCK_ROWS), loop.N_LOG))
    record = np.empty(n * loop.N_LOG)
    # without a progress callback the whole run is one compiled call with one draw of
    # the noise (the same stream as the chunks' draws, tests/simulation/test_drive.py)
    chunk = n if progress is None else max(1, int(round(CHUNK_TIME / T)))
    rng = None if chunk == n else np.random.default_rng(config.seed)
    status, index = OK, -1
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        if config.current_noise <= 0:
            noise = np.zeros((stop - start, 2))
        elif rng is None:
            noise = _sensor_noise(config.seed, n, config.current_noise)
        else:
            noise = config.current_noise * rng.standard_normal((stop - start, 2))
        status, index = loop.run_drive_logged(
            start, stop, plant_params, model_params, drive, controller, references, noise, x,
            workspace, control_state, memory, block, record, estimator,
        )
        if status != OK:
            break
        if progress is not None:
            progress(stop / n)

    diverged_at = None
    message = None
    rows = n
    fault = None
    if status in (loop.TRIP_OVERCURRENT, loop.TRIP_OVERSPEED):
        rows = int(index)
        what = (f"overcurrent: a measured phase current above {config.overcurrent_trip:.3g} A"
                if status == loop.TRIP_OVERCURRENT else
                f"overspeed: the output frequency above "
                f"{model_motor.rpm_from_electrical(drive.overspeed_trip):.0f} rpm")
        fault = (f"the drive tripped at row {index + 1} (rows counted from 1; "
                 f"t = {index * T:.6g} s) on {what}")
    elif status != OK:
        diverged_at = int(index)
        rows = diverged_at
        what = ("the plant state is not finite" if status == loop.PLANT_NOT_FINITE
                else f"{config.estimator}: {status_message(status)}")
        message = (f"drive diverged at row {index + 1} (rows counted from 1; "
                   f"t = {index * T:.6g} s): {what}")
        if raise_on_divergence:
            raise DivergenceError(message, sample_index=diverged_at, time=index * T)
    return _result(record, rows, T, plant_motor, config, diverged_at, message, fault)


_LAST_NOISE = threading.local()
"""Per thread: the last whole-run sensor noise drawn, with its (seed, periods, std)."""
NOISE_KEPT_PERIODS = 1_000_000
"""Longest run whose noise :func:`_sensor_noise` keeps for the next run (16 MB, 100 s at
10 kHz): a longer run's is not held after it."""


def _sensor_noise(seed: int, periods: int, std: float) -> np.ndarray:
    """A whole run's current-sensor noise: ``std`` x the first ``periods`` x 2 standard
    normals of ``numpy.random.default_rng(seed)``, A (phases a, b per period; read only by
    the loop).

    The last one drawn (for runs up to :data:`NOISE_KEPT_PERIODS`) is kept per thread
    and handed out again for the same (seed, periods, std): the runs of a study that
    share a seed (common random numbers, e.g. every run of a detuning grid) then draw it
    once per thread instead of once per run.
    """
    key = (int(seed), int(periods), float(std))
    last = getattr(_LAST_NOISE, "value", None)
    if last is not None and last[0] == key:
        return last[1]
    noise = std * np.random.default_rng(seed).standard_normal((periods, 2))
    _LAST_NOISE.value = (key, noise) if periods <= NOISE_KEPT_PERIODS else None
    return noise


def _overspeed_trip(config: DriveConfig, motor: MotorParameters, speed: Profile) -> float:
    """The overspeed trip of a run, electrical rad/s (0: off)."""
    if config.overspeed_trip is not None:
        return float(motor.electrical_from_rpm(config.overspeed_trip))
    top = float(np.max(np.abs(speed.values_array))) if len(speed.values_array) else 0.0
    if motor.has_nameplate:
        top = max(top, motor.rated.speed)
    return float(motor.electrical_from_rpm(OVERSPEED_TRIP_FACTOR * top)) if top > 0 else 0.0


def _result(record: np.ndarray, rows: int, T: float, motor: MotorParameters,
            config: DriveConfig, diverged_at: int | None, message: str | None,
            fault: str | None = None) -> DriveResult:
    (current, flux, speed, torque, est_current, est_flux, est_speed, covariance, speed_ref,
     flux_ref, torque_ref, current_ref, current_dq, voltage_ref, applied, load, sampled,
     extra, second_extra) = loop.record_quantities(record, rows)
    return DriveResult(
        time=np.arange(rows) * T,
        stator_current=current,
        rotor_flux=flux,
        electrical_speed=speed,
        speed_rpm=motor.rpm_from_electrical(speed),
        torque=torque,
        estimated_current=est_current,
        estimated_flux=est_flux,
        estimated_electrical_speed=est_speed,
        estimated_speed_rpm=motor.rpm_from_electrical(est_speed),
        covariance_diagonal=covariance,
        speed_reference_rpm=motor.rpm_from_electrical(speed_ref),
        flux_reference=flux_ref,
        torque_reference=torque_ref,
        current_reference_dq=current_ref,
        current_dq=current_dq,
        voltage_reference=voltage_ref,
        applied_voltage=applied,
        load_torque=load,
        sampled_current=sampled,
        estimated_extra=extra,
        estimated_second_extra=second_extra,
        config=config,
        pole_pairs=motor.pole_pairs,
        diverged_at=diverged_at,
        divergence_message=message,
        fault=fault,
    )
