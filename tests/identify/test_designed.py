"""The designed tests on the three shipped motors: Rs within 1 %, sigma Ls, Rr, Lm within 3 %.

The plant has a switched inverter with 2 us dead time, a 12-bit ADC and 0.02 A noise;
the logs hold the commanded voltage (tests/identify/conftest.py).
"""

import numpy as np
import pytest
from identify_data import MOTORS, PLANT_SPLIT, designed_logs

from imekf.identify.circuit import InverseGamma
from imekf.identify.designed import fit_dc, fit_single_axis
from imekf.identify.session import identify


@pytest.mark.parametrize("name", MOTORS)
def test_designed_tests_recover_the_plant(name):
    motor, dc, sa, nl = designed_logs(name)
    result = identify([dc, sa, nl], pole_pairs=motor.pole_pairs, inertia=motor.inertia,
                      split=PLANT_SPLIT[name])
    assert [f.kind for f in result.fits] == ["dc", "single-axis", "no-load"]
    truth = InverseGamma.from_motor(motor)
    p = result.parameters
    assert p["stator_resistance"].value == pytest.approx(truth.stator_resistance, rel=0.01)
    assert p["leakage_inductance"].value == pytest.approx(truth.leakage_inductance, rel=0.03)
    assert p["rotor_resistance"].value == pytest.approx(truth.rotor_resistance, rel=0.03)
    assert p["magnetizing_inductance"].value == pytest.approx(truth.magnetizing_inductance,
                                                              rel=0.03)
    identified = result.motor
    for key in ("rotor_resistance", "magnetizing_inductance", "transient_inductance",
                "stator_inductance", "rotor_inductance"):
        assert getattr(identified, key) == pytest.approx(getattr(motor, key), rel=0.03), key
    assert result.poorly_determined == []
    for fit in result.fits:  # residuals at the level of the 0.02 A sensor noise
        assert fit.residual_rms < 0.06


