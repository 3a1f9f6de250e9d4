"""The 95 % intervals of the fits, against what repeated tests show.

Repeated single-axis tests of one motor with independent sensor-noise seeds scatter
their estimates; a 95 % interval must hold the true value in about 95 % of them and its
half-width must be about 1.96 times that scatter (neither hiding the noise nor inflating
it). The true values come from the T circuit of the motor file by its own formulas
(tau_r = L_r / R_r, L_sigma = L_s - L_m^2 / L_r, ...), not from the fit's code.
"""

import math

import numpy as np
import pytest
from scipy import signal

from imekf.identify import runs
from imekf.identify.circuit import Z_95, Estimate
from imekf.identify.designed import fit_dc, fit_no_load, fit_single_axis, no_load_phasors
from imekf.motor.motor_file import load_motor

SEEDS = range(24)
UNITS = {"rotor_time_constant": "s", "leakage_inductance": "H", "rotor_resistance": "ohm",
         "magnetizing_inductance": "H", "stator_inductance": "H"}


def truth(motor):
    """Inverse-Gamma values of a T-circuit motor, written out."""
    lm, lr, ls = motor.magnetizing_inductance, motor.rotor_inductance, motor.stator_inductance
    return {
        "leakage_inductance": ls - lm * lm / lr,
        "rotor_resistance": motor.rotor_resistance * (lm / lr) ** 2,
        "magnetizing_inductance": lm * lm / lr,
        "rotor_time_constant": lr / motor.rotor_resistance,
    }


@pytest.fixture(scope="module")
def repeated_single_axis():
    """24 single-axis tests of 0.6 s (about 6 rotor time constants) with R_s known, no
    dead time: the fit's model is the plant's, the noise is the sensors' alone."""
    motor = load_motor("motulator-2.2kw")
    fits = []
    for seed in SEEDS:
        log = runs.standstill_test_log(motor, duration=0.6, dwells=(0.002, 0.12),
                                       seed=seed, adc_bits=None)
        fits.append(fit_single_axis(log, motor.stator_resistance, 0.0))
    return motor, fits


@pytest.mark.parametrize("key", ["rotor_time_constant", "leakage_inductance",
                                 "rotor_resistance", "magnetizing_inductance"])
def test_single_axis_intervals_hold_the_truth_about_95_percent_of_the_time(
        repeated_single_axis, key):
    motor, fits = repeated_single_axis
    true = truth(motor)[key]
    estimates = [f.parameters[key] for f in fits]
    values = np.array([e.value for e in estimates])
    halves = np.array([e.half_width for e in estimates])
    covered = np.mean(np.abs(values - true) <= halves)
    # 24 draws of a 95 % interval: 21 or more hold the truth with probability 0.97
    assert covered >= 21 / 24, (key, covered)
    # and the interval is the scatter's, not wider: 1.96 sd of the estimates over seeds
    ratio = np.mean(halves) / (Z_95 * np.std(values, ddof=1))
    assert 0.6 < ratio < 1.6, (key, ratio)
    assert {e.unit for e in estimates} == {UNITS[key]}


def standstill_model(log_params, u0, voltage, current, T):
    """Current along the axis of the standstill model for the logged voltage less the
    voltage error (with the current's sign), zero initial state, written anew here:
    the state-space form of docs/identify.md discretised by SciPy (zero-order hold)."""
    l_sigma, r_r, l_m, r_s = np.exp(log_params)
    a = np.array([[-(r_s + r_r) / l_sigma, r_r / (l_m * l_sigma)], [r_r, -r_r / l_m]])
    b = np.array([[1.0 / l_sigma], [0.0]])
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, np.array([[1.0, 0.0]]), np.zeros((1, 1))),
                                             T, method="zoh")
    u = voltage - u0 * np.sign(np.where(current == 0, 1.0, current))
    _, y, _ = signal.dlsim((ad, bd, cd, dd, T), u)
    return y[:, 0]


