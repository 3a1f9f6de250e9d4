"""An estimator's extra states reach every output of a run: the traces, metrics.json
(steady mean, truth, error), the estimate file's columns, the figures and the page."""

import json

import numpy as np
import pytest

from imekf.estimators.registry import REGISTRY
from imekf.io.tables import read_table
from imekf.reports.run_report import write_run
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario


def test_every_extra_state_has_its_own_column_name():
    keys = [e.key for spec in REGISTRY.values() for e in spec.extras]
    assert set(keys) == {"load_torque", "stator_resistance", "rotor_resistance"}
    for spec in REGISTRY.values():
        assert len({e.key for e in spec.extras}) == len(spec.extras)
        assert spec.record_columns == 5 + len(spec.extras)


@pytest.fixture(scope="module")
def warm_run(tmp_path_factory):
    scenario = load_scenario("hot-motor-estimated").shortened(1.2).with_drive(estimator={
        "name": "ekf-rs-rr"})
    result = run_scenario(scenario)
    out = tmp_path_factory.mktemp("extras") / "run"
    report = write_run(scenario, result, out, html=True)
    return scenario, result, out, report


def test_traces_and_metrics_hold_the_extra_states_and_their_errors(warm_run):
    scenario, result, out, report = warm_run
    traces = read_table(out / "traces.csv")
    extras = json.loads((out / "metrics.json").read_text())["extra_states"]
    assert extras == report["extra_states"]
    steady = traces["t"] >= traces["t"][-1] - scenario.steady_window + 1e-9
    plant = scenario.plant_motor
    for key, truth in (("stator_resistance", plant.stator_resistance),
                       ("rotor_resistance", plant.rotor_resistance)):
        column = traces[f"{key}_hat"]
        assert np.all(np.isfinite(column))
        mean = float(np.mean(column[steady]))
        assert extras[key]["final"] == pytest.approx(mean, rel=1e-6)
        assert extras[key]["truth"] == pytest.approx(truth, rel=1e-12)
        assert extras[key]["error"] == pytest.approx(100 * (mean / truth - 1), abs=1e-4)
        assert extras[key]["unit"] == "ohm" and extras[key]["error_unit"] == "%"


def test_the_page_draws_them(warm_run):
    _, _, out, _ = warm_run
    page = (out / "report.html").read_text()
    assert "stator resistance: estimated" in page and "rotor resistance: estimated" in page
    assert "load torque: estimated and true" not in page  # not this estimator's


def test_a_run_without_extra_states_writes_none(tmp_path):
    scenario = load_scenario("load-step").shortened(0.3)
    report = write_run(scenario, run_scenario(scenario), tmp_path / "run", html=False)
    assert report["extra_states"] == {}
    assert not [c for c in read_table(tmp_path / "run" / "traces.csv")
                if c.endswith("resistance_hat") or c == "load_torque_hat"]
