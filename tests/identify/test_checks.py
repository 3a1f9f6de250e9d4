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
