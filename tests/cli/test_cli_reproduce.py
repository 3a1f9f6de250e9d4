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


# The figures of `imekf reproduce`, at the middle of their spread over noise seeds, and
# how far a run may stray from them (the figures README.md and docs/drive.md print are
# checked against the run, within these bands, by tests/docs/test_docs.py). The run is
# one realisation of noise and 12-bit quantisation in a closed loop: the same build
# gives the same numbers, but a change of the last bits anywhere (another CPU's or
# compiler's fused multiply-adds) moves the trajectory by an LSB at some sample, from
# where the quantisation errors are a new realisation. How much that moves each figure
# was measured on ten seeds of the drive's noise (`DriveConfig.seed` 0..9,
# paper-startup, Dec 16 2026): the bands are about 3 standard deviations of that spread
# (and cover its extremes).
DOCUMENTED = {
    # peak-to-peak of |psi_hat|: an extreme of the noise, the most sensitive figure
    # (seeds: 0.066 to 0.132 %, sd 0.020)
    "flux_magnitude_ripple_percent": (0.10, 0.06),
    # the fundamentals' phase over 50 periods (seeds: 89.985 to 90.010, sd 0.0068)
    "flux_phase_shift_deg": (89.995, 0.02),
    # an RMS over 1 s of 10 kHz samples (seeds: 0.2597 to 0.2708 %, sd 0.0038)
    "flux_estimation_error_percent": (0.26, 0.015),
    # an RMS over 1 s (seeds: 1.828 to 1.929 rpm, sd 0.032)
    "speed_error_rms_rpm_steady": (1.85, 0.1),
    # a maximum during the ramp (seeds: 21.36 to 23.90 rpm, sd 0.74)
    "speed_error_max_rpm_startup": (22.7, 2.5),
}


def test_reproduce_gives_the_documented_figures(reproduced):
    m = json.loads((reproduced / "metrics.json").read_text())["metrics"]
    for key, (value, band) in DOCUMENTED.items():
        assert m[key] == pytest.approx(value, abs=band), key
    # and so the paper's targets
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
    assert "inertia" in text and "cannot carry rated torque" in text
    # written from the resolved settings, not by hand: the DC link and the scenario's Q
    assert "537 V DC link" in text and "0.5 (rad/s)^2" in text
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
[drive.sensing]
sensorless = true
""")
    out = tmp_path / "run"
    assert main(["simulate", str(scenario), "--out", str(out), "--no-progress",
                 "--no-figures", "--no-html"]) == 0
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
