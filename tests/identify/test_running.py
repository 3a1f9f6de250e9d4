"""A running log with measured speed (start-up plus load step): within 5 %."""

import numpy as np
import pytest

from imekf.errors import InputDataError
from imekf.identify.circuit import InverseGamma
from imekf.identify.running import fit_running
from imekf.identify.session import identify
from imekf.motor.motor_file import load_motor


def test_running_log_recovers_the_plant(motulator_running):
    motor = load_motor("motulator-2.2kw")
    result = identify([motulator_running], inertia=motor.inertia)  # pole pairs from speed
    assert result.motor.pole_pairs == 2 and "pole pairs 2 from the speed" in result.notes[0]
    fit = result.fits[0]
    assert fit.kind == "running"
    truth = InverseGamma.from_motor(motor)
    for key in ("stator_resistance", "rotor_resistance", "leakage_inductance",
                "magnetizing_inductance"):
        assert fit.parameters[key].value == pytest.approx(getattr(truth, key), rel=0.05), key
    assert [fit.parameters[k].unit for k in ("stator_resistance", "rotor_resistance",
                                             "leakage_inductance", "magnetizing_inductance")
            ] == ["ohm", "ohm", "H", "H"]
    assert fit.residual_rms < 0.05
    # the fit's model current is the logged current but for the sensor noise (0.02 A)
    assert fit.residual_rms == pytest.approx(
        np.sqrt(np.mean((fit.model - fit.measured) ** 2)), rel=0.5)
    np.testing.assert_array_equal(fit.time, motulator_running.time)
    np.testing.assert_array_equal(fit.measured, motulator_running.stator_current[:, 0])


def test_running_log_needs_a_speed_change(motulator_running):
    import dataclasses

    flat = dataclasses.replace(motulator_running,
                               measured_speed_rpm=np.full(motulator_running.time.size, 900.0),
                               source="flat.csv")
    with pytest.raises(InputDataError, match="flat.csv: the measured speed varies"):
        fit_running(flat, 2)


def test_pole_pairs_come_from_a_rotating_log_with_speed(motulator_logs, motulator_running):
    """Only a no-load or running log with a speed column tells the pole pairs (its stator
    frequency over its mechanical speed); standstill logs never do."""
    import dataclasses

    from imekf.identify.designed import pole_pairs_from_speed
    from imekf.identify.session import can_give_mechanics, needs_pole_pairs

    _, dc, sa, nl = motulator_logs
    running = motulator_running
    assert needs_pole_pairs(["dc", "single-axis"], [dc, sa])
    assert needs_pole_pairs(["dc", "no-load"], [dc, nl])  # no speed column
    assert not needs_pole_pairs(["dc", "running"], [dc, running])
    assert not needs_pole_pairs(["no-load"], [dataclasses.replace(
        nl, measured_speed_rpm=np.full(nl.time.size, 1150.0))])
    # a speed column on a standstill log does not count
    assert needs_pole_pairs(["dc"], [dataclasses.replace(
        dc, measured_speed_rpm=np.full(dc.time.size, 1150.0))])
    assert pole_pairs_from_speed(running) == 2
    assert pole_pairs_from_speed(nl) is None
    # a speed ten times the shaft's would mean 0.2 pole pairs: none
    assert pole_pairs_from_speed(dataclasses.replace(
        running, measured_speed_rpm=10 * running.measured_speed_rpm)) is None
    # the start-up in the running log gives the mechanics; a constant speed does not
    assert can_give_mechanics(running)
    assert not can_give_mechanics(nl)
    assert not can_give_mechanics(dataclasses.replace(
        running, measured_speed_rpm=np.full(running.time.size, 1150.0)))
    wobble = 1150.0 + 50.0 * np.sin(np.arange(running.time.size) * 1e-3)  # 9 %: no start-up
    assert not can_give_mechanics(dataclasses.replace(running, measured_speed_rpm=wobble))


