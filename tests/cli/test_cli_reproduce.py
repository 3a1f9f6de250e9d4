"""`imekf reproduce` (the main job) and `imekf simulate`: files, metrics, limits."""

import json

import pytest

from imekf.cli.main import main
from imekf.io.tables import read_table


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "--out", str(out), "--no-progress"]) == 0
    return out


def test_reproduce_meets_the_paper_targets(reproduced):
    m = json.loads((reproduced / "metrics.json").read_text())["metrics"]
    assert m["flux_magnitude_ripple_percent"] < 1.0
    assert abs(m["flux_phase_shift_deg"] - 90.0) <= 1.0
    assert m["flux_estimation_error_percent"] < 2.0
    assert m["speed_error_rms_rpm_steady"] < 3.0
    assert m["speed_error_max_rpm_startup"] < 30.0
    assert m["steady_speed_rpm"] == pytest.approx(1500.0, abs=3.0)
    for key in ("flux_angle_error_deg", "speed_error_rms_rpm_startup"):
        assert key in m


def test_reproduce_writes_figures_traces_and_assumptions(reproduced):
    for name in ("flux_steady.png", "flux_steady_with_truth.png", "speed.png",
                 "speed_with_truth.png", "overview.png"):
        assert (reproduced / name).read_bytes()[:4] == b"\x89PNG"
    traces = read_table(reproduced / "traces.csv")
    assert len(traces["t"]) == 35000
    assert {"speed_rpm", "speed_rpm_hat", "psi_alpha_hat", "psi_beta_hat"} <= set(traces)
    document = json.loads((reproduced / "metrics.json").read_text())
    text = " ".join(document["assumptions"])
    assert "inertia" in text and "CANNOT carry rated load" in text
    assert document["settings"]["motor"] == "paper-2.2kw"
    assert document["diverged"] is False
    limits = document["limits"]
    assert set(limits) == {"flux_magnitude_ripple_percent", "flux_phase_shift_deg",
                           "flux_estimation_error_percent", "speed_error_rms_rpm_steady",
                           "speed_error_max_rpm_startup"}
    assert all(limit["met"] for limit in limits.values())
    assert (reproduced / "report.html").stat().st_size < 10e6  # a 3.5 s run's page


def test_reproduce_prints_the_table(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--no-progress", "--no-html"]) == 0
    out = capsys.readouterr().out
    assert "flux magnitude ripple" in out and "NOT MET" not in out
    assert "metrics.json" in out
    assert "report.html" not in out and not (tmp_path / "report.html").exists()


def test_simulate_scenario_file_and_errors(tmp_path, capsys):
    scenario = tmp_path / "s.toml"
    scenario.write_text("""
[scenario]
name = "quick"
motor = "motulator-2.2kw"
duration = 1.2
steady_window = 0.3
[scenario.speed_reference]
times = [0.0, 0.4, 0.8]
values = [0.0, 0.0, 600.0]
[drive]
sensorless = true
""")
    out = tmp_path / "run"
    assert main(["simulate", str(scenario), "--out", str(out), "--no-progress"]) == 0
    m = json.loads((out / "metrics.json").read_text())["metrics"]
    assert m["steady_speed_rpm"] == pytest.approx(600.0, abs=5.0)
    capsys.readouterr()
    scenario.write_text(scenario.read_text().replace("sensorless", "sensorles"))
    assert main(["simulate", str(scenario), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'sensorles'" in err and "did you mean 'sensorless'" in err
    assert main(["simulate", "no-such-scenario"]) == 2
    assert "unknown scenario" in capsys.readouterr().err


def test_simulate_lists_the_shipped_scenarios(capsys):
    assert main(["simulate", "--list"]) == 0
    out = capsys.readouterr().out
    assert "paper-startup" in out and "paper-startup.toml" in out
    assert main(["simulate"]) == 2