def test_single_axis_intervals_are_the_delta_method_of_the_least_squares_fit():
    """R_s and the voltage error fitted too (no DC test): the covariance is s^2 (J^T J)^-1
    of the five unknowns, with J of central differences of an independent model, and
    tau_r = L_M / R_R takes the covariance of R_R and L_M in:
    var ln tau = var ln L_M + var ln R_R - 2 cov. Here that covariance changes the
    interval of tau_r by 6 % (the sign of the covariance term by 12 %)."""
    motor = load_motor("motulator-2.2kw")
    log = runs.standstill_test_log(motor, duration=0.6, dwells=(0.002, 0.12), seed=5,
                                   adc_bits=None)
    fit = fit_single_axis(log)
    p = fit.parameters
    i, u, T = log.stator_current[:, 0], log.stator_voltage[:, 0], log.sample_period
    q = np.log([p[k].value for k in ("leakage_inductance", "rotor_resistance",
                                     "magnetizing_inductance", "stator_resistance")])
    x = np.append(q, p["voltage_error"].value)

    def model(x):
        return standstill_model(x[:4], x[4], u, i, T)

    residual = model(x) - i
    h = 1e-6
    jac = np.column_stack([(model(x + h * e) - model(x - h * e)) / (2 * h) for e in np.eye(5)])
    cov = residual @ residual / (i.size - 5) * np.linalg.inv(jac.T @ jac)
    var_tau = cov[2, 2] + cov[1, 1] - 2 * cov[1, 2]
    tau = p["rotor_time_constant"]
    assert tau.value == pytest.approx(p["magnetizing_inductance"].value
                                      / p["rotor_resistance"].value, rel=1e-12)
    assert tau.half_width == pytest.approx(Z_95 * tau.value * math.sqrt(var_tau), rel=0.01)
    assert abs(math.sqrt((cov[2, 2] + cov[1, 1]) / var_tau) - 1) > 0.05
    assert abs(math.sqrt((cov[2, 2] + cov[1, 1] + 2 * cov[1, 2]) / var_tau) - 1) > 0.1
    for k, key in enumerate(("leakage_inductance", "rotor_resistance",
                             "magnetizing_inductance", "stator_resistance")):
        e = p[key]
        assert e.half_width == pytest.approx(Z_95 * e.value * math.sqrt(cov[k, k]), rel=0.01)
    assert p["voltage_error"].half_width == pytest.approx(Z_95 * math.sqrt(cov[4, 4]),
                                                          rel=0.01)
    assert [p[k].unit for k in ("leakage_inductance", "rotor_resistance",
                                "magnetizing_inductance", "stator_resistance",
                                "voltage_error", "rotor_time_constant")] == [
        "H", "ohm", "H", "ohm", "V", "s"]
    # the fit's record for its plot: the log's time and current, the model's current, and
    # their difference's RMS as the residual
    assert fit.kind == "single-axis" and fit.source == log.source
    np.testing.assert_array_equal(fit.time, log.time)
    np.testing.assert_allclose(fit.measured, i, atol=1e-5)  # along the fitted axis
    np.testing.assert_allclose(fit.model, model(x), atol=1e-5)
    assert fit.residual_rms == pytest.approx(
        np.sqrt(np.mean((fit.model - fit.measured) ** 2)), rel=1e-12)
    assert fit.residual_rms == pytest.approx(0.02, rel=0.1)  # the sensor noise
    assert any("fitted here (no DC test)" in n for n in fit.notes)


def test_dc_interval_holds_r_s_about_95_percent_of_the_time():
    motor = load_motor("motulator-2.2kw")
    fits = [fit_dc(runs.dc_test_log(motor, hold=0.6, seed=seed, adc_bits=None))
            for seed in SEEDS]
    rs = [f.parameters["stator_resistance"] for f in fits]
    values = np.array([e.value for e in rs])
    covered = np.mean([abs(e.value - motor.stator_resistance) <= e.half_width for e in rs])
    assert covered >= 21 / 24
    # the interval is wider than the scatter (2.6 times, measured): it is conservative,
    # never narrower
    ratio = np.mean([e.half_width for e in rs]) / (Z_95 * np.std(values, ddof=1))
    assert 1.0 < ratio < 4.0
    # no dead time: no voltage error, and its interval says so
    u0 = [f.parameters["voltage_error"] for f in fits]
    assert np.mean([abs(e.value) <= e.half_width for e in u0]) >= 21 / 24
    assert {e.unit for e in rs} == {"ohm"} and {e.unit for e in u0} == {"V"}
    # the record for the plot: the settled windows' current and the model's, their RMS
    f = fits[0]
    assert f.kind == "dc" and f.time.shape == f.measured.shape == f.model.shape
    assert f.residual_rms == pytest.approx(np.sqrt(np.mean((f.model - f.measured) ** 2)),
                                           rel=1e-12)
    assert f.residual_rms < 0.05


def test_no_load_l_m_adds_the_leakage_uncertainty_in_quadrature(motulator_logs):
    """L_M = L_s - L_sigma from two independent tests: its half-width is the root-sum-square
    of the two half-widths (a wide L_sigma makes a wide L_M)."""
    motor, _, _, nl = motulator_logs
    l_sigma = truth(motor)["leakage_inductance"]
    narrow = fit_no_load(nl, Estimate(l_sigma, 1e-6, "H"))
    wide = fit_no_load(nl, Estimate(l_sigma, 0.004, "H"))
    ls = narrow.parameters["stator_inductance"]
    assert ls.value == pytest.approx(motor.stator_inductance, rel=0.01)
    assert abs(ls.value - motor.stator_inductance) <= 3 * ls.half_width + 0.002
    assert ls.unit == "H" and narrow.parameters["magnetizing_inductance"].unit == "H"
    for fit, leak in ((narrow, 1e-6), (wide, 0.004)):
        lm = fit.parameters["magnetizing_inductance"]
        assert lm.value == pytest.approx(ls.value - l_sigma, rel=1e-12)
        assert lm.half_width == pytest.approx(math.hypot(ls.half_width, leak), rel=1e-9)
    assert wide.parameters["magnetizing_inductance"].half_width >= 0.004
    # the record for the plot: the last 40 % of the log in whole electrical periods, alpha
    # current and the model's
    a = int(nl.time.size * 0.6)
    n = narrow.time.size
    period = 2 * math.pi / no_load_phasors(nl).omega / nl.sample_period
    assert nl.time.size - a - period < n <= nl.time.size - a
    np.testing.assert_array_equal(narrow.time, nl.time[a:a + n])
    np.testing.assert_array_equal(narrow.measured, nl.stator_current[a:a + n, 0])
    assert narrow.residual_rms == pytest.approx(
        np.sqrt(np.mean((narrow.model - narrow.measured) ** 2)), rel=0.1)


