"""The drive's own settings groups: :class:`SensingConfig` (what the controller and the
estimator measure) and :class:`EstimatorConfig` (what estimates the flux and the speed).

With :class:`imekf.inverter.config.InverterConfig` and the controller's
:class:`imekf.control.config.ControllerConfig` and
:class:`imekf.control.config.LimitsConfig` they make up
:class:`imekf.simulation.drive.DriveConfig`: each group is one part of a drive a drive
engineer sets up on its own (the power stage, the sensors, the loops, the limits and
protection, the observer), validated here where it is defined; the checks that span
groups (or need the sample period) are the drive's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from imekf.errors import ParameterError
from imekf.estimators.ekf import EkfConfig
from imekf.estimators.registry import EstimatorSettings, estimator_spec
from imekf.simulation import drive_loop as loop
from imekf.validation import check_choice, check_flag, check_integer, check_number, number_tuple

DEFAULT_CURRENT_NOISE = 0.02
"""A (std per phase): not in the paper; the value assumed for its experiment
(docs/corrections.md, "Values the paper does not give")."""
DEFAULT_ADC_BITS = 12
"""The ADC of a TMS320LF2407A (10 bits there; 12 bits is the common C2000 part
and the value assumed for the paper's experiment, docs/corrections.md)."""
ADC_FULL_SCALE_FACTOR = 2.5
"""ADC range +-(this x rated peak current): room for the 1.5 x rated current
limit and for transients, at about 8 mA per code on the 2.2 kW motors."""
ESTIMATOR_VOLTAGES = {"commanded": loop.FEED_COMMANDED, "true-average": loop.FEED_TRUE_AVERAGE,
                      "reconstructed": loop.FEED_RECONSTRUCTED}
"""``SensingConfig.estimator_voltage`` names and their loop codes."""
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
"""The EKF settings of :class:`EstimatorConfig` by default: :class:`EkfConfig`'s Q, R
and filter model with :data:`STANDSTILL_COVARIANCE`."""

SENSING = "drive.sensing"
"""How messages name these settings (the scenario table ``[drive.sensing]``)."""


@dataclass(frozen=True)
class SensingConfig:
    """The current sensors, their ADC and calibration, and what else the drive measures
    or feeds its estimator (SI units; validated when built).

    Parameters
    ----------
    current_noise : float
        Std of the current-sensor noise on each measured phase, A
        (:data:`DEFAULT_CURRENT_NOISE`); zero allowed.
    adc_bits : int or None
        ADC resolution, 2 to 32 (:data:`DEFAULT_ADC_BITS`); None: no quantisation.
    adc_full_scale : float or None
        ADC range +-full scale, A; None: :data:`ADC_FULL_SCALE_FACTOR` x rated
        peak current.
    adc_offset : tuple of 2 float
        Offset of the phase a and phase b current channels, A (default none).
    offset_calibration_samples : int
        Current-sensor offset calibration at power-up: this many ADC samples of each
        phase with the inverter off (zero current) are averaged before t = 0 and the
        mean is subtracted from every reading, as drives do. 0 (default): none.
    estimator_voltage : str
        Voltage fed to the estimator: ``"commanded"`` (default: the reference sent to
        the inverter, known to the DSP, used for the period it was applied in)
        or ``"true-average"`` (the average the inverter really applied, as a
        voltage measurement would give: an oracle, kept as a reference line) or
        ``"reconstructed"`` (what a drive can compute: from the duty cycles loaded for
        the period, the DC link and the measured currents, with the drive's model of its
        inverter, ``[drive.inverter] compensation_*``,
        :func:`imekf.inverter.svm.average_voltage_with_errors`).
    sensorless : bool
        True (default): the controller uses the estimator's flux angle and speed;
        False: the true rotor-flux angle and speed (ideal flux and speed sensors).
    """

    current_noise: float = DEFAULT_CURRENT_NOISE
    adc_bits: int | None = DEFAULT_ADC_BITS
    adc_full_scale: float | None = None
    adc_offset: tuple[float, float] = (0.0, 0.0)
    offset_calibration_samples: int = 0
    estimator_voltage: str = "commanded"
    sensorless: bool = True

    def __post_init__(self) -> None:
        check_number(SENSING, "current_noise", self.current_noise, allow_zero=True)
        check_integer(SENSING, "adc_bits", self.adc_bits, minimum=2, maximum=32,
                      allow_none=True)
        check_number(SENSING, "adc_full_scale", self.adc_full_scale, allow_none=True)
        object.__setattr__(self, "adc_offset",
                           number_tuple(SENSING, "adc_offset", self.adc_offset, 2))
        check_integer(SENSING, "offset_calibration_samples", self.offset_calibration_samples,
                      minimum=0, maximum=10_000_000)
        check_choice(SENSING, "estimator_voltage", self.estimator_voltage,
                     list(ESTIMATOR_VOLTAGES))
        check_flag(SENSING, "sensorless", self.sensorless)


@dataclass(frozen=True)
class EstimatorConfig:
    """What gives the controller its flux angle and speed when sensorless, and its
    settings (validated when built).

    Parameters
    ----------
    name : str
        A name of :data:`imekf.estimators.registry.REGISTRY` (default ``"ekf"``, the
        paper's filter). ``current-model`` uses the true speed.
    ekf : EkfConfig
        Q, R, P0, initial state and filter model of the EKF and its variants (default
        :data:`DEFAULT_EKF`: the P0 of a known standstill start). Its sample period is
        unset (it takes the drive's) or the drive's (checked by the drive); its
        ``zoh_reuse_tolerance`` is 0: the closed loop runs the exact ZOH step.
    settings : EstimatorSettings
        Settings of the estimators other than the paper's EKF (MRAS, UKF, ...).
    """

    name: str = "ekf"
    ekf: EkfConfig = DEFAULT_EKF
    settings: EstimatorSettings = field(default_factory=EstimatorSettings)

    def __post_init__(self) -> None:
        estimator_spec(self.name, "drive.estimator")
        if not isinstance(self.ekf, EkfConfig):
            raise ParameterError(f"drive.ekf must be an EkfConfig, got {self.ekf!r}")
        if self.ekf.zoh_reuse_tolerance != 0.0:  # refused rather than silently not used
            raise ParameterError(
                f"ekf.zoh_reuse_tolerance = {self.ekf.zoh_reuse_tolerance!r}: the closed loop "
                "runs the exact ZOH step (the reuse is for records: imekf estimate, "
                "run_ekf); set it to 0 or remove it")
        if not isinstance(self.settings, EstimatorSettings):
            raise ParameterError("drive.estimator.settings must be an EstimatorSettings")
