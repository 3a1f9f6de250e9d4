"""A scenario's metric windows ([[scenario.windows]]): the numbers of each window against
numpy on the run's traces, the steady window unchanged, and the file's errors."""

import copy
import json
import math

import numpy as np
import pytest

from imekf.errors import ImekfError
from imekf.metrics.drive import drive_metrics, window_metrics, window_slice
from imekf.reports.run_report import run_window_metrics, windows_table, write_run
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import scenario_from_mapping

WINDOWS = [{"name": "ramp", "start": 0.4, "stop": 0.5},
           {"name": "loaded", "start": 0.62, "stop": 0.8}]
DOCUMENT = {"scenario": {"motor": "motulator-2.2kw", "duration": 0.8, "steady_window": 0.1,
                         "speed_reference": {"times": [0.0, 0.4, 0.5],
                                             "values": [0.0, 0.0, 400.0]},
                         "load_torque": {"times": [0.0, 0.6, 0.6], "values": [0.0, 0.0, 5.0]},
                         "windows": WINDOWS}}


@pytest.fixture(scope="module")
def run():
    scenario = scenario_from_mapping(copy.deepcopy(DOCUMENT), "s.toml")
    return scenario, run_scenario(scenario)


def _by_hand(result, start, stop):
    """The window's numbers from the traces: samples with start <= t < stop (to half a
    sample period), each formula written out."""
    T = result.config.sample_period
    t = result.time
    mask = (t >= start - T / 2) & (t < stop - T / 2)
    error = result.estimated_speed_rpm[mask] - result.speed_rpm[mask]
    est, true = result.estimated_flux[mask], result.rotor_flux[mask]
    true_mag = np.hypot(true[:, 0], true[:, 1])
    est_mag = np.hypot(est[:, 0], est[:, 1])
    angle = np.angle(np.exp(1j * (np.arctan2(est[:, 1], est[:, 0])
                                  - np.arctan2(true[:, 1], true[:, 0]))), deg=True)
    return {
        "speed_error_rms_rpm": np.sqrt(np.mean(error**2)),
        "speed_error_max_rpm": np.max(np.abs(error)),
        "speed_error_mean_rpm": np.mean(error),
        "speed_rpm": np.mean(result.speed_rpm[mask]),
        "speed_tracking_error_rpm": np.mean(result.speed_rpm[mask]
                                            - result.speed_reference_rpm[mask]),
        "flux_estimation_error_percent": 100 * np.sqrt(np.mean(
            np.sum((est - true) ** 2, axis=1))) / np.mean(true_mag),
        "flux_magnitude_error_percent": 100 * (np.mean(est_mag) / np.mean(true_mag) - 1),
        "flux_angle_error_deg": np.sqrt(np.mean(angle**2)),
        "flux_angle_error_max_deg": np.max(np.abs(angle)),
        "flux_wb": np.mean(true_mag),
    }, int(mask.sum())


def test_each_window_matches_numpy_on_the_traces(run):
    scenario, result = run
    numbers = run_window_metrics(scenario, result)
    assert list(numbers) == ["ramp", "loaded"]
    for row in WINDOWS:
        expected, samples = _by_hand(result, row["start"], row["stop"])
        window = window_slice(result, row["start"], row["stop"])
        assert window.stop - window.start == samples == round(
            (row["stop"] - row["start"]) / result.config.sample_period)
        got = numbers[row["name"]]
        assert (got["start_s"], got["stop_s"]) == (row["start"], row["stop"])
        for key, value in expected.items():
            assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    # the windows are the segments: the ramp's mean speed halfway, the loaded one's at 400
    assert numbers["ramp"]["speed_rpm"] == pytest.approx(200.0, abs=20.0)
    assert numbers["loaded"]["speed_rpm"] == pytest.approx(400.0, abs=20.0)


def test_the_steady_window_keeps_its_metrics(run):
    scenario, result = run
    metrics = drive_metrics(result, scenario.steady_window)
    expected, _ = _by_hand(result, 0.7, 0.8)
    assert metrics["speed_error_rms_rpm_steady"] == pytest.approx(
        expected["speed_error_rms_rpm"], rel=1e-9)
    assert metrics["steady_flux_wb"] == pytest.approx(expected["flux_wb"], rel=1e-9)
    assert metrics["speed_tracking_error_rpm"] == pytest.approx(
        expected["speed_tracking_error_rpm"], rel=1e-9)


def test_metrics_json_has_one_entry_per_window(run, tmp_path):
    scenario, result = run
    report = write_run(scenario, result, tmp_path / "run", html=False, figures=False)
    document = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert document["windows"] == report["windows"] == json.loads(json.dumps(
        run_window_metrics(scenario, result)))
    assert document["settings"]["windows_s"] == {"ramp": [0.4, 0.5], "loaded": [0.62, 0.8]}
    table = windows_table(report["windows"])
    assert len(table.splitlines()) == 2 + len(WINDOWS) and "loaded" in table
    without = scenario_from_mapping({"scenario": {k: v for k, v in DOCUMENT["scenario"].items()
                                                  if k != "windows"}}, "s.toml")
    assert without.windows == ()
    plain = write_run(without, result, tmp_path / "plain", html=False,
                      figures=False)
    assert plain["windows"] == {}
    assert "windows" not in json.loads((tmp_path / "plain" / "metrics.json").read_text())


def test_an_empty_window_is_nan(run):
    _, result = run
    n = len(result.time)
    assert all(math.isnan(v) for v in window_metrics(result, slice(n, n)).values())


@pytest.mark.parametrize("rows, words", [
    ([{"name": "a", "start": 0.5, "stop": 0.4}],
     "s.toml [[scenario.windows]] row 1: scenario.windows 'a': start (0.5 s) must be before "
     "stop (0.4 s)"),
    ([{"name": "a", "start": 0.1, "stop": 0.2}, {"name": "b", "start": 0.1}],
     "s.toml [[scenario.windows]] row 2: missing key 'stop'"),
    ([{"name": "a", "start": 0.1, "stop": 0.2, "end": 0.3}],
     "s.toml [[scenario.windows]] row 1: unknown key 'end'"),
    ([{"name": "a", "start": -0.1, "stop": 0.2}],
     "s.toml [[scenario.windows]] row 1: scenario.windows 'a': start must be a time >= 0 s"),
    ([{"name": "a", "start": 0.1, "stop": 2.0}],
     "s.toml: scenario.windows 'a': stop (2 s) is after the run's end (duration 0.8 s)"),
    ([{"name": "a", "start": 0.1, "stop": 0.2}, {"name": "a", "start": 0.3, "stop": 0.4}],
     "s.toml: scenario.windows: the name 'a' is given twice"),
    ([{"name": "a", "start": 0.1, "stop": 0.10001}],
     "s.toml: scenario.windows 'a': shorter than one sample period (0.0001 s)"),
    ({"name": "a"}, "s.toml [scenario]: windows must be an array of tables"),
])
def test_bad_windows_name_the_file_and_the_row(rows, words):
    document = copy.deepcopy(DOCUMENT)
    document["scenario"]["windows"] = rows
    with pytest.raises(ImekfError) as info:
        scenario_from_mapping(document, "s.toml")
    assert str(info.value).startswith(words), str(info.value)


def test_a_shortened_scenario_cuts_its_windows(run):
    scenario, _ = run
    short = scenario.shortened(0.45)
    assert [(w.name, w.start, w.stop) for w in short.windows] == [("ramp", 0.4, 0.45)]