def test_no_load_with_speed_includes_the_slip():
    """simscape-4kw has friction, so its no-load run has a slip: with the measured speed
    the rotor branch at that slip is in the impedance, and L_M comes out nearer the
    plant's than with the slip taken as zero."""
    motor = load_motor("simscape-4kw")
    nl = runs.no_load_log(motor, with_speed=True)
    t = truth(motor)
    leak = Estimate(t["leakage_inductance"], 1e-4, "H")
    with_slip = fit_no_load(nl, leak, t["rotor_resistance"], motor.stator_resistance,
                            motor.pole_pairs)
    without = fit_no_load(nl, leak)
    lm_true = t["magnetizing_inductance"]
    a = with_slip.parameters["magnetizing_inductance"].value
    b = without.parameters["magnetizing_inductance"].value
    assert a == pytest.approx(lm_true, rel=0.002)
    assert abs(a - lm_true) < abs(b - lm_true)
    slip = [n for n in with_slip.notes if n.startswith("measured slip")]
    assert slip == ["measured slip 0.076 %"]
    assert "slip taken as zero (no speed column)" in without.notes


def resistive_dc_log(seed, rs=3.7, u0=15.1, levels=(2.83, 5.66), hold=1.0, T=1e-4):
    """A DC test of a resistor with a constant voltage error, made by hand: the current
    held at each level (0.02 A sensor noise), the voltage R_s i + u_0 (0.3 V noise), no
    flux to settle."""
    from imekf.logs.reading import LoggedData

    rng = np.random.default_rng(seed)
    per = round(hold / T)
    i = np.repeat(levels, per) + 0.02 * rng.standard_normal(per * len(levels))
    u = rs * np.repeat(levels, per) + u0 + 0.3 * rng.standard_normal(i.size)
    zeros = np.zeros_like(i)
    return LoggedData(time=np.arange(i.size) * T, stator_voltage=np.column_stack((u, zeros)),
                      stator_current=np.column_stack((i, zeros)), measured_speed_rpm=None,
                      sample_period=T, source=f"resistor-{seed}.csv")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dc_fit_of_a_log_without_a_decay_is_ordinary_least_squares(seed):
    """No decay in the voltage: the fit says so, and R_s, u_0 and their intervals are the
    ordinary least squares of u = R_s i + u_0 over 10 ms block means of the settled
    rows (from each level's third block), computed here with NumPy, and the model
    current of a level is its mean voltage less u_0, over R_s."""
    log = resistive_dc_log(seed)
    fit = fit_dc(log)
    assert fit.notes[1] == "flux settled (no decay seen)"
    i, u = log.stator_current[:, 0], log.stator_voltage[:, 0]
    rows = np.concatenate([np.arange(200, 10_000), 10_000 + np.arange(200, 10_000)])
    i_b, u_b = i[rows].reshape(-1, 100).mean(axis=1), u[rows].reshape(-1, 100).mean(axis=1)
    x = np.column_stack((i_b, np.ones_like(i_b)))
    theta, ssr, *_ = np.linalg.lstsq(x, u_b, rcond=None)
    cov = ssr[0] / (u_b.size - 2) * np.linalg.inv(x.T @ x)
    p = fit.parameters
    assert p["stator_resistance"].value == pytest.approx(theta[0], rel=1e-9)
    assert p["voltage_error"].value == pytest.approx(theta[1], rel=1e-9)
    assert p["stator_resistance"].half_width == pytest.approx(Z_95 * np.sqrt(cov[0, 0]),
                                                              rel=1e-6)
    assert p["voltage_error"].half_width == pytest.approx(Z_95 * np.sqrt(cov[1, 1]), rel=1e-6)
    assert abs(p["stator_resistance"].value - 3.7) <= 3 * p["stator_resistance"].half_width
    windows = fit.model.reshape(2, -1)
    np.testing.assert_allclose(windows[:, 0], [(np.mean(u[7500:10_000]) - theta[1]) / theta[0],
                                               (np.mean(u[17_500:]) - theta[1]) / theta[0]],
                               rtol=1e-6)
