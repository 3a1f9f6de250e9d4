"""An estimator's extra states reach every output of a run: the traces (the estimate and
its truth beside it, the unit in the names), metrics.json (final value, truth, error),
the estimate file's columns, the figure of the extra states, the page and the terminal."""

import json

import numpy as np
import pytest

from imekf.estimators.registry import REGISTRY, ExtraState
from imekf.io.tables import read_table
from imekf.reports.run_report import extra_states_text, write_run
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario


def test_every_extra_state_has_its_own_column_name_with_its_unit():
    columns = {e.key: e.column for spec in REGISTRY.values() for e in spec.extras}
    assert columns == {"load_torque": "load_torque_nm",
                       "stator_resistance": "stator_resistance_ohm",
                       "rotor_resistance": "rotor_resistance_ohm",
                       "magnetizing_inductance": "magnetizing_inductance_h"}
    assert ExtraState("flux_offset", "psi_0", "Wb", "x").column == "flux_offset_wb"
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


def test_traces_hold_each_estimate_with_its_truth_beside_it(warm_run):
    scenario, result, out, _ = warm_run
    traces = read_table(out / "traces.csv")
    names = list(traces)
    plant = scenario.plant_motor
    assert plant.stator_resistance != scenario.motor.stator_resistance  # a hot motor
    for column, truth in (("stator_resistance_ohm", plant.stator_resistance),
                          ("rotor_resistance_ohm", plant.rotor_resistance)):
        assert names.index(column) == names.index(f"{column}_hat") + 1
        assert np.all(traces[column] == truth)
        assert np.all(np.isfinite(traces[f"{column}_hat"]))
    np.testing.assert_array_equal(traces["stator_resistance_ohm_hat"],
                                  result.extra_states["stator_resistance"])
    units = json.loads((out / "metrics.json").read_text())["trace_columns"]
    assert units["stator_resistance_ohm_hat"] == "ohm (estimated R_s)"
    assert units["rotor_resistance_ohm"] == "ohm (true R_r)"
    assert list(units) == names


def test_metrics_hold_the_final_values_and_their_errors(warm_run):
    scenario, _, out, report = warm_run
    traces = read_table(out / "traces.csv")
    document = json.loads((out / "metrics.json").read_text())
    extras = document["extra_states"]
    assert extras == report["extra_states"]
    assert list(extras) == ["stator_resistance", "rotor_resistance"]
    steady = traces["t"] >= traces["t"][-1] - scenario.steady_window + 1e-9
    plant = scenario.plant_motor
    for key, truth in (("stator_resistance", plant.stator_resistance),
                       ("rotor_resistance", plant.rotor_resistance)):
        entry = extras[key]
        mean = float(np.mean(traces[f"{key}_ohm_hat"][steady]))
        assert entry["final"] == pytest.approx(mean, rel=1e-6)
        assert entry["truth"] == pytest.approx(truth, rel=1e-12)
        assert entry["error"] == pytest.approx(100 * (mean / truth - 1), abs=1e-4)
        assert entry["unit"] == "ohm" and entry["error_unit"] == "%"
        assert entry["column"] == f"{key}_ohm"
        assert entry["window_s"] == pytest.approx([traces["t"][steady][0], traces["t"][-1]])
    assert document["estimator"] == {
        "name": "ekf-rs-rr", "description": REGISTRY["ekf-rs-rr"].description,
        "reads_measured_speed": False, "mode": "sensorless (ekf-rs-rr)"}


def test_the_terminal_says_them():
    extras = {"stator_resistance": {"symbol": "R_s", "unit": "ohm", "final": 4.8111,
                                    "truth": 4.81, "error": 0.0231, "error_unit": "%",
                                    "window_s": [0.7, 1.2]},
              "load_torque": {"symbol": "T_L", "unit": "N m", "final": 7.3, "truth": None,
                              "error": None, "error_unit": "N m", "window_s": [0.9, 0.9]}}
    first, second = extra_states_text(extras).splitlines()
    assert first.split() == ["estimated", "R_s", "(steady", "mean)", "4.811", "ohm", "true",
                             "4.81", "ohm,", "error", "+0.02", "%"]
    assert second.split() == ["estimated", "T_L", "(at", "t", "=", "0.9", "s)", "7.3", "N",
                              "m"]


