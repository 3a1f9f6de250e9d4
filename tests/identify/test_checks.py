"""Kinds found from content; bad logs give named errors."""

import dataclasses

import numpy as np
import pytest

from imekf.errors import InputDataError
from imekf.identify import runs
from imekf.identify.checks import check_excitation, detect_kind
from imekf.identify.designed import fit_dc, fit_single_axis
from imekf.identify.session import identify
from imekf.motor.motor_file import load_motor


def test_kinds_from_content(motulator_logs, motulator_running):
    _, dc, sa, nl = motulator_logs
    assert [detect_kind(log) for log in (dc, sa, nl, motulator_running)] == [
        "dc", "single-axis", "no-load", "running"]


def test_no_excitation(motulator_logs):
    _, dc, _, _ = motulator_logs
    rng = np.random.default_rng(0)
    quiet = dataclasses.replace(dc, stator_current=0.02 * rng.standard_normal(
        dc.stator_current.shape), source="quiet.csv")
    with pytest.raises(InputDataError, match="quiet.csv: no excitation"):
        check_excitation(quiet)


def test_dead_phase(motulator_logs):
    _, _, _, nl = motulator_logs
    i = nl.stator_current.copy()
    # phase b open: i_b = 0, so i_c = -i_a; alpha = i_a, beta = (i_b - i_c)/sqrt 3 = i_a/sqrt 3
    i[:, 1] = i[:, 0] / np.sqrt(3.0)
    broken = dataclasses.replace(nl, stator_current=i, source="open.csv")
    with pytest.raises(InputDataError, match="open.csv: no current in phase b"):
        check_excitation(broken)


def test_tests_too_short_for_the_rotor_time_constant():
    motor = load_motor("paper-2.2kw")  # tau_r 1.43 s
    short_sa = runs.standstill_test_log(motor, duration=1.0, dwells=(0.002, 0.3))
    with pytest.raises(InputDataError, match="too short for the rotor time constant"):
        fit_single_axis(short_sa, motor.stator_resistance)
    short_dc = runs.dc_test_log(motor, hold=0.5)
    with pytest.raises(InputDataError, match="too short for the rotor time constant"):
        fit_dc(short_dc)


def test_one_level_is_not_a_dc_test():
    motor = load_motor("motulator-2.2kw")
    one = runs.dc_test_log(motor, levels=(0.8,), hold=1.0)
    with pytest.raises(InputDataError, match="two or more current levels"):
        fit_dc(one)


def test_a_dc_test_alone_does_not_determine_the_motor(motulator_logs):
    _, dc, _, _ = motulator_logs
    with pytest.raises(InputDataError, match="do not determine"):
        identify([dc], pole_pairs=2, inertia=0.015)


def test_poorly_conditioned_fit_reports_wide_intervals():
    """0.5 A of test current against 0.2 A of sensor noise, 0.5 s: wide intervals that
    still hold the plant's values."""
    from imekf.identify.circuit import InverseGamma

    motor = load_motor("motulator-2.2kw")
    sa = runs.standstill_test_log(motor, duration=0.5, dwells=(0.002, 0.1), test_current=0.5,
                                  current_noise=0.2)
    fit = fit_single_axis(sa, motor.stator_resistance)
    truth = InverseGamma.from_motor(motor)
    lm = fit.parameters["magnetizing_inductance"]
    rr = fit.parameters["rotor_resistance"]
    assert not lm.well_determined and not rr.well_determined
    assert abs(lm.value - truth.magnetizing_inductance) < lm.half_width
    assert abs(rr.value - truth.rotor_resistance) < rr.half_width


def test_a_one_level_dc_log_is_named_when_the_kinds_are_found(motulator_logs):
    """Not "a second log of kind 'single-axis'" against the good single-axis test."""
    from imekf.identify.session import log_kinds

    motor, _, sa, nl = motulator_logs
    one = dataclasses.replace(runs.dc_test_log(motor, levels=(0.8,), hold=1.0),
                              source="dc.csv")
    with pytest.raises(InputDataError, match="^dc.csv: a DC test needs at least two current "
                                             "levels"):
        log_kinds([one, sa, nl])
    assert log_kinds([one, sa, nl], ["dc", "single-axis", "no-load"])[0] == "dc"


