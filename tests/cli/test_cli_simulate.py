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
                 "--duration", "0.6", "--out", str(out), "--no-progress"])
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
