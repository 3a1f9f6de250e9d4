"""The inverter's voltage-error curve from a DC staircase, against the plant's inverter:
dead time, threshold voltage, on-state resistance and the smooth sign's i_c are set in
the simulated inverter and recovered (u_0 = u_dc T_d / T + u_th; R_s + r_on)."""

import math

import numpy as np
import pytest

from imekf.identify import runs
from imekf.identify.circuit import InverseGamma
from imekf.identify.designed import fit_dc, fit_single_axis
from imekf.identify.inverter_curve import (
    axis_error,
    compensation_settings,
    fit_inverter_curve,
)
from imekf.inverter.config import InverterConfig
from imekf.inverter.svm import duty_error
from imekf.motor.motor_file import load_motor

T = 1e-4
REAL = {"dead_time": 2e-6, "sign_current": 0.21, "threshold_voltage": 1.0,
        "on_resistance": 0.1}
"""The plant's inverter: motulator's smooth-sign dead time, a 2.2 kW IGBT module's drops."""


@pytest.fixture(scope="module")
def motor():
    return load_motor("motulator-2.2kw")


def u_dc(motor):
    return math.sqrt(2.0) * motor.rated.voltage


def truth_u0(motor, inverter):
    return u_dc(motor) * inverter["dead_time"] / T + inverter.get("threshold_voltage", 0.0)


def staircase(motor, seed=0, **inverter):
    return runs.dc_test_log(motor, levels=runs.DC_CURVE_LEVELS, hold=1.0, seed=seed,
                            **inverter)


def test_the_curve_fit_recovers_a_noise_free_curve_exactly():
    axis = (math.cos(0.3), math.sin(0.3))
    current = np.array([0.3, 0.7, 1.5, 3.0, 5.0])
    voltage = 2.5 * current + axis_error(current, axis, 9.0, 0.3)
    curve = fit_inverter_curve(current, voltage, np.full(5, 1e-3), axis)
    assert curve.resistance.value == pytest.approx(2.5, rel=1e-6)
    assert curve.voltage_error.value == pytest.approx(9.0, rel=1e-6)
    assert curve.sign_current.value == pytest.approx(0.3, rel=1e-5)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_real_inverter_is_recovered_within_its_intervals(motor, seed):
    fit = fit_dc(staircase(motor, seed=seed, **REAL))
    curve = fit.inverter_curve
    checks = ((curve.voltage_error, truth_u0(motor, REAL), 0.005),
              (curve.sign_current, REAL["sign_current"], 0.02),
              (curve.resistance, motor.stator_resistance + REAL["on_resistance"], 0.005))
    for estimate, truth, tolerance in checks:
        assert abs(estimate.value - truth) <= estimate.half_width, (estimate, truth)
        assert estimate.value == pytest.approx(truth, rel=tolerance)
    # the DC fit's R_s is the curve's (the on-state resistance in it), the keys reported
    assert fit.parameters["stator_resistance"] == curve.resistance
    assert fit.parameters["inverter_voltage_error"] == curve.voltage_error
    assert fit.parameters["inverter_sign_current"] == curve.sign_current
    assert fit.residual_rms < 0.03  # the sensor noise, 0.02 A


def test_a_hard_sign_gives_a_zero_sign_current(motor):
    fit = fit_dc(staircase(motor, dead_time=3e-6))
    curve = fit.inverter_curve
    assert curve.sign_current.value < 0.02
    assert curve.voltage_error.value == pytest.approx(u_dc(motor) * 3e-6 / T, rel=0.005)
    assert curve.resistance.value == pytest.approx(motor.stator_resistance, rel=0.005)


def test_the_curve_holds_along_any_axis(motor):
    """A staircase along phase b: each phase carries another share; same u_0 and i_c."""
    axis = np.array([math.cos(2 * math.pi / 3), math.sin(2 * math.pi / 3)])
    peak = math.sqrt(2.0) * motor.rated.current
    per_level = int(round(1.0 / T))
    ref = np.concatenate([np.outer(np.full(per_level, level * peak), axis)
                          for level in runs.DC_CURVE_LEVELS])
    curve = fit_dc(runs.current_controlled_log(motor, ref, **REAL)).inverter_curve
    assert curve.voltage_error.value == pytest.approx(truth_u0(motor, REAL), rel=0.005)
    assert curve.sign_current.value == pytest.approx(REAL["sign_current"], rel=0.02)


def test_the_compensation_settings_give_the_plants_error(motor):
    """The settings written for the drive reproduce the plant's per-leg error at the
    plant's DC link (the on-state resistance is in R_s, so left out on both sides)."""
    curve = fit_dc(staircase(motor, **REAL)).inverter_curve
    settings = compensation_settings(curve)
    config = InverterConfig(model="switched", dead_time_compensation=True, **settings)
    v = u_dc(motor)
    for current in (-5.0, -0.5, -0.1, 0.05, 0.2, 1.0, 8.0):
        truth = v * duty_error(current, v, REAL["dead_time"], T, REAL["sign_current"],
                               REAL["threshold_voltage"], 0.0)
        model = v * duty_error(current, v, config.compensation_dead_time, T,
                               config.compensation_sign_current,
                               config.compensation_threshold_voltage, 0.0)
        assert model == pytest.approx(truth, rel=0.01, abs=0.02)


def test_two_levels_give_todays_fit(motor):
    """Two levels: no curve, the keys and the line fit of before."""
    fit = fit_dc(runs.dc_test_log(motor, hold=1.0, dead_time=2e-6))
    assert fit.inverter_curve is None
    assert set(fit.parameters) == {"stator_resistance", "voltage_error"}


def test_the_single_axis_fit_uses_the_curve(motor):
    """A real inverter's soft sign: the curve removes each sample's error, the constant of
    the two-level DC test does not (its residual is ten times the noise)."""
    curve = fit_dc(staircase(motor, **REAL)).inverter_curve
    sa = runs.standstill_test_log(motor, duration=2.0, dwells=(0.002, 0.15), **REAL)
    rs = curve.resistance.value
    fit = fit_single_axis(sa, rs, float(curve.axis_error(5.0)[0]), curve)
    truth = InverseGamma.from_motor(motor)
    for key in ("leakage_inductance", "rotor_resistance", "magnetizing_inductance"):
        assert fit.parameters[key].value == pytest.approx(getattr(truth, key), rel=0.01), key
    assert fit.residual_rms < 0.03
    constant = fit_single_axis(sa, rs, float(curve.axis_error(5.0)[0]))
    assert constant.residual_rms > 0.1
