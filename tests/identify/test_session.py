"""identify(): which fit each value comes from, the mechanics given or fitted, the
warnings it must give, and the values passed from one fit to the next."""

import dataclasses

import pytest
from identify_data import designed_logs

from imekf.identify import runs
from imekf.identify.designed import fit_no_load
from imekf.identify.session import identify


def test_each_value_comes_from_the_test_that_measures_it(motulator_logs):
    """R_s and the voltage error from the DC test, L_sigma and R_R from the single-axis
    test (fitted with the DC test's R_s, so it reports none of its own), L_M from the
    no-load run; the split asked for is the one kept."""
    motor, dc, sa, nl = motulator_logs
    result = identify([dc, sa, nl], pole_pairs=2, inertia=0.015, split="inverse-gamma")
    assert result.origin == {"stator_resistance": "dc", "voltage_error": "dc",
                             "leakage_inductance": "single-axis",
                             "rotor_resistance": "single-axis",
                             "magnetizing_inductance": "no-load"}
    single_axis = result.fits[1]
    assert "stator_resistance" not in single_axis.parameters
    assert result.parameters["stator_resistance"] == result.fits[0].parameters[
        "stator_resistance"]
    assert result.parameters["magnetizing_inductance"] == result.fits[2].parameters[
        "magnetizing_inductance"]
    assert result.split == "inverse-gamma" and result.motor.rotor_inductance == \
        result.motor.magnetizing_inductance
    assert not [n for n in result.notes if n.startswith("WARNING")]
    # without the no-load run, L_M is the single-axis test's
    alone = identify([dc, sa], pole_pairs=2, inertia=0.015)
    assert alone.origin["magnetizing_inductance"] == "single-axis"
    assert alone.parameters["magnetizing_inductance"] == alone.fits[1].parameters[
        "magnetizing_inductance"]


def test_the_no_load_fit_gets_the_slip_data_and_the_mechanics_their_source():
    """With a speed column the no-load L_M is the slip-corrected one, from the L_sigma,
    R_R and R_s of the other tests and the pole pairs from the speed; inertia and
    friction come from the start-up unless given (a given value wins)."""
    motor, dc, sa, _ = designed_logs("simscape-4kw")
    nl = runs.no_load_log(motor, with_speed=True)
    result = identify([dc, sa, nl])
    p = result.parameters
    expected = fit_no_load(nl, p["leakage_inductance"], p["rotor_resistance"].value,
                           p["stator_resistance"].value, motor.pole_pairs)
    assert p["magnetizing_inductance"] == expected.parameters["magnetizing_inductance"]
    assert result.motor.pole_pairs == motor.pole_pairs
    fitted_inertia, fitted_friction = p["inertia"].value, p["friction"].value
    given = identify([dc, sa, nl], inertia=0.02)
    assert given.motor.inertia == 0.02 and "inertia" not in given.origin
    assert given.motor.friction == pytest.approx(fitted_friction, rel=1e-12)
    assert given.origin["friction"] == "no-load"
    no_friction = identify([dc, sa, nl], friction=0.0)  # zero friction is a value
    assert no_friction.motor.friction == 0.0
    assert no_friction.motor.inertia == pytest.approx(fitted_inertia, rel=1e-12)


def test_a_no_load_run_of_another_motor_is_named(motulator_logs):
    """A no-load run whose L_M is four times the single-axis test's (its current scaled
    down by 4) draws the warning that the logs may not be of one motor."""
    _, dc, sa, nl = motulator_logs
    other = dataclasses.replace(nl, stator_current=nl.stator_current / 4, source="other.csv")
    result = identify([dc, sa, other], pole_pairs=2, inertia=0.015)
    warnings = [n for n in result.notes if n.startswith("WARNING: L_M of the no-load run")]
    assert len(warnings) == 1 and "other.csv" in warnings[0]
    assert result.parameters["magnetizing_inductance"].value > 3 * result.fits[1].parameters[
        "magnetizing_inductance"].value


