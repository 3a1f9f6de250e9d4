"""`imekf simulate`: estimator and inverter flags, wall time and metrics windows printed;
the metrics written are those of the traces written."""

import json

import numpy as np
import pytest

from imekf.cli.main import main
from imekf.io.tables import read_table


def test_flags_choose_estimator_and_inverter_and_the_windows_are_printed(tmp_path, capsys):
    out = tmp_path / "run"
    # (mras here would fail its reference with the switched inverter's dead time: exit 1)
    code = main(["simulate", "load-step", "--estimator", "ekf-load", "--inverter", "switched",
                 "--duration", "0.6", "--out", str(out), "--no-progress", "--no-figures",
                 "--no-html"])
    assert code == 0
    text = capsys.readouterr().out
    assert ("estimator sensorless (ekf-load): EKF + load torque state and the equation of "
            "motion; switched inverter, T = 100 us") in text
    assert "simulated 0.6 s in " in text and "(wall time, the compile not counted)" in text
    assert "steady 0.3 - 0.6 s (the last 0.3 s)" in text
    document = json.loads((out / "metrics.json").read_text())
    traces = read_table(out / "traces.csv")
    t = traces["t"]
    assert t.size == 6000 and t[0] == 0.0 and t[-1] == pytest.approx(0.5999)
    # the steady metrics, computed here from the traces' last 0.3 s (3000 rows)
    steady = slice(3000, None)
    error = traces["speed_rpm_hat"][steady] - traces["speed_rpm"][steady]
    m = document["metrics"]
    assert m["speed_error_rms_rpm_steady"] == pytest.approx(np.sqrt(np.mean(error**2)),
                                                            rel=1e-9)
    assert m["speed_error_mean_rpm_steady"] == pytest.approx(np.mean(error), rel=1e-9)
    assert m["speed_error_max_rpm_steady"] == pytest.approx(np.max(np.abs(error)), rel=1e-9)
    assert m["steady_speed_rpm"] == pytest.approx(np.mean(traces["speed_rpm"][steady]),
                                                  rel=1e-12)
    assert m["steady_flux_wb"] == pytest.approx(np.mean(traces["psi_magnitude"][steady]),
                                                rel=1e-12)
    assert m["speed_reference_rpm"] == traces["speed_reference_rpm"][-1]
    assert not document["diverged"] and document["divergence_message"] in ("", None)
    # load-step.toml steps the load at 1.5 s: --duration 0.6 ends the run before it
    assert np.all(traces["load_torque"] == 0.0)
    assert list(document["trace_columns"]) == list(traces)


def test_no_figures_writes_the_same_run_without_its_pngs(tmp_path, capsys):
    runs = {}
    for flags in ([], ["--no-figures"]):
        out = tmp_path / ("plain" if flags else "drawn")
        assert main(["simulate", "load-step", "--duration", "0.3", "--out", str(out),
                     "--no-progress", "--no-html", *flags]) == 0
        runs[out.name] = ({p.name for p in out.iterdir()}, json.loads(
            (out / "metrics.json").read_text()), (out / "traces.csv").read_bytes(),
            capsys.readouterr().out)
    drawn, plain = runs["drawn"], runs["plain"]
    assert drawn[0] - plain[0] == {"flux_steady.png", "flux_steady_with_truth.png",
                                   "speed.png", "speed_with_truth.png", "overview.png",
                                   "extra_states.png"}  # the recommended R_s and R_r
    assert plain[0] == {"traces.csv", "log.csv", "metrics.json"}
    assert drawn[1]["metrics"] == plain[1]["metrics"] and drawn[2] == plain[2]
    assert "overview.png" in drawn[3] and ".png" not in plain[3]


