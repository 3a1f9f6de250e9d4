"""Study files: grids, distributions, seeds, the study hash, and bad files."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from study_data import STUDY, write_study

from imekf.errors import ImekfError, ParameterError
from imekf.sweep import load_study, study_names
from imekf.sweep.study import Distribution, MonteCarlo, drive_run


def test_grid_is_the_product_with_the_last_axis_fastest(tiny_study):
    study = load_study(tiny_study)
    assert study.size == 3 * 2 * 2
    runs = study.runs()
    assert [r["run"] for r in runs] == list(range(12))
    assert [r["estimator.Rr"] for r in runs[:4]] == [-20.0] * 4
    assert [r["estimator.Lm"] for r in runs[:4]] == [-10.0, -10.0, 10.0, 10.0]
    assert [r["draw"] for r in runs[:4]] == [0, 1, 0, 1]
    assert study.grid["estimator.Rr"] == (-20.0, 0.0, 20.0)
    assert study.main_axes == ("estimator.Rr", "estimator.Lm")


def test_every_grid_point_sees_the_same_draws_from_the_seed(tiny_study):
    runs = load_study(tiny_study).runs()
    seeds = [r["seed"] for r in runs]
    assert seeds[0:2] == seeds[2:4] == seeds[10:12]
    expected = np.random.default_rng(7).integers(0, 1000, 2)
    assert seeds[0:2] == [int(v) for v in expected]


def test_logspace_and_distributions(tmp_path):
    text = STUDY.replace('"estimator.Lm" = [-10.0, 10.0]',
                         '"drive.sample_period" = { logspace = [-4.0, -3.0, 3] }')
    text = text.replace('seed = { distribution = "integers", low = 0, high = 1000 }',
                        '"estimator.Rs" = { distribution = "normal", mean = 1.0, std = 2.0 }')
    study = load_study(write_study(tmp_path, text))
    assert study.grid["drive.sample_period"] == pytest.approx((1e-4, 10**-3.5, 1e-3))
    draws = [r["estimator.Rs"] for r in study.runs()[:2]]
    assert draws == list(np.random.default_rng(7).normal(1.0, 2.0, 2))


@given(st.integers(0, 2**31), st.integers(1, 50), st.integers(1, 60))
def test_draws_are_numpys_from_the_seed_axis_by_axis(seed, count, limit):
    """The draws are NumPy's default_rng(seed): each axis's ``count`` values in the order of
    the axes, from its distribution; ``limit`` keeps the first ones of the same values."""
    mc = MonteCarlo(count=count, seed=seed,
                    axes={"estimator.Rr": Distribution("uniform", (-30.0, 30.0)),
                          "noise": Distribution("normal", (0.02, 0.005)),
                          "seed": Distribution("integers", (0, 100))})
    rng = np.random.default_rng(seed)
    expected = {"estimator.Rr": rng.uniform(-30.0, 30.0, count).tolist(),
                "noise": rng.normal(0.02, 0.005, count).tolist(),
                "seed": rng.integers(0, 100, count).tolist()}
    draws = mc.draws()
    assert draws == expected
    assert all(type(v) is float for v in draws["estimator.Rr"] + draws["noise"])
    assert all(type(v) is int for v in draws["seed"])
    keep = min(count, limit)
    assert mc.draws(limit) == {k: v[:keep] for k, v in expected.items()}


def test_draws_follow_their_distributions():
    """Many draws: the uniform's mean and range, the normal's mean and sd, the integers'
    range with its high end excluded (a check of the distributions, not of the code)."""
    n = 20_000
    mc = MonteCarlo(count=n, seed=11,
                    axes={"u": Distribution("uniform", (-30.0, 10.0)),
                          "g": Distribution("normal", (5.0, 2.0)),
                          "k": Distribution("integers", (3, 7))})
    draws = {k: np.array(v) for k, v in mc.draws().items()}
    assert draws["u"].min() >= -30.0 and draws["u"].max() < 10.0
    assert np.mean(draws["u"]) == pytest.approx(-10.0, abs=4 * 40 / np.sqrt(12 * n))
    assert np.mean(draws["g"]) == pytest.approx(5.0, abs=4 * 2.0 / np.sqrt(n))
    assert np.std(draws["g"]) == pytest.approx(2.0, rel=0.03)
    assert set(draws["k"].tolist()) == {3, 4, 5, 6}


def test_detuning_is_against_the_plant(tiny_study):
    study = load_study(tiny_study)
    plant = study.scenario.plant_motor
    spec = drive_run(study.scenario, {"run": 0, "draw": 0, "estimator.Rr": -20.0,
                                      "estimator.Lm": 10.0, "plant.Rs": 50.0, "speed": 300.0,
                                      "load": 1.0})
    assert spec.model.rotor_resistance == pytest.approx(0.8 * plant.rotor_resistance)
    lm = 1.1 * plant.magnetizing_inductance
    assert spec.model.magnetizing_inductance == pytest.approx(lm)
    # the leakage inductances are kept when Lm changes
    assert spec.model.stator_inductance - lm == pytest.approx(
        plant.stator_inductance - plant.magnetizing_inductance)
    assert spec.plant.stator_resistance == pytest.approx(1.5 * plant.stator_resistance)
    # the drive does not know of the plant's change (no estimator.Rs axis)
    assert spec.model.stator_resistance == study.scenario.motor.stator_resistance
    assert max(spec.speed_reference.values) == pytest.approx(300.0)
    assert max(spec.load_torque.values) == pytest.approx(plant.rated_torque)
    assert (spec.duration, spec.steady_window, spec.plant_initial_speed_rpm) == (
        study.scenario.duration, study.scenario.steady_window,
        study.scenario.plant_initial_speed_rpm)


def test_detuning_of_a_changed_plant_and_explicit_inductances(tiny_study):
    """The drive's error is against the plant as changed: plant R_r +20 %, drive R_r -10 %
    of that; an explicit L_s change wins over the one L_m implies; a whole-number seed
    given as a float is the integer seed."""
    study = load_study(tiny_study)
    base = study.scenario.plant_motor
    spec = drive_run(study.scenario, {"run": 0, "draw": 0, "plant.Rr": 20.0,
                                      "estimator.Rr": -10.0, "estimator.Lm": 10.0,
                                      "estimator.Ls": 5.0, "seed": 3.0, "noise": 1.0})
    assert spec.plant.rotor_resistance == pytest.approx(1.2 * base.rotor_resistance)
    assert spec.model.rotor_resistance == pytest.approx(1.2 * 0.9 * base.rotor_resistance)
    lm = 1.1 * base.magnetizing_inductance
    assert spec.model.magnetizing_inductance == pytest.approx(lm)
    assert spec.model.stator_inductance == pytest.approx(1.05 * base.stator_inductance)
    assert spec.model.rotor_inductance == pytest.approx(
        base.rotor_inductance - base.magnetizing_inductance + lm)
    assert spec.drive.seed == 3 and type(spec.drive.seed) is int
    assert spec.drive.sensing.current_noise == 1.0 and type(
        spec.drive.sensing.current_noise) is float
    rotor = drive_run(study.scenario, {"run": 0, "draw": 0, "estimator.Lm": 10.0,
                                       "estimator.Lr": 20.0})
    assert rotor.model.rotor_inductance == pytest.approx(1.2 * base.rotor_inductance)
    assert rotor.model.stator_inductance == pytest.approx(
        base.stator_inductance - base.magnetizing_inductance + lm)


def test_hash_ignores_formatting_and_follows_values(tmp_path):
    a = load_study(write_study(tmp_path, STUDY)).source_hash
    b = load_study(write_study(tmp_path, "# a comment\n" + STUDY.replace(" = ", "=")))
    assert b.source_hash == a
    c = load_study(write_study(tmp_path, STUDY.replace("seed = 7", "seed = 8")))
    assert c.source_hash != a
    from study_data import BASE

    d = load_study(write_study(tmp_path, STUDY, BASE.replace("600.0", "700.0")))
    assert d.source_hash != a


def test_shipped_studies_load():
    assert study_names() == ["detuning-rr-lm", "noise-monte-carlo"]
    detuning = load_study("detuning-rr-lm")
    assert detuning.size == 13 * 13 * 3
    assert detuning.grid["estimator.Rr"][0] == -30.0 and detuning.grid["estimator.Rr"][-1] == 30.0
    assert detuning.scenario.duration == 3.0
    noise = load_study("noise-monte-carlo")
    assert noise.size == 200 and len({r["seed"] for r in noise.runs()}) == 200
    assert math.isclose(noise.failure_tolerance_rpm, 0.05 * 1438)


BAD = [
    ('"estimator.Lm" = [-10.0, 10.0]', '"estimator.Xy" = [1.0]', "unknown axis 'estimator.Xy'"),
    ('"estimator.Lm" = [-10.0, 10.0]', 'wobble = [1.0]', "unknown axis 'wobble'"),
    ('"estimator.Lm" = [-10.0, 10.0]', '"estimator.Lm" = []', "estimator.Lm: empty grid"),
    ('"estimator.Lm" = [-10.0, 10.0]', '"estimator.Lm" = { linspace = [0.0, 1.0, 0] }',
     "count must be a positive integer"),
    ("count = 2", "count = -3", "count must be a positive integer, got -3"),
    ('metrics = ["speed_error_rms_rpm_steady", "flux_estimation_error_percent"]',
     'metrics = ["speed_error_rms"]', "unknown metric 'speed_error_rms'"),
    ('"estimator.Lm" = [-10.0, 10.0]', '"estimator.Ls" = [-10.0, 0.0]',
     "estimator.Ls=-10.0"),  # L_s below L_m: not a motor
    ('"estimator.Rr" = { linspace = [-20.0, 20.0, 3] }', '"estimator.Rr" = [-100.0]',
     "motor.rotor_resistance"),  # zero resistance
    ('"estimator.Lm" = [-10.0, 10.0]', '"estimator.Lm" = [-10.0, "x"]', "must all be numbers"),
    ('scenario = "base.toml"', 'scenario = "nowhere.toml"', "file not found"),
    ('low = 0, high = 1000', 'low = 5, high = 5', "high (5) must be above low (5)"),
    ('name = "tiny"', 'name = "tiny"\ncolour = "red"', "unknown key 'colour'"),
]


@pytest.mark.parametrize(("old", "new", "words"), BAD)
def test_bad_study_files_are_named(tmp_path, old, new, words):
    assert old in STUDY
    path = write_study(tmp_path, STUDY.replace(old, new))
    with pytest.raises(ImekfError) as info:
        load_study(path)
    assert words in str(info.value)
    assert str(path) in str(info.value)


def test_invalid_motor_detuning_names_the_run(tmp_path):
    text = STUDY.replace('"estimator.Lm" = [-10.0, 10.0]', '"estimator.Ls" = [-10.0]')
    with pytest.raises(ParameterError, match=r"run 0 \(estimator.Rr=-20.0, estimator.Ls=-10.0"
                                             r".*magnetizing_inductance must be below"):
        load_study(write_study(tmp_path, text))


def test_profiles_are_scaled_to_their_peak():
    """A profile scaled so that its largest magnitude is the axis value, shape and sign
    kept; a profile zero throughout scales to zero only."""
    from imekf.simulation.profiles import Profile
    from imekf.sweep.study import _scaled_profile

    base = Profile((0.0, 1.0, 2.0), (0.0, -400.0, 200.0))
    scaled = _scaled_profile(base, 100.0, "speed")
    assert scaled.times == base.times and scaled.values == pytest.approx((0.0, -100.0, 50.0))
    zero = Profile((0.0, 1.0), (0.0, 0.0))
    assert _scaled_profile(zero, 0.0, "load") == zero
    with pytest.raises(ParameterError, match="load: the base scenario's profile is zero"):
        _scaled_profile(zero, 1.0, "load")
    with pytest.raises(ParameterError, match="speed must be a number"):
        _scaled_profile(base, float("nan"), "speed")
    with pytest.raises(ParameterError, match="speed must be a number"):
        _scaled_profile(base, True, "speed")


def test_detuning_must_be_a_number():
    from imekf.motor.motor_file import load_motor
    from imekf.sweep.study import _scaled_motor

    motor = load_motor("motulator-2.2kw")
    for bad in (True, "10", float("inf")):
        with pytest.raises(ParameterError, match=r"estimator.Rr must be a number \(percent\)"):
            _scaled_motor(motor, {"Rr": bad}, "estimator")


def test_drive_axes_name_the_table_of_their_setting(tiny_study):
    """``drive.G.F`` names the key F of ``[drive.G]``; the keys of ``[drive]`` itself keep
    their short names; a setting named without its table is refused with the name to use."""
    from imekf.sweep.study import axis_kind, check_axis_name

    study = load_study(tiny_study)
    spec = drive_run(study.scenario, {"run": 0, "draw": 0, "drive.inverter.model": "switched",
                                      "drive.inverter.dead_time": 1e-6,
                                      "drive.controller.speed_bandwidth": 20.0,
                                      "drive.limits.torque_limited": False,
                                      "drive.estimator": "mras"})
    drive = spec.drive
    assert (drive.inverter.model, drive.inverter.dead_time) == ("switched", 1e-6)
    assert drive.controller.speed_bandwidth == 20.0 and not drive.limits.torque_limited
    assert drive.estimator.name == "mras"
    for name, kind in (("drive.inverter.model", "string"), ("drive.sensing.adc_bits", "integer"),
                       ("drive.limits.torque_limited", "boolean"), ("drive.seed", "integer"),
                       ("drive.sample_period", "number"), ("drive.estimator", "string")):
        check_axis_name(name)
        assert axis_kind(name) == kind
    with pytest.raises(ParameterError) as caught:
        check_axis_name("drive.dead_time")
    assert str(caught.value) == ("axis 'drive.dead_time': dead_time belongs in drive.inverter: "
                                 "name the axis drive.inverter.dead_time")
    with pytest.raises(ParameterError, match="unknown axis 'drive.inverter.dead_tme'"):
        check_axis_name("drive.inverter.dead_tme")