def test_a_given_kind_must_suit_the_log(motulator_logs):
    from imekf.identify.session import log_kinds

    _, dc, _, nl = motulator_logs
    with pytest.raises(InputDataError, match="turns"):
        log_kinds([dataclasses.replace(nl, source="nl.csv")], ["single-axis"])
    with pytest.raises(InputDataError, match="turns"):
        log_kinds([dataclasses.replace(dc, source="dc.csv")], ["no-load"])


@pytest.mark.parametrize("options", [{"friction": -0.01}, {"friction": float("nan")},
                                     {"inertia": 0.0}, {"inertia": float("inf")},
                                     {"pole_pairs": 0}])
def test_given_mechanics_are_checked(motulator_logs, options):
    from imekf.errors import ParameterError

    _, dc, sa, nl = motulator_logs
    with pytest.raises(ParameterError, match=next(iter(options))):
        identify([dc, sa, nl], **({"pole_pairs": 2, "inertia": 0.015} | options))


def test_current_noise_is_the_sensor_noise_of_a_smooth_current():
    """Second differences remove a smooth current (a 50 Hz sine of 5 A at 10 kHz) and leave
    the noise: the estimate is the noise's standard deviation."""
    from imekf.identify.checks import current_noise

    rng = np.random.default_rng(2)
    t = np.arange(40_000) * 1e-4
    smooth = 5.0 * np.column_stack((np.cos(2 * np.pi * 50 * t), np.sin(2 * np.pi * 50 * t)))
    for sigma in (0.005, 0.02, 0.1):
        noisy = smooth + sigma * rng.standard_normal(smooth.shape)
        assert current_noise(noisy) == pytest.approx(sigma, rel=0.04)
    assert current_noise(smooth) < 0.003  # the sine's own second difference: 2 mA
    assert current_noise(smooth[:2]) == 0.0


def test_turns_axis_and_held_levels_of_made_currents():
    from imekf.identify.checks import held_levels, test_axis, turns
    from imekf.logs.reading import LoggedData

    n, T = 20_000, 1e-4
    t = np.arange(n) * T
    for f in (10.0, -25.0, 0.0):  # |f| turns a second
        angle = 2 * np.pi * f * t
        log = LoggedData(time=t, stator_voltage=np.zeros((n, 2)),
                              stator_current=3.0 * np.column_stack((np.cos(angle),
                                                                    np.sin(angle))),
                              measured_speed_rpm=None, sample_period=T)
        assert turns(log) == pytest.approx(abs(f) * t[-1], rel=1e-9, abs=1e-12)
    # a current along 30 degrees, positive: the axis is (cos 30, sin 30)
    phi = np.radians(30.0)
    level = np.where(t < 1.0, 2.0, 6.0)
    current = level[:, None] * np.array([np.cos(phi), np.sin(phi)])
    np.testing.assert_allclose(test_axis(current), [np.cos(phi), np.sin(phi)], atol=1e-12)
    np.testing.assert_allclose(test_axis(-current), [-np.cos(phi), -np.sin(phi)], atol=1e-12)
    np.testing.assert_allclose(test_axis(0.1 * current), [np.cos(phi), np.sin(phi)],
                               atol=1e-12)  # a small current: still its own sign
    # levels held 0 - 0.5 s, 0.5 - 1.2 s, 1.2 - 2 s: row ranges in 10 ms blocks
    steps = np.select([t < 0.5, t < 1.2], [1.0, 4.0], 2.5)
    assert held_levels(steps, T) == [(0, 5000), (5000, 12000), (12000, 20000)]
    # a change of 4 % of the peak is not a new level, one of 6 % is
    small = np.where(t < 1.0, 4.0, 4.0 * 1.04)
    assert held_levels(small, T) == [(0, 20000)]
    large = np.where(t < 1.0, 4.0, 4.0 * 1.07)
    assert held_levels(large, T) == [(0, 10000), (10000, 20000)]
    assert held_levels(steps[:50], T) == []
    assert held_levels(steps[:100], T) == [(0, 100)]  # one block: one level