def test_running_intervals_are_those_of_the_least_squares_fit(motulator_running):
    """The intervals are s^2 (J^T J)^-1 of the output-error fit of the four parameters and
    the initial flux, here with a Jacobian of central differences of the model current in
    the log of each parameter; the initial flux, on which the model current depends
    linearly, is fitted here by linear least squares."""
    import math

    from imekf.identify.circuit import Z_95
    from imekf.identify.running import _simulate

    log = motulator_running
    fit = fit_running(log, 2)
    keys = ("stator_resistance", "rotor_resistance", "leakage_inductance",
            "magnetizing_inductance")
    values = np.array([fit.parameters[k].value for k in keys])
    omega = 2 * log.measured_speed_rpm * 2 * math.pi / 60
    volt = np.ascontiguousarray(log.stator_voltage)
    measured = log.stator_current.ravel()

    def simulate(q, voltage, i0, psi0):
        out = np.empty_like(log.stator_current)
        _simulate(voltage, omega, i0, psi0[0], psi0[1], *np.exp(q), log.sample_period, out)
        return out.ravel()

    q = np.log(values)
    zero_v, zero_i = np.zeros_like(volt), np.zeros(2)
    flux_columns = np.column_stack([simulate(q, zero_v, zero_i, e) for e in np.eye(2)])
    forced = simulate(q, volt, log.stator_current[0], np.zeros(2))
    psi0 = np.linalg.lstsq(flux_columns, measured - forced, rcond=None)[0]

    def model(q):
        return simulate(q, volt, log.stator_current[0], psi0)

    residual = model(q) - measured
    h = 1e-5
    jac = np.column_stack([(model(q + h * e) - model(q - h * e)) / (2 * h)
                           for e in np.eye(4)] + [flux_columns])
    s2 = residual @ residual / (residual.size - 6)
    sd = np.sqrt(np.diag(s2 * np.linalg.inv(jac.T @ jac)))[:4]
    halves = np.array([fit.parameters[k].half_width for k in keys])
    np.testing.assert_allclose(halves, Z_95 * values * sd, rtol=0.03)
    # the residual is the sensor noise (0.02 A): the model describes the log
    assert math.sqrt(s2) == pytest.approx(0.02, rel=0.25)