def test_a_wrong_estimator_is_refused_before_running(tmp_path, capsys):
    code = main(["simulate", "load-step", "--estimator", "kalman", "--out",
                 str(tmp_path / "x"), "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: drive.estimator must be one of ekf") and "'kalman'" in err
    assert not (tmp_path / "x").exists()


def test_a_bad_new_key_in_a_scenario_file_exits_2_naming_key_value_and_range(tmp_path, capsys):
    scenario = tmp_path / "bad.toml"
    scenario.write_text('[scenario]\nmotor = "motulator-2.2kw"\nduration = 1.0\n'
                        '[scenario.speed_reference]\ntimes = [0.0]\nvalues = [100.0]\n'
                        '[drive.controller]\nvoltage_utilisation = 1.5\n')
    code = main(["simulate", str(scenario), "--out", str(tmp_path / "x"), "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("error: ")
    assert ("bad.toml [drive.controller]: drive.controller.voltage_utilisation must be in "
            "(0, 1], got 1.5") in err
    assert err.count("bad.toml") == 1


def test_the_run_s_log_is_what_the_processor_saw_and_estimate_reads_it(tmp_path, capsys):
    """log.csv holds the ADC's currents and the voltage the estimator was given, so that
    `imekf estimate` reads it as it is; a traces.csv is refused, pointing to it."""
    out = tmp_path / "run"
    assert main(["simulate", "load-step", "--duration", "0.4", "--out", str(out),
                 "--no-progress", "--no-html", "--no-figures"]) == 0
    log = read_table(out / "log.csv")
    traces = read_table(out / "traces.csv")
    assert list(log) == ["t", "u_alpha", "u_beta", "i_alpha", "i_beta", "speed_rpm"]
    np.testing.assert_array_equal(log["i_alpha"], traces["i_alpha_measured"])
    np.testing.assert_array_equal(log["speed_rpm"], traces["speed_rpm"])
    assert not np.array_equal(log["i_alpha"], traces["i_alpha"])  # not the true current
    capsys.readouterr()
    assert main(["estimate", str(out / "log.csv"), "--motor", "motulator-2.2kw", "--out",
                 str(tmp_path / "e.csv"), "--no-progress"]) == 0
    assert main(["estimate", str(out / "traces.csv"), "--motor", "motulator-2.2kw", "--out",
                 str(tmp_path / "t.csv"), "--no-progress"]) == 2
    error = capsys.readouterr().err
    assert "traces.csv: a simulation's traces" in error
    assert str(out / "log.csv") in error and not (tmp_path / "t.csv").exists()


def test_the_paper_s_ekf_over_the_log_follows_the_drive_s_own():
    """The EKF run over the log with the drive's settings gives the estimates the drive
    logged (to the difference of their first row: a record's row 0 is corrected with
    its current, the loop's estimator starts from the prior, and at standstill that
    difference lasts), while the inverter's true voltage, which the drive's estimator was
    not given (the command, with 2 us of dead time), gives estimates a hundred times
    further off. The rule that scales the speed noise by the commanded acceleration is
    off: a log does not hold the acceleration commanded."""
    from imekf.estimators.ekf import run_ekf
    from imekf.reports.drive_report import drive_log
    from imekf.scenarios.scenario import run_scenario
    from imekf.scenarios.scenario_file import load_scenario

    scenario = load_scenario("load-step").shortened(0.3)
    ekf = scenario.drive.estimator.ekf.with_changes(speed_noise_follows_acceleration=False)
    scenario = scenario.with_drive(sensing={"estimator_voltage": "commanded"},
                                   inverter={"model": "switched", "dead_time": 2e-6},
                                   estimator={"ekf": ekf})
    result = run_scenario(scenario)
    log = drive_log(result)
    current = np.column_stack([log["i_alpha"], log["i_beta"]])
    config = result.config.estimator.ekf

    def off(voltage) -> float:
        replayed = run_ekf(scenario.motor, voltage, current, config)
        return float(np.max(np.abs(replayed.speed_rpm - result.estimated_speed_rpm)))

    assert off(np.column_stack([log["u_alpha"], log["u_beta"]])) < 0.02
    assert off(result.applied_voltage) > 0.2