def test_a_standstill_log_of_short_levels_is_not_a_dc_test():
    """Three levels of 0.1 s (held, but under the DC test's 0.2 s) are a single-axis test;
    the same levels held 0.5 s are a DC test."""
    from imekf.logs.reading import LoggedData

    rng = np.random.default_rng(1)
    for hold, kind in ((0.1, "single-axis"), (0.5, "dc")):
        level = np.repeat([2.0, 4.0, 6.0], round(hold / 1e-4))
        current = np.column_stack((level + 0.02 * rng.standard_normal(level.size),
                                   0.02 * rng.standard_normal(level.size)))
        log = LoggedData(time=np.arange(level.size) * 1e-4, stator_voltage=3.7 * current,
                         stator_current=current, measured_speed_rpm=None, sample_period=1e-4)
        assert detect_kind(log) == kind


def test_pole_pairs_from_the_settled_speed_of_made_logs():
    """Stator frequency over mechanical speed in the last 40 % of the log: 50 Hz at 3000
    rpm is one pole pair, 0.5 Hz at 15 rpm two (1.6 rad/s: slow but turning), and the
    start-up before the window does not count."""
    from imekf.identify.designed import pole_pairs_from_speed
    from imekf.logs.reading import LoggedData

    def log(f, rpm):
        t = np.arange(40_000) * 1e-4
        angle = 2 * np.pi * f * t
        speed = np.where(t < 2.0, rpm * t / 2.0, rpm)  # a start-up, then steady
        return LoggedData(time=t, stator_voltage=np.column_stack((np.cos(angle),
                                                                  np.sin(angle))),
                          stator_current=np.zeros((t.size, 2)), measured_speed_rpm=speed,
                          sample_period=1e-4)

    assert pole_pairs_from_speed(log(50.0, 3000.0)) == 1
    assert pole_pairs_from_speed(log(50.0, 1500.0)) == 2
    assert pole_pairs_from_speed(log(0.5, 15.0)) == 2
    assert pole_pairs_from_speed(log(0.5, 5.0)) is None  # under 1 rad/s: standing


def _current_log(current):
    from imekf.logs.reading import LoggedData

    n = current.shape[0]
    return LoggedData(time=np.arange(n) * 1e-4, stator_voltage=np.zeros((n, 2)),
                      stator_current=current, measured_speed_rpm=None, sample_period=1e-4)


def test_turns_count_only_the_current_above_a_fifth_of_its_peak():
    """3 turns at 10 A, then 2 at 2.5 A (above 0.2 x 10 A), then 5 at 1 A (below): 5
    turns, from a start at 1 rad (the count is the angle turned, not where it ends)."""
    from imekf.identify.checks import turns

    per_turn = 1000
    amplitude = np.concatenate((np.full(3 * per_turn, 10.0), np.full(2 * per_turn, 2.5),
                                np.full(5 * per_turn, 1.0)))
    angle = 1.0 + 2 * np.pi * np.arange(amplitude.size) / per_turn
    current = amplitude[:, None] * np.column_stack((np.cos(angle), np.sin(angle)))
    last_big = 5 * per_turn - 1
    assert turns(_current_log(current)) == pytest.approx(
        (angle[last_big] - angle[0]) / (2 * np.pi), rel=1e-9)


def test_turns_of_one_or_two_large_samples():
    """One sample above a fifth of the peak: no turn; two, a quarter turn apart: 0.25."""
    from imekf.identify.checks import turns

    one = np.full((100, 2), 0.01)
    one[40] = (5.0, 0.0)
    assert turns(_current_log(one)) == 0.0
    two = one.copy()
    two[60] = (0.0, 5.0)
    assert turns(_current_log(two)) == pytest.approx(0.25, rel=1e-12)
