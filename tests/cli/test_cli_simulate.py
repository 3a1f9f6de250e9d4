"""`imekf simulate`: estimator and inverter flags, wall time and metrics windows printed."""

from imekf.cli.main import main


def test_flags_choose_estimator_and_inverter_and_the_windows_are_printed(tmp_path, capsys):
    out = tmp_path / "run"
    # (mras here would fail its reference with the switched inverter's dead time: exit 1)
    code = main(["simulate", "load-step", "--estimator", "ekf-load", "--inverter", "switched",
                 "--duration", "0.6", "--out", str(out), "--no-progress"])
    assert code == 0
    text = capsys.readouterr().out
    assert "estimator ekf-load (sensorless), switched inverter, T = 100 us" in text
    assert "simulated 0.6 s in " in text
    assert "steady 0.3 - 0.6 s (the last 0.3 s)" in text
    assert (out / "metrics.json").exists()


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
                        '[drive]\nvoltage_utilisation = 1.5\n')
    code = main(["simulate", str(scenario), "--out", str(tmp_path / "x"), "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("error: ")
    assert "bad.toml [drive]: drive.voltage_utilisation must be in (0, 1], got 1.5" in err
    assert err.count("bad.toml") == 1
