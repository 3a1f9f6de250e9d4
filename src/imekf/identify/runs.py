"""The identification runs, as a drive performs them, on imekf's own plant.

Each function below is one run of the commissioning sequence documented in
``docs/identify.md``; it drives the RK4 plant (:mod:`imekf.motor.plant`)
through an inverter model (averaged, or switched with dead time) and the
current sensors (noise, 12-bit ADC) and returns the log the drive would write,
in the format of ``imekf estimate`` (:class:`~imekf.logs.reading.LoggedData`,
"applied-from" timing: the voltage in row k is the one the DSP commanded for
[t_k, t_k+1), the current the one it sampled at t_k). The logs hold the
*commanded* voltage, as a real drive's do: the inverter's voltage error (dead
time) is in the plant, not in the log.

1. :func:`dc_test_log`: standstill, DC current along phase a at two or more
   levels, each held until the rotor flux has settled (at three or more, e.g.
   :data:`DC_CURVE_LEVELS`, the inverter's voltage-error curve);
2. :func:`standstill_test_log`: standstill, current steps along phase a
   (alpha axis, no torque) with dwell times from milliseconds to seconds;
3. :func:`no_load_log`: the drive runs the unloaded motor at a constant speed
   (the closed loop of :func:`imekf.simulation.drive.simulate_drive`);
4. :func:`running_log`: a start-up plus a load step with measured speed
   (encoder), for :mod:`imekf.identify.running`.

The current controller of the standstill runs is a PI in the stationary frame
with the one-period computation delay of a DSP (gains kp = alpha_c sigma L_s,
ki = alpha_c R_s from the plant: a real drive tunes them from rough values;
the identification never reads them).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from imekf.errors import ParameterError
from imekf.frames import clarke, inverse_clarke
from imekf.inverter.svm import (
    MAX_SWITCHED_SEGMENTS,
    average_voltage,
    duty_cycles,
    limit_voltage,
    switched_segments,
)
from imekf.io.tables import write_table
from imekf.logs.reading import LoggedData
from imekf.motor.parameters import MotorParameters
from imekf.motor.plant import rk4_advance, substeps_for
from imekf.precompiled import njit
from imekf.simulation.drive import (
    DEFAULT_SAMPLE_PERIOD,
    DriveConfig,
    default_dc_link_voltage,
    simulate_drive,
)
from imekf.simulation.drive_config import (
    ADC_FULL_SCALE_FACTOR,
    DEFAULT_ADC_BITS,
    DEFAULT_CURRENT_NOISE,
)
from imekf.simulation.drive_loop import adc_sample
from imekf.simulation.profiles import Profile

DEFAULT_TEST_CURRENT = 0.8
"""Test current of the standstill runs, x rated peak current: enough signal over
the voltage error of the inverter, below the rated thermal load."""
DEFAULT_DC_LEVELS = (0.4, 0.8)
"""DC test current levels, x rated peak current: two levels a factor 2 apart
give the slope (R_s) and the intercept (voltage error)."""
DC_CURVE_LEVELS = (0.08, 0.16, 0.3, 0.5, 0.8)
"""DC test levels for the inverter's voltage-error curve, x rated peak current: the
lowest puts phases b and c at 0.04 x rated peak (0.28 A on a 2.2 kW motor), where a
real inverter's error is well below its high-current value; adjacent levels 10 % of
the top apart or more (so :func:`imekf.identify.checks.held_levels` tells them apart)."""
DEFAULT_DC_HOLD = 8.0
"""s per DC level: five rotor time constants of a motor with tau_r up to 1.6 s
(the paper's motor has 1.43 s); the fit uses the settled last quarter."""
DEFAULT_STANDSTILL_DURATION = 8.0
"""s of current steps in the single-axis test (several rotor time constants
of motors with tau_r up to 1.6 s)."""
DEFAULT_STANDSTILL_DWELLS = (0.002, 1.5)
"""Shortest and longest dwell time of the steps, s (log-uniform): the short
ones excite sigma L_s, the long ones the rotor time constant."""
DEFAULT_STANDSTILL_LEVELS = (0.3, 1.0)
"""Low and high step levels, x the test current: one current sign throughout,
so the inverter's voltage error is the DC test's constant."""
DEFAULT_CURRENT_BANDWIDTH = 2.0 * math.pi * 300.0
"""rad/s: current loop of the standstill runs (300 Hz, 1/33 of the sampling rate)."""
DEFAULT_NO_LOAD_SPEED = 0.8
"""No-load run speed, x rated speed (voltage room for the controller)."""


def _adc_settings(motor: MotorParameters, adc_bits: int | None,
                  adc_full_scale: float | None) -> tuple[float, float, float]:
    if adc_bits is None:
        return 0.0, 0.0, 0.0
    full = (ADC_FULL_SCALE_FACTOR * math.sqrt(2.0) * motor.nameplate("the ADC range").current
            if adc_full_scale is None else adc_full_scale)
    codes = 2 ** int(adc_bits)
    return 2.0 * full / codes, float(-codes // 2), float(codes // 2 - 1)


@njit(cache=True)
def _current_controlled(params, reference, T, u_dc, dead_time, sign_current, threshold,
                        on_resistance, kp, ki, noise, lsb, min_code, max_code, n_substeps,
                        voltage_log, current_log):
    """Standstill run under stationary-frame PI current control (arrays filled in place)."""
    x = np.zeros(5)
    seg_duration = np.zeros(MAX_SWITCHED_SEGMENTS)
    seg_u_alpha = np.zeros(MAX_SWITCHED_SEGMENTS)
    seg_u_beta = np.zeros(MAX_SWITCHED_SEGMENTS)
    u_next_a = 0.0
    u_next_b = 0.0
    int_a = 0.0
    int_b = 0.0
    for k in range(reference.shape[0]):
        i_a, i_b, _ = inverse_clarke(x[0], x[1])
        s_a = adc_sample(i_a, noise[k, 0], 0.0, lsb, min_code, max_code)
        s_b = adc_sample(i_b, noise[k, 1], 0.0, lsb, min_code, max_code)
        z_sa, z_sb = clarke(s_a, s_b, -s_a - s_b)
        current_log[k, 0] = z_sa
        current_log[k, 1] = z_sb
        u_a = u_next_a
        u_b = u_next_b
        voltage_log[k, 0] = u_a
        voltage_log[k, 1] = u_b
        # PI at t_k, applied over [t_k+1, t_k+2); the integrator stops at the limit
        e_a = reference[k, 0] - z_sa
        e_b = reference[k, 1] - z_sb
        c_a = kp * e_a + int_a + ki * T * e_a
        c_b = kp * e_b + int_b + ki * T * e_b
        l_a, l_b = limit_voltage(c_a, c_b, u_dc)
        if l_a == c_a and l_b == c_b:
            int_a += ki * T * e_a
            int_b += ki * T * e_b
        u_next_a = l_a
        u_next_b = l_b
        # plant over [t_k, t_k+1)
        d_a, d_b, d_c = duty_cycles(u_a, u_b, u_dc)
        if dead_time > 0.0 or threshold > 0.0 or on_resistance > 0.0:
            p_a, p_b, p_c = inverse_clarke(x[0], x[1])
            count = switched_segments(d_a, d_b, d_c, u_dc, dead_time, p_a, p_b, p_c, T,
                                      seg_duration, seg_u_alpha, seg_u_beta, sign_current,
                                      threshold, on_resistance)
            for s in range(count):
                steps = max(1, int(math.ceil(n_substeps * seg_duration[s] / T - 1e-9)))
                rk4_advance(x, seg_u_alpha[s], seg_u_beta[s], 0.0, False, params,
                            seg_duration[s], steps)
        else:
            v_a, v_b = average_voltage(d_a, d_b, d_c, u_dc)
            rk4_advance(x, v_a, v_b, 0.0, False, params, T, n_substeps)


def current_controlled_log(
    motor: MotorParameters,
    reference: np.ndarray,
    sample_period: float = DEFAULT_SAMPLE_PERIOD,
    dead_time: float = 0.0,
    dc_link_voltage: float | None = None,
    sign_current: float = 0.0,
    threshold_voltage: float = 0.0,
    on_resistance: float = 0.0,
    current_noise: float = DEFAULT_CURRENT_NOISE,
    adc_bits: int | None = DEFAULT_ADC_BITS,
    adc_full_scale: float | None = None,
    current_bandwidth: float = DEFAULT_CURRENT_BANDWIDTH,
    seed: int = 0,
) -> LoggedData:
    """Log of a current-controlled run from standstill (the plant starts de-energised).

    Parameters
    ----------
    motor : MotorParameters
        The plant.
    reference : ndarray, shape (N, 2)
        Alpha-beta current reference at each sample, A.
    sample_period : float
        T, s (sampling, control and PWM period).
    dead_time : float
        Inverter dead time, s; zero (and no device drops): averaged inverter, else the
        switched model (:func:`imekf.inverter.svm.switched_segments`).
    dc_link_voltage : float, optional
        V; default from the nameplate (:func:`imekf.simulation.drive.default_dc_link_voltage`).
    sign_current : float
        i_c of the smooth current sign of the dead-time error, A (0: the hard sign).
    threshold_voltage : float
        Threshold voltage of the conducting switch or diode, V.
    on_resistance : float
        Its on-state resistance, ohm.
    current_noise : float
        Sensor noise std per phase, A.
    adc_bits : int or None
        ADC resolution (None: no quantisation).
    adc_full_scale : float, optional
        ADC range +-A; default 2.5 x rated peak current.
    current_bandwidth : float
        Current-loop bandwidth, rad/s.
    seed : int
        Seed of the sensor noise.
    """
    ref = np.ascontiguousarray(reference, dtype=np.float64)
    if ref.ndim != 2 or ref.shape[1] != 2:
        raise ParameterError(f"reference must have shape (N, 2), got {ref.shape}")
    if not 0.0 <= dead_time < sample_period:
        raise ParameterError(f"dead_time must be in [0, sample_period), got {dead_time!r}")
    for key, value in (("sign_current", sign_current), ("threshold_voltage", threshold_voltage),
                       ("on_resistance", on_resistance)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ParameterError(f"{key} must be a non-negative finite number, got {value!r}")
    u_dc = default_dc_link_voltage(motor) if dc_link_voltage is None else float(dc_link_voltage)
    lsb, lo, hi = _adc_settings(motor, adc_bits, adc_full_scale)
    n = ref.shape[0]
    noise = current_noise * np.random.default_rng(seed).standard_normal((n, 2))
    voltage = np.zeros((n, 2))
    current = np.zeros((n, 2))
    kp = current_bandwidth * motor.transient_inductance
    ki = current_bandwidth * motor.stator_resistance
    _current_controlled(motor.pack(), ref, sample_period, u_dc, dead_time, float(sign_current),
                        float(threshold_voltage), float(on_resistance), kp, ki, noise, lsb,
                        lo, hi, substeps_for(sample_period), voltage, current)
    return LoggedData(time=np.arange(n) * sample_period, stator_voltage=voltage,
                      stator_current=current, measured_speed_rpm=None,
                      sample_period=sample_period)


def _test_current(motor: MotorParameters, test_current: float | None) -> float:
    if test_current is not None:
        return float(test_current)
    return DEFAULT_TEST_CURRENT * math.sqrt(2.0) * motor.nameplate("the test current").current


def dc_test_log(
    motor: MotorParameters,
    levels: tuple[float, ...] = DEFAULT_DC_LEVELS,
    hold: float = DEFAULT_DC_HOLD,
    test_current: float | None = None,
    **options,
) -> LoggedData:
    """Run 1, the DC test: DC current along phase a at each level, held ``hold`` s.

    Parameters
    ----------
    motor : MotorParameters
        The plant.
    levels : tuple of float
        Levels, x ``test_current`` / :data:`DEFAULT_TEST_CURRENT` (i.e. x rated
        peak current by default, :data:`DEFAULT_DC_LEVELS`).
    hold : float
        Time at each level, s (:data:`DEFAULT_DC_HOLD`).
    test_current : float, optional
        A peak for level 1.0 / DEFAULT_TEST_CURRENT; default from the nameplate.
    **options
        Passed to :func:`current_controlled_log` (sample_period, dead_time, ...).
    """
    T = options.get("sample_period", DEFAULT_SAMPLE_PERIOD)
    unit = _test_current(motor, test_current) / DEFAULT_TEST_CURRENT
    per_level = int(round(hold / T))
    ref = np.zeros((per_level * len(levels), 2))
    for j, level in enumerate(levels):
        ref[j * per_level:(j + 1) * per_level, 0] = level * unit
    return current_controlled_log(motor, ref, **options)


def standstill_reference(n: int, sample_period: float, current: float,
                         levels: tuple[float, float] = DEFAULT_STANDSTILL_LEVELS,
                         dwells: tuple[float, float] = DEFAULT_STANDSTILL_DWELLS,
                         seed: int = 1) -> np.ndarray:
    """Alpha-axis step sequence of the single-axis test, shape (n, 2), A.

    Alternates between ``levels[0]`` and ``levels[1]`` x ``current`` with dwell
    times log-uniform in ``dwells`` (s); starts with a step from zero.
    """
    rng = np.random.default_rng(seed)
    ref = np.zeros((n, 2))
    k = 0
    high = True
    while k < n:
        dwell = math.exp(rng.uniform(math.log(dwells[0]), math.log(dwells[1])))
        m = max(1, int(round(dwell / sample_period)))
        ref[k:k + m, 0] = (levels[1] if high else levels[0]) * current
        high = not high
        k += m
    return ref


def standstill_test_log(
    motor: MotorParameters,
    duration: float = DEFAULT_STANDSTILL_DURATION,
    test_current: float | None = None,
    levels: tuple[float, float] = DEFAULT_STANDSTILL_LEVELS,
    dwells: tuple[float, float] = DEFAULT_STANDSTILL_DWELLS,
    **options,
) -> LoggedData:
    """Run 2, the single-axis standstill test: current steps along phase a (no torque).

    Parameters
    ----------
    motor : MotorParameters
        The plant.
    duration : float
        s (:data:`DEFAULT_STANDSTILL_DURATION`).
    test_current : float, optional
        A peak of the high level; default :data:`DEFAULT_TEST_CURRENT` x rated peak.
    levels, dwells : tuple of 2 float
        See :func:`standstill_reference`.
    **options
        Passed to :func:`current_controlled_log`.
    """
    T = options.get("sample_period", DEFAULT_SAMPLE_PERIOD)
    n = int(round(duration / T))
    ref = standstill_reference(n, T, _test_current(motor, test_current), levels, dwells)
    return current_controlled_log(motor, ref, **options)


def _drive_log(motor: MotorParameters, config: DriveConfig, speed: Profile | float,
               load: Profile | float, duration: float, with_speed: bool) -> LoggedData:
    result = simulate_drive(motor, config, speed, load, duration)
    commanded = np.vstack((np.zeros((1, 2)), result.voltage_reference[:-1]))
    return LoggedData(time=result.time, stator_voltage=commanded,
                      stator_current=result.sampled_current,
                      measured_speed_rpm=result.speed_rpm if with_speed else None,
                      sample_period=result.config.sample_period)


def no_load_log(
    motor: MotorParameters,
    speed_rpm: float | None = None,
    duration: float = 3.0,
    with_speed: bool = False,
    config: DriveConfig | None = None,
    flux_reference: float | None = None,
) -> LoggedData:
    """Run 3, the no-load run: the drive holds a constant speed with no load.

    Parameters
    ----------
    motor : MotorParameters
        The plant (the drive's controller and EKF use it too).
    speed_rpm : float, optional
        Speed, rpm; default :data:`DEFAULT_NO_LOAD_SPEED` x rated speed.
    duration : float
        s, including magnetising and a 1 s ramp; the fit uses the settled end.
    with_speed : bool
        Log the measured speed (``speed_rpm`` column) as an encoder would.
    config : DriveConfig, optional
        Drive settings (default: the drive's defaults, 12-bit ADC, 0.02 A noise).
    flux_reference : float, optional
        Rotor flux reference of the drive, Wb (a no-load run per flux level gives the
        magnetising curve, :mod:`imekf.identify.saturation`); default: the config's.
    """
    speed = (DEFAULT_NO_LOAD_SPEED * motor.nameplate("the no-load speed").speed
             if speed_rpm is None else speed_rpm)
    cfg = DriveConfig() if config is None else config
    if flux_reference is not None:
        cfg = dataclasses.replace(cfg, controller=dataclasses.replace(
            cfg.controller, flux_reference=float(flux_reference)))
    start = cfg.controller.magnetizing_time
    profile = Profile((start, start + 1.0), (0.0, speed))
    return _drive_log(motor, cfg, profile, 0.0, duration, with_speed)


def running_log(
    motor: MotorParameters,
    speed_rpm: float | None = None,
    load: float = 0.8,
    duration: float = 3.0,
    config: DriveConfig | None = None,
) -> LoggedData:
    """Run 4, a running log with measured speed: start-up, then a load step.

    Parameters
    ----------
    motor : MotorParameters
        The plant.
    speed_rpm : float, optional
        Speed after the start-up ramp, rpm; default 0.8 x rated speed.
    load : float
        Load step, x rated torque, at 60 % of ``duration``.
    duration : float
        s.
    config : DriveConfig, optional
        Drive settings.
    """
    speed = 0.8 * motor.nameplate("the running speed").speed if speed_rpm is None else speed_rpm
    cfg = DriveConfig() if config is None else config
    start = cfg.controller.magnetizing_time
    profile = Profile((start, start + 1.0), (0.0, speed))
    t_load = 0.6 * duration
    torque = load * motor.rated_torque
    load_profile = Profile((0.0, t_load, t_load + 1e-4), (0.0, 0.0, torque))
    return _drive_log(motor, cfg, profile, load_profile, duration, True)


def log_columns(log: LoggedData) -> dict[str, np.ndarray]:
    """A log as the columns of the ``imekf estimate`` format (t, u_alpha, ..., speed_rpm)."""
    columns = {
        "t": log.time,
        "u_alpha": log.stator_voltage[:, 0],
        "u_beta": log.stator_voltage[:, 1],
        "i_alpha": log.stator_current[:, 0],
        "i_beta": log.stator_current[:, 1],
    }
    if log.measured_speed_rpm is not None:
        columns["speed_rpm"] = log.measured_speed_rpm
    return columns


def write_log(log: LoggedData, path) -> Path:
    """Write a log in the ``imekf estimate`` format (.csv or .parquet), atomically."""
    return write_table(path, log_columns(log))