def test_the_figure_draws_each_estimate_against_its_truth(warm_run, tmp_path, monkeypatch):
    from imekf.reports.drive_report import plot_extra_states
    from imekf.reports.plotting import plt

    scenario, result, out, report = warm_run
    assert report["files"]["extra_states"] == out / "extra_states.png"
    assert (out / "extra_states.png").stat().st_size > 10_000
    figures = []
    close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig: (figures.append(fig), close(fig)))
    plot_extra_states(result, tmp_path / "x.png", scenario.plant_motor, title="T")
    (figure,) = figures
    axes = figure.axes
    assert [ax.get_ylabel() for ax in axes] == ["R_s (ohm)", "R_r (ohm)"]
    assert axes[0].get_title() == "T"
    for ax, symbol, truth in zip(axes, ("R_s", "R_r"), (scenario.plant_motor.stator_resistance,
                                                         scenario.plant_motor.rotor_resistance),
                                 strict=True):
        lines = {line.get_label(): line for line in ax.get_lines()}
        assert set(lines) == {f"true {symbol}", f"estimated {symbol} (ekf-rs-rr)"}
        assert np.all(lines[f"true {symbol}"].get_ydata() == truth)


def test_the_page_draws_and_tables_them(warm_run):
    _, _, out, _ = warm_run
    page = (out / "report.html").read_text()
    assert "R_s: estimated and true" in page and "R_r: estimated and true" in page
    assert "T_L: estimated and true" not in page  # not this estimator's
    assert '<table id="extra-states">' in page and "Extra states of ekf-rs-rr" in page
    assert "stator_resistance_ohm_hat" not in page.split("Not drawn")[-1][:2000]


def test_the_page_of_an_older_folder_draws_key_hat_columns():
    """An extra_states entry without ``column`` (a folder whose traces named the estimate
    ``<key>_hat``): drawn under its key, its truth listed as not drawn."""
    from imekf.reports.html.run_page import extra_state_panels, panel_data, run_panels

    document = {"extra_states": {"rotor_resistance": {"symbol": "R_r", "unit": "ohm"}}}
    (panel,) = extra_state_panels(document)
    assert [t.source for t in panel.traces] == ["rotor_resistance", "rotor_resistance_hat"]
    columns = {"t": np.arange(10) * 1e-4, "rotor_resistance_hat": np.full(10, 2.0)}
    data = panel_data(columns, run_panels(document)[-1:])
    assert data["missing"] == ["R_r: estimated and true: true R_r"]
    assert [t["label"] for t in data["panels"][0]["traces"]] == ["estimated R_r"]


def test_a_run_without_extra_states_writes_none(tmp_path):
    scenario = load_scenario("load-step").shortened(0.3)
    report = write_run(scenario, run_scenario(scenario), tmp_path / "run", html=False)
    assert report["extra_states"] == {} and "extra_states" not in report["files"]
    assert not (tmp_path / "run" / "extra_states.png").exists()
    assert not [c for c in read_table(tmp_path / "run" / "traces.csv")
                if c.endswith(("_ohm_hat", "_nm_hat"))]


def test_a_load_torque_estimate_is_compared_with_the_load(tmp_path):
    scenario = load_scenario("load-step").shortened(2.0).with_drive(estimator={
        "name": "ekf-load"})
    result = run_scenario(scenario)
    report = write_run(scenario, result, tmp_path / "run", html=False, figures=False)
    traces = read_table(tmp_path / "run" / "traces.csv")
    np.testing.assert_array_equal(traces["load_torque_nm"], traces["load_torque"])
    entry = report["extra_states"]["load_torque"]
    steady = traces["t"] >= traces["t"][-1] - scenario.steady_window + 1e-9
    truth = float(np.mean(traces["load_torque"][steady]))
    assert truth > 10.0  # the rated-load step at 1.5 s
    assert entry["truth"] == pytest.approx(truth)
    assert entry["error_unit"] == "% rated"
    assert entry["error"] == pytest.approx(100 * (entry["final"] - truth)
                                           / scenario.motor.rated_torque)


def test_a_run_that_stopped_reports_its_last_values(tmp_path):
    import dataclasses

    from imekf.reports.run_report import run_extra_states

    scenario = load_scenario("hot-motor-estimated").shortened(0.5).with_drive(estimator={
        "name": "ekf-rs"})
    result = run_scenario(scenario)
    stopped = dataclasses.replace(result, diverged_at=len(result.time),
                                  divergence_message="made up")
    entry = run_extra_states(scenario, stopped)["stator_resistance"]
    assert entry["final"] == result.extra_states["stator_resistance"][-1]
    assert entry["window_s"] == [result.time[-1], result.time[-1]]