def test_a_fit_that_does_not_describe_its_log_is_named(motulator_logs):
    """Noise added to a no-load log after its fit's model (0.12 A, 6 times the sensor
    noise, as steps every 10 ms that its second differences do not see) leaves a
    residual beyond 4 x the log's noise: a warning names the fit and the log."""
    import numpy as np

    _, dc, sa, nl = motulator_logs
    rng = np.random.default_rng(3)
    steps = np.repeat(rng.normal(0.0, 0.12, (nl.time.size // 100 + 1, 2)), 100, axis=0)
    bad = dataclasses.replace(nl, stator_current=nl.stator_current + steps[:nl.time.size],
                              source="bad.csv")
    result = identify([dc, sa, bad], pole_pairs=2, inertia=0.015)
    warnings = [n for n in result.notes if n.startswith("WARNING: the no-load fit")]
    assert len(warnings) == 1 and "bad.csv" in warnings[0]


def test_logs_that_leave_the_leakage_open_are_refused_by_name(motulator_logs):
    """A DC test and a no-load run give R_s and L_s but not how L_s splits: the set is
    refused, naming what is missing."""
    from imekf.errors import InputDataError

    _, dc, _, nl = motulator_logs
    with pytest.raises(InputDataError, match="do not determine rotor_resistance, "
                                             "leakage_inductance, magnetizing_inductance"):
        identify([dc, nl], pole_pairs=2, inertia=0.015)


def test_given_kinds_and_pole_pairs_are_the_ones_used(motulator_logs):
    """A kind given wins over the one found (a no-load run with a start-up, given as a
    running log, is fitted as one); 1 and MAX_POLE_PAIRS pole pairs are accepted."""
    from imekf.identify.session import MAX_POLE_PAIRS

    motor, dc, sa, _ = designed_logs("simscape-4kw")
    nl = runs.no_load_log(motor, with_speed=True)
    result = identify([dc, sa, nl], kinds=[None, None, "running"], inertia=motor.inertia)
    assert [f.kind for f in result.fits] == ["dc", "single-axis", "running"]
    _, dc, sa, nl = motulator_logs
    for p in (1, MAX_POLE_PAIRS):
        assert identify([dc, sa, nl], pole_pairs=p, inertia=0.015).motor.pole_pairs == p


def test_implausible_values_are_named():
    import numpy as np

    from imekf.identify.circuit import Estimate
    from imekf.identify.designed import TestFit
    from imekf.identify.session import _implausible

    def fit(**values):
        return TestFit("no-load", "x.csv", {k: Estimate(v, 0.0, "H") for k, v in values.items()},
                       0.0, np.zeros(1), np.zeros(1), np.zeros(1))

    assert _implausible(fit(stator_inductance=0.2, magnetizing_inductance=0.18)) is None
    assert _implausible(fit(stator_inductance=2e6)) == "stator_inductance = 2e+06 H"
    assert _implausible(fit(magnetizing_inductance=1e-7)) == "magnetizing_inductance = 1e-07 H"
    assert _implausible(fit(stator_inductance=1e6)) is None  # the range's ends are in it


def test_a_single_axis_test_alone_gives_r_s_and_the_voltage_error(motulator_logs):
    """Without a DC test the single-axis test fits R_s and the dead-time voltage error
    itself (starting from no error), and identify() keeps both; no friction given or
    identified is zero; the motor gets the name asked for; the circuit is the four values
    kept; each fit is announced before it runs."""
    import numpy as np

    from imekf.identify.circuit import InverseGamma

    motor, _, sa, _ = motulator_logs
    said = []
    result = identify([sa], pole_pairs=2, inertia=0.015, name="bench motor",
                      progress=said.append)
    assert result.origin["stator_resistance"] == "single-axis"
    assert result.origin["voltage_error"] == "single-axis"
    u_dc = round(np.sqrt(2) * motor.rated.voltage)  # 2 us dead time of a 100 us period
    assert result.parameters["voltage_error"].value == pytest.approx(4 / 3 * u_dc * 0.02,
                                                                     rel=0.02)
    assert result.parameters["stator_resistance"].value == pytest.approx(
        motor.stator_resistance, rel=0.01)
    assert result.motor.friction == 0.0 and result.motor.inertia == 0.015
    assert result.motor.name == "bench motor"
    keys = ("stator_resistance", "rotor_resistance", "leakage_inductance",
            "magnetizing_inductance")
    assert result.circuit == InverseGamma(**{k: result.parameters[k].value for k in keys})
    assert said == [f"single-axis test {sa.source}"]


def test_a_no_load_inductance_below_the_leakage_names_where_the_leakage_came_from(
        motulator_logs):
    """A no-load run whose current is 20 times too large gives L_s = L_M/20 or so, below the
    single-axis test's L_sigma: refused, naming the test the leakage came from (the
    standstill test when fit_no_load is not told)."""
    from imekf.errors import InputDataError

    _, dc, sa, nl = motulator_logs
    scaled = dataclasses.replace(nl, stator_current=20 * nl.stator_current,
                                 source="scaled.csv")
    with pytest.raises(InputDataError, match=f"of the single-axis test {sa.source}: the logs "
                                             "do not belong"):
        identify([dc, sa, scaled], pole_pairs=2, inertia=0.015)
    leakage = identify([dc, sa], pole_pairs=2, inertia=0.015).parameters["leakage_inductance"]
    with pytest.raises(InputDataError, match="of the standstill test: the logs do not"):
        fit_no_load(scaled, leakage)


def test_a_no_load_inductance_within_a_factor_3_draws_no_warning(motulator_logs):
    """L_M of a no-load run half the single-axis test's (its current doubled) is within the
    factor LM_AGREEMENT = 3 of it: no warning; the default motor name is "identified"."""
    _, dc, sa, nl = motulator_logs
    doubled = dataclasses.replace(nl, stator_current=2 * nl.stator_current)
    result = identify([dc, sa, doubled], pole_pairs=2, inertia=0.015)
    ratio = (result.parameters["magnetizing_inductance"].value
             / result.fits[1].parameters["magnetizing_inductance"].value)
    assert 0.4 < ratio < 0.6
    assert not [n for n in result.notes if n.startswith("WARNING: L_M")]
    assert result.motor.name == "identified"


def test_a_running_log_with_standstill_tests_leaves_l_m_to_the_single_axis_test(
        motulator_logs, motulator_running):
    """Without a no-load run, L_M comes from the single-axis test when there is one, not
    from the running log (which gives it only when nothing else does)."""
    _, dc, sa, _ = motulator_logs
    result = identify([dc, sa, motulator_running], inertia=0.015)
    assert result.origin["magnetizing_inductance"] == "single-axis"
    assert result.parameters["magnetizing_inductance"] == result.fits[1].parameters[
        "magnetizing_inductance"]
    alone = identify([motulator_running], inertia=0.015)
    assert alone.origin["magnetizing_inductance"] == "running"


def test_a_running_log_and_a_no_load_run_give_the_four_values(motulator_logs,
                                                              motulator_running):
    """A running log gives R_s, L_sigma and R_R, a no-load run without speed L_M (no
    single-axis L_M to compare it with); the pole pairs come from the running log."""
    _, _, _, nl = motulator_logs
    result = identify([motulator_running, nl], inertia=0.015)
    assert result.origin == {"stator_resistance": "running", "leakage_inductance": "running",
                             "rotor_resistance": "running",
                             "magnetizing_inductance": "no-load"}
    assert result.motor.pole_pairs == 2
    assert result.parameters["magnetizing_inductance"].value == pytest.approx(0.224, rel=0.05)
