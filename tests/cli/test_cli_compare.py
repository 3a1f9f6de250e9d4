"""`imekf compare`: the grid runs, variants recover their extra states, failures are honest."""

import csv

import numpy as np
import pytest

from imekf.cli.main import main
from imekf.estimators.registry import REGISTRY
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import library_names, load_scenario

HALVES = (library_names()[0::2], library_names()[1::2])
"""The shipped scenarios in two halves: every cell of the grid runs, in two tests of about
half the time each (the whole grid is some 25 s)."""


@pytest.mark.parametrize("scenarios", HALVES, ids=["first-half", "second-half"])
def test_every_cell_of_a_shortened_grid_runs(tmp_path, capsys, scenarios):
    assert main(["compare", "--scenarios", *scenarios, "--duration", "0.8", "--out",
                 str(tmp_path), "--no-progress", "--no-figures"]) == 0
    with open(tmp_path / "comparison.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(scenarios) * (len(REGISTRY) + 1)
    assert {r["scenario"] for r in rows} == set(scenarios)
    assert {r["estimator"] for r in rows} == {*REGISTRY, "recommended"}
    assert all(r["verdict"] in ("ok", "biased", "failed", "diverged") for r in rows)
    assert not list(tmp_path.glob("*.png"))  # --no-figures (with them: the test below)
    assert "| scenario | estimator | verdict |" in (tmp_path / "comparison.md").read_text()


def test_each_scenario_has_its_figure(quick_compare_folder):
    for name in ("load-step", "low-speed"):
        assert (quick_compare_folder / f"{name}.png").read_bytes()[:4] == b"\x89PNG"


def test_the_halves_are_the_whole_grid():
    assert sorted(HALVES[0] + HALVES[1]) == sorted(library_names())


def test_rotor_resistance_variant_recovers_the_hot_rotor():
    scenario = load_scenario("hot-motor").with_drive(estimator={"name": "ekf-rr"})
    result = run_scenario(scenario)
    steady = result.time > scenario.duration - scenario.steady_window
    estimate = result.estimated_extras[:, 0][steady].mean()
    assert estimate == pytest.approx(1.5 * scenario.motor.rotor_resistance, rel=0.05)


def test_load_torque_variant_tracks_the_step():
    scenario = load_scenario("load-step").with_drive(estimator={"name": "ekf-load"})
    result = run_scenario(scenario)
    rated = scenario.motor.rated_torque
    loaded = (result.time > 2.0) & (result.time < 2.5)  # step at 1.5 s, removed at 2.5 s
    error = result.estimated_extras[:, 0][loaded] - result.load_torque[loaded]
    assert np.abs(error).max() < 0.05 * rated
    after = result.time > 3.0
    assert np.abs(result.estimated_extras[:, 0][after]).max() < 0.05 * rated


def test_failures_are_reported_not_hidden(tmp_path, capsys):
    assert main(["compare", "--scenarios", "hot-motor", "--estimators", "ekf-rr-sensorless",
                 "ekf", "--out", str(tmp_path), "--no-progress"]) == 0
    with open(tmp_path / "comparison.csv") as f:
        rows = {r["estimator"]: r for r in csv.DictReader(f)}
    assert rows["ekf-rr-sensorless"]["verdict"] == "failed"
    assert rows["ekf"]["verdict"] == "biased"  # nominal R_r: the speed is off by the slip error


def test_unknown_estimator_exits_2(tmp_path, capsys):
    assert main(["compare", "--estimators", "kalman", "--out", str(tmp_path)]) == 2
    assert "--estimators kalman: must be one of" in capsys.readouterr().err


def test_help_lists_every_estimator_with_what_it_needs(capsys):
    from imekf.estimators.registry import estimator_names, estimator_spec

    with pytest.raises(SystemExit):
        main(["compare", "--help"])
    text = capsys.readouterr().out
    sensorless, sensored = text.split("  sensored (")
    for name in estimator_names():
        part = sensored if estimator_spec(name).needs_true_speed else sensorless
        assert f"    {name} " in part, name
    assert sensored.startswith("they also need the measured speed; kept apart in the table, "
                               "the verdicts, the figures and the page, not ranked")


@pytest.mark.parametrize("command, apart", [
    ("simulate", "the drive is then not sensorless"),
    ("estimate", "not runnable here: a log's speed_rpm is for comparison only"),
])
def test_simulate_and_estimate_help_list_the_estimators_too(capsys, command, apart):
    from imekf.estimators.registry import estimator_names, estimator_spec

    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = capsys.readouterr().out
    sensorless, sensored = text.split("  sensored (they also need the measured speed; ")
    assert sensored.startswith(apart)
    for name in estimator_names():
        spec = estimator_spec(name)
        part = sensored if spec.needs_true_speed else sensorless
        assert f"    {name:20} {spec.description}" in part, name
    # the description is wrapped, the list kept as written
    assert max(len(line) for line in sensorless.split("estimators (")[0].splitlines()) <= 100


def test_the_sensored_estimators_stand_apart_and_extra_states_are_numbers(tmp_path, capsys):
    import json

    assert main(["compare", "--scenarios", "hot-motor", "--estimators", "ekf-rr", "ekf-rs",
                 "--duration", "0.6", "--out", str(tmp_path), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    sensorless, sensored = printed.split("Sensored: reads the measured speed")
    assert "| ekf-rs |" in sensorless and "ekf-rr" not in sensorless
    assert "| ekf-rr |" in sensored
    rows = {r["estimator"]: r for r in json.loads((tmp_path / "comparison.json").read_text())}
    assert rows["ekf-rr"]["sensored"] is True and rows["ekf-rs"]["sensored"] is False
    plant = load_scenario("hot-motor").plant_motor
    rr = rows["ekf-rr"]["extra_states"]["rotor_resistance"]
    assert rr["truth"] == pytest.approx(plant.rotor_resistance)
    assert rr["error"] == pytest.approx(100 * (rr["final"] / rr["truth"] - 1))
    assert rows["ekf-rs"]["extra_states"]["stator_resistance"]["truth"] == pytest.approx(
        plant.stator_resistance)
    page = (tmp_path / "report.html").read_text()
    assert '<table id="verdicts-sensored">' in page
    assert 'id="comparison-table-sensored"' in page