@pytest.mark.parametrize("name", MOTORS)
def test_dead_time_voltage_error_from_the_intercept(name):
    motor, dc, _, _ = designed_logs(name)
    fit = fit_dc(dc)
    rs = fit.parameters["stator_resistance"].value
    assert rs == pytest.approx(motor.stator_resistance, rel=0.03)
    # dead time 2 us of 100 us on a DC link of sqrt(2) x rated voltage, current along
    # phase a: the alpha voltage falls by (4/3) u_dc t_d / T
    u_dc = round(np.sqrt(2) * motor.rated.voltage)
    assert fit.parameters["voltage_error"].value == pytest.approx(4 / 3 * u_dc * 0.02,
                                                                  rel=0.02)
    # without the intercept (voltage / current at one level) Rs would be far off
    level = dc.stator_current[: dc.time.size // 2, 0]
    volts = dc.stator_voltage[: dc.time.size // 2, 0]
    naive = volts[-1000:].mean() / level[-1000:].mean()
    assert abs(naive / motor.stator_resistance - 1) > 0.1


def test_intervals_cover_the_scatter_of_repeated_tests():
    """Independent noise seeds: the spread of R_s is within the reported interval."""
    from imekf.identify import runs
    from imekf.motor.motor_file import load_motor

    motor = load_motor("motulator-2.2kw")
    fits = [fit_dc(runs.dc_test_log(motor, hold=0.6, seed=seed)) for seed in range(6)]
    values = np.array([f.parameters["stator_resistance"].value for f in fits])
    half = np.mean([f.parameters["stator_resistance"].half_width for f in fits])
    assert np.std(values, ddof=1) * 1.96 < 2.5 * half
    assert np.std(values, ddof=1) * 1.96 > 0.2 * half


def test_single_axis_alone_fits_rs_and_the_voltage_error(motulator_logs):
    motor, _, sa, _ = motulator_logs
    fit = fit_single_axis(sa)  # no DC test: R_s and the dead-time voltage error free
    assert fit.parameters["stator_resistance"].value == pytest.approx(motor.stator_resistance,
                                                                      rel=0.01)
    u_dc = round(np.sqrt(2) * motor.rated.voltage)
    assert fit.parameters["voltage_error"].value == pytest.approx(4 / 3 * u_dc * 0.02,
                                                                  rel=0.02)
    assert fit.residual_rms < 0.06  # the model with the voltage error describes the log


def test_the_voltage_error_has_the_sign_of_the_current():
    """Steps of negative current: the dead time's voltage error is against the current
    again, so the fit finds the same positive error (applied with the current's sign)."""
    from imekf.identify import runs
    from imekf.motor.motor_file import load_motor

    motor = load_motor("motulator-2.2kw")
    log = runs.standstill_test_log(motor, duration=1.0, test_current=-4.0,
                                   dwells=(0.002, 0.15), dead_time=2e-6)
    assert np.all(log.stator_current[10:, 0] < 0)
    fit = fit_single_axis(log)
    u_dc = round(np.sqrt(2) * motor.rated.voltage)
    assert fit.parameters["voltage_error"].value == pytest.approx(4 / 3 * u_dc * 0.02,
                                                                  rel=0.03)
    assert fit.parameters["stator_resistance"].value == pytest.approx(motor.stator_resistance,
                                                                      rel=0.02)
    assert fit.residual_rms < 0.06


def test_inertia_and_friction_from_the_no_load_start_up():
    """simscape-4kw has friction; the no-load run with speed_rpm logs its start-up."""
    from imekf.identify import runs

    motor, dc, sa, _ = designed_logs("simscape-4kw")
    nl = runs.no_load_log(motor, with_speed=True)
    result = identify([dc, sa, nl])  # pole pairs from the speed, inertia from the start-up
    assert result.motor.pole_pairs == motor.pole_pairs
    assert result.motor.inertia == pytest.approx(motor.inertia, rel=0.03)
    assert result.motor.friction == pytest.approx(motor.friction, rel=0.05)
    assert result.origin["inertia"] == "no-load"
    inertia, friction = result.parameters["inertia"], result.parameters["friction"]
    assert (inertia.unit, friction.unit) == ("kg m^2", "N m s/rad")
    assert 0 < inertia.half_width < 0.01 * motor.inertia
    assert 0 < friction.half_width < 0.05 * motor.friction


def test_no_load_impedance_of_the_inverse_gamma_circuit_by_hand():
    """Z = R_s + j w L_sigma + (j w L_M parallel R_R w / w_slip): at zero slip the rotor
    branch is open (Z = R_s + j w L_s), at standstill slip (w_slip = w) it is R_R."""
    from imekf.identify.designed import no_load_impedance

    rs, rr, l_sigma, l_m, w = 3.7, 2.1, 0.021, 0.224, 2 * np.pi * 40
    assert no_load_impedance(rs, rr, l_sigma, l_m, w, 0.0) == pytest.approx(
        complex(rs, w * (l_sigma + l_m)), rel=1e-15)
    jx = 1j * w * l_m
    assert no_load_impedance(rs, rr, l_sigma, l_m, w, w) == pytest.approx(
        rs + 1j * w * l_sigma + jx * rr / (jx + rr), rel=1e-15)
    slip = 0.01 * w
    r = rr * w / slip
    assert no_load_impedance(rs, rr, l_sigma, l_m, w, slip) == pytest.approx(
        rs + 1j * w * l_sigma + 1 / (1 / jx + 1 / r), rel=1e-12)


def _rotated(log, degrees):
    """The same standstill test with its axis turned by ``degrees`` (an isotropic
    machine: the same currents along the new axis)."""
    import dataclasses
    import math

    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    turn = np.array([[c, -s], [s, c]])
    return dataclasses.replace(log, stator_voltage=log.stator_voltage @ turn.T,
                               stator_current=log.stator_current @ turn.T)


def _with_off_axis_current(log, share, degrees):
    """``log`` turned by ``degrees`` plus a current across the axis whose RMS is ``share``
    x the on-axis RMS: a 5 Hz sine made orthogonal (over the record) to the on-axis
    current, so the principal axis stays where it was."""
    import dataclasses
    import math

    turned = _rotated(log, degrees)
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    axis, across = np.array([c, s]), np.array([-s, c])
    i = turned.stator_current @ axis
    w = np.sin(2 * math.pi * 5.0 * turned.time)
    w = w - (w @ i) / (i @ i) * i
    w *= share * math.sqrt(np.mean(i**2)) / math.sqrt(np.mean(w**2))
    # the record's own small cross-axis current (noise) is replaced by the made one
    current = np.outer(i, axis) + np.outer(w, across)
    return dataclasses.replace(turned, stator_current=current, source="turned.csv")


def test_an_off_axis_current_above_a_tenth_of_the_on_axis_one_is_refused(motulator_logs):
    """Off-axis RMS over 0.1 x the on-axis RMS (SINGLE_AXIS_OFF_AXIS; the 3 x noise floor
    is lower here): not a single-axis test, along any axis (30 degrees here); 0.9 x that
    is accepted and fits the plant."""
    from imekf.errors import InputDataError
    from imekf.identify.circuit import InverseGamma

    motor, _, sa, _ = motulator_logs
    with pytest.raises(InputDataError, match="turned.csv: not a single-axis test"):
        fit_single_axis(_with_off_axis_current(sa, 0.11, 30.0))
    fit = fit_single_axis(_with_off_axis_current(sa, 0.09, 30.0))
    truth = InverseGamma.from_motor(motor)
    for key in ("leakage_inductance", "rotor_resistance", "magnetizing_inductance"):
        assert fit.parameters[key].value == pytest.approx(getattr(truth, key), rel=0.03), key


def test_a_single_axis_test_that_starts_energised_is_refused(motulator_logs):
    """The first row must be de-energised (within 5 % of the peak current): a record cut
    where the current is at its level is refused."""
    import dataclasses

    from imekf.errors import InputDataError

    _, _, sa, _ = motulator_logs
    i = sa.stator_current[:, 0]
    first = int(np.argmax(np.abs(i) > 0.9 * np.max(np.abs(i))))
    cut = dataclasses.replace(sa, time=sa.time[first:] - sa.time[first],
                              stator_voltage=sa.stator_voltage[first:],
                              stator_current=sa.stator_current[first:], source="cut.csv")
    with pytest.raises(InputDataError, match="cut.csv: the single-axis test must start"):
        fit_single_axis(cut)


def test_a_given_voltage_error_is_applied_against_a_negative_current():
    """Steps of negative current with the DC test's R_s and dead-time voltage error given:
    the error is subtracted with the current's sign (added here), and the fit finds the
    plant's L_sigma, R_R and L_M."""
    from imekf.identify import runs
    from imekf.identify.circuit import InverseGamma
    from imekf.motor.motor_file import load_motor

    motor = load_motor("motulator-2.2kw")
    log = runs.standstill_test_log(motor, duration=1.0, test_current=-4.0,
                                   dwells=(0.002, 0.15), dead_time=2e-6)
    assert np.all(log.stator_current[10:, 0] < 0)
    u_dc = round(np.sqrt(2) * motor.rated.voltage)
    fit = fit_single_axis(log, stator_resistance=motor.stator_resistance,
                          voltage_error=4 / 3 * u_dc * 0.02)
    truth = InverseGamma.from_motor(motor)
    for key in ("leakage_inductance", "rotor_resistance", "magnetizing_inductance"):
        assert fit.parameters[key].value == pytest.approx(getattr(truth, key), rel=0.03), key


def test_dc_fit_of_a_decaying_voltage_models_each_level_with_its_decay():
    """A DC test made here from the inverse-Gamma model at standstill: current levels of 2 A
    and 5 A, each held 0.375 s (3.5 rotor time constants), voltage R_s i + u_0 + R_R (i -
    psi_R/L_M) with the flux a first-order lag of the current (tau_r = L_M/R_R = 0.107 s,
    exact between the steps). The fit finds R_s, u_0 and the decay, and its model current
    of each level, the level's mean voltage less u_0 and less the decay left at the
    window, over R_s, is the held current: without the decay term it would be off by
    R_R x 5 % of the step over R_s, some 0.08 A."""
    import math
    import re

    from imekf.logs.reading import LoggedData

    rs, rr, lm, u0 = 3.7, 2.1, 0.224, 0.5
    tau = lm / rr
    T, n_level = 1e-4, 3750
    t = np.arange(2 * n_level) * T
    i = np.where(np.arange(t.size) < n_level, 2.0, 5.0)
    lag = np.empty_like(t)  # psi_R / L_M
    first = t < n_level * T
    lag[first] = 2.0 * (1 - np.exp(-t[first] / tau))
    at_step = 2.0 * (1 - math.exp(-n_level * T / tau))
    lag[~first] = 5.0 + (at_step - 5.0) * np.exp(-(t[~first] - n_level * T) / tau)
    u = rs * i + u0 + rr * (i - lag)
    zeros = np.zeros_like(t)
    log = LoggedData(time=t, stator_voltage=np.column_stack((u, zeros)),
                     stator_current=np.column_stack((i, zeros)), measured_speed_rpm=None,
                     sample_period=T, source="decaying-dc.csv")
    fit = fit_dc(log)
    assert fit.source == "decaying-dc.csv"
    assert fit.parameters["stator_resistance"].value == pytest.approx(rs, rel=2e-3)
    assert fit.parameters["voltage_error"].value == pytest.approx(u0, abs=0.01)
    (decay,) = re.findall(r"decay ([0-9.]+) s fitted out", fit.notes[1])
    assert float(decay) == pytest.approx(tau, rel=0.05)
    assert set(np.unique(fit.measured)) == {2.0, 5.0}  # the settled windows of the levels
    assert fit.residual_rms < 0.01