def test_the_state_variable_filter_is_exact_for_a_held_step():
    """F(s) = lambda^2 / (s + lambda)^2 of a unit step held from t = 0 (zero-order hold:
    row k holds the input up to t_k, so the response is one row late), and its first and
    second derivative, against their closed forms; first-order hold of a ramp likewise."""
    import math

    from imekf.identify.running import _filtered

    T, lam = 1e-4, 2 * math.pi * 100.0
    n = 400
    t = np.arange(n) * T
    f0, f1, f2 = _filtered(np.ones(n), T, lam, "zoh")
    tk = t[:-1]  # the response at t_k+1 to the input held from t_0
    np.testing.assert_allclose(f0[1:], 1 - np.exp(-lam * (tk + T)) * (1 + lam * (tk + T)),
                               atol=1e-12)
    np.testing.assert_allclose(f1[1:], lam**2 * (tk + T) * np.exp(-lam * (tk + T)),
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(f2[1:], lam**2 * np.exp(-lam * (tk + T)) * (1 - lam * (tk + T)),
                               rtol=1e-6, atol=1e-3)
    assert f0[0] == 0.0 and f1[0] == 0.0
    # a ramp sampled exactly (first-order hold): F of t is t - 2/lam + (t + 2/lam) e^-lam t
    g0, g1, _ = _filtered(t, T, lam, "foh")
    np.testing.assert_allclose(g0, t - 2 / lam + (t + 2 / lam) * np.exp(-lam * t), atol=1e-12)
    np.testing.assert_allclose(g1, 1 - np.exp(-lam * t) * (1 + lam * t), atol=1e-9)


def test_the_regression_parameters_are_the_documented_ones():
    """th1 = 1/L_sigma, th2 = a/L_sigma, th3 = (R_s + R_R)/L_sigma + a, th4 = R_s a/L_sigma,
    th5 = R_s/L_sigma with a = R_R/L_M (running.py's docstring), by hand."""
    from imekf.identify.running import _theta

    rs, rr, ls, lm = 3.7, 2.1, 0.021, 0.224
    a = rr / lm
    np.testing.assert_allclose(_theta(np.log([rs, rr, ls, lm])),
                               [1 / ls, a / ls, (rs + rr) / ls + a, rs * a / ls, rs / ls],
                               rtol=1e-12)


def test_the_regression_gives_start_values_near_the_plant(motulator_running):
    """The state-variable-filter regression, the first stage, gives start values within
    tens of percent of the plant's (running.py: its discretisation error on a 10 kHz log);
    the fit reports them in its notes, and refines them to within 5 %."""
    import re

    fit = fit_running(motulator_running, 2)
    truth = InverseGamma.from_motor(load_motor("motulator-2.2kw"))
    (note,) = fit.notes
    found = dict(re.findall(r"(R_s|R_R|L_sigma|L_M) ([0-9.e+-]+)", note))
    starts = {k: float(v) for k, v in found.items()}
    assert set(starts) == {"R_s", "R_R", "L_sigma", "L_M"}
    for key, true in (("R_s", truth.stator_resistance), ("R_R", truth.rotor_resistance),
                      ("L_sigma", truth.leakage_inductance),
                      ("L_M", truth.magnetizing_inductance)):
        assert 0.5 < starts[key] / true < 2.0, (key, starts[key], true)
    assert "state-variable filter 100 Hz regression" in note and "2 pole pairs" in note


TRUTH = {"stator_resistance": 3.7, "rotor_resistance": 2.1, "leakage_inductance": 0.021,
         "magnetizing_inductance": 0.224}  # motulator-2.2kw's inverse-Gamma circuit
NOISE = 0.02  # A, per current component


def _made_running_log():
    """A running log of the inverse-Gamma model made here, independently of imekf: each
    100 us period advanced exactly (scipy's expm of the real 4-state system with the held
    voltage as extra states), the speed held in 5 ms steps, ramping from 1000 to 1250 rpm
    (2 pole pairs), V/f voltage at 3 Hz slip plus a fifth at -10 Hz (a second frequency).
    The first 0.1 s are run and dropped, so the log starts with current and flux; then
    0.02 A of Gaussian noise per component. Returns (log, the noise added)."""
    import math

    from scipy.linalg import expm

    from imekf.logs.reading import LoggedData

    rs, rr, ls, lm = TRUTH.values()
    T, n, block, dropped = 1e-4, 9000, 50, 1000
    t = np.arange(n) * T
    held = t[::block].repeat(block)[:n]
    rpm = 1000.0 + 250.0 * np.clip((held - 0.1) / 0.7, 0.0, 1.0)
    w = 2 * rpm * 2 * math.pi / 60
    fs = w / (2 * math.pi) + 3.0
    u = 3.0 * fs * np.exp(1j * np.cumsum(2 * math.pi * fs) * T)
    u = u + 0.2 * np.abs(u) * np.exp(-2j * math.pi * 10.0 * t)
    a = rr / lm
    step = {}
    current = np.empty((n, 2))
    x = np.zeros(4)  # i_alpha, i_beta, psi_alpha, psi_beta
    for k in range(n):
        if w[k] not in step:
            m = np.array([[-(rs + rr) / ls, (a - 1j * w[k]) / ls], [rr, -(a - 1j * w[k])]])
            big = np.zeros((6, 6))
            big[0:4:2, 0:4:2] = big[1:4:2, 1:4:2] = m.real
            big[0:4:2, 1:4:2], big[1:4:2, 0:4:2] = -m.imag, m.imag
            big[0, 4] = big[1, 5] = 1 / ls
            step[w[k]] = expm(big * T)[:4]
        current[k] = x[:2]
        x = step[w[k]] @ np.concatenate((x, [u[k].real, u[k].imag]))
    noise = NOISE * np.random.default_rng(1).standard_normal((n - dropped, 2))
    keep = slice(dropped, None)
    log = LoggedData(time=t[keep] - t[dropped],
                     stator_voltage=np.column_stack((u.real, u.imag))[keep],
                     stator_current=current[keep] + noise, measured_speed_rpm=rpm[keep],
                     sample_period=T, source="made-running.csv")
    return log, noise


@pytest.fixture(scope="module")
def made_running():
    return _made_running_log()


def test_a_made_running_log_gives_start_values_near_the_plant(made_running):
    """With the speed varying slowly (the regression neglects d omega/dt) and two stator
    frequencies, the state-variable-filter regression itself lands within 1 % of R_s, R_R
    and L_sigma (L_M, seen only through the slow a = R_R/L_M, within 10 %), once the
    filters' start-up transient is skipped (the log starts mid-run); the output-error
    fit refines all four to within 0.1 %. The speed varies by 250 of 1250 rpm, exactly
    the minimum span (MIN_SPEED_SPAN = 0.2): accepted."""
    import re

    log, _ = made_running
    assert np.ptp(log.measured_speed_rpm) == 250.0 and np.max(log.measured_speed_rpm) == 1250.0
    fit = fit_running(log, 2)
    starts = dict(zip(("stator_resistance", "rotor_resistance", "leakage_inductance",
                       "magnetizing_inductance"),
                      (float(v) for v in re.findall(r"(?:R_s|R_R|L_sigma|L_M) ([0-9.e+-]+)",
                                                    fit.notes[0])), strict=True))
    for key, true in TRUTH.items():
        assert starts[key] == pytest.approx(true, rel=0.1 if key[0] == "m" else 0.01), key
        assert fit.parameters[key].value == pytest.approx(true, rel=1e-3), key
    assert fit.source == "made-running.csv" and fit.kind == "running"


def test_the_running_fit_leaves_the_sensor_noise_as_its_residual(made_running):
    """The model with the true parameters leaves exactly the added noise, so the least-
    squares optimum leaves at most that (and, fitting 6 of 16000 numbers, hardly less):
    residual_rms, the RMS per current component, is 0.999 to 1 x the noise's RMS (the
    optimiser stops within 0.3 % of its optimum); the model starts from the logged first
    current."""
    log, noise = made_running
    fit = fit_running(log, 2)
    ratio = fit.residual_rms / np.sqrt(np.mean(noise**2))
    assert 0.999 < ratio <= 1.003


def test_a_speed_change_below_a_fifth_of_the_top_speed_is_refused(made_running):
    """A speed varying by 100 of 1250 rpm (8 %) does not tell the flux equation's terms
    apart: refused."""
    import dataclasses

    log, _ = made_running
    slow = dataclasses.replace(log, measured_speed_rpm=np.linspace(1150.0, 1250.0,
                                                                   log.time.size),
                               source="slow.csv")
    with pytest.raises(InputDataError, match="slow.csv: the measured speed varies by 100"):
        fit_running(slow, 2)
