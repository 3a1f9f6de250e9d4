"""`imekf compare`: the grid runs, variants recover their extra states, failures are honest."""

import csv

import numpy as np
import pytest

from imekf.cli.main import main
from imekf.estimators.registry import REGISTRY
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import library_names, load_scenario


def test_every_cell_of_a_shortened_grid_runs(tmp_path, capsys):
    assert main(["compare", "--duration", "0.8", "--out", str(tmp_path), "--no-progress"]) == 0
    with open(tmp_path / "comparison.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(library_names()) * len(REGISTRY)
    assert {r["estimator"] for r in rows} == set(REGISTRY)
    assert all(r["verdict"] in ("ok", "biased", "failed", "diverged") for r in rows)
    for name in library_names():
        assert (tmp_path / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert "| scenario | estimator | verdict |" in (tmp_path / "comparison.md").read_text()


def test_rotor_resistance_variant_recovers_the_hot_rotor():
    scenario = load_scenario("hot-motor").with_drive(estimator={"name": "ekf-rr"})
    result = run_scenario(scenario)
    steady = result.time > scenario.duration - scenario.steady_window
    estimate = result.estimated_extra[steady].mean()
    assert estimate == pytest.approx(1.5 * scenario.motor.rotor_resistance, rel=0.05)


def test_load_torque_variant_tracks_the_step():
    scenario = load_scenario("load-step").with_drive(estimator={"name": "ekf-load"})
    result = run_scenario(scenario)
    rated = scenario.motor.rated_torque
    loaded = (result.time > 2.0) & (result.time < 2.5)  # step at 1.5 s, removed at 2.5 s
    error = result.estimated_extra[loaded] - result.load_torque[loaded]
    assert np.abs(error).max() < 0.05 * rated
    after = result.time > 3.0
    assert np.abs(result.estimated_extra[after]).max() < 0.05 * rated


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
