"""`imekf estimate`: a log from the project's plant goes in, estimates come out;
bad input exits 2 with one line naming the problem and leaves no partial output."""

import numpy as np
import pytest
from sim_data import loaded_steady_state_log

from imekf.cli.main import main
from imekf.io.tables import read_table, write_table


@pytest.fixture(scope="module")
def log_columns(loaded_motor):
    voltage, current, truth = loaded_steady_state_log(
        loaded_motor, loaded_motor.rated_torque, duration=0.5
    )
    n = len(current)
    return {
        "t": np.arange(n) * 1e-4,
        "u_alpha": voltage[:, 0],
        "u_beta": voltage[:, 1],
        "i_alpha": current[:, 0],
        "i_beta": current[:, 1],
        "speed_rpm": loaded_motor.rpm_from_electrical(truth[:, 4]),
    }


@pytest.fixture()
def log_csv(tmp_path, log_columns):
    path = tmp_path / "log.csv"
    write_table(path, log_columns)
    return path


def test_estimate_writes_one_row_per_input_row(tmp_path, log_csv, log_columns, capsys):
    out = tmp_path / "est.csv"
    fig = tmp_path / "est.png"
    code = main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--plot", str(fig), "--no-progress"])
    assert code == 0
    table = read_table(out)
    assert list(table) == ["t", "i_alpha_hat", "i_beta_hat", "psi_alpha_hat", "psi_beta_hat",
                           "psi_magnitude_hat", "psi_angle_hat", "omega_hat", "speed_rpm_hat",
                           "nis", "log_likelihood"]
    assert len(table["t"]) == len(log_columns["t"])
    np.testing.assert_allclose(table["t"], log_columns["t"])
    tail = slice(len(table["t"]) // 2, None)
    np.testing.assert_allclose(table["speed_rpm_hat"][tail], log_columns["speed_rpm"][tail],
                               atol=7.2)  # 0.5 % of rated speed
    text = capsys.readouterr().out
    assert "RMS" in text and "first 10 % skipped" in text
    assert "mean NIS" in text
    np.testing.assert_array_less(0.0, table["nis"])
    assert fig.read_bytes()[:4] == b"\x89PNG"


def test_estimate_from_phase_columns_equals_alpha_beta(tmp_path, log_columns, capsys):
    s3 = np.sqrt(3.0)
    phases = {"t": log_columns["t"]}
    for kind in ("u", "i"):
        alpha, beta = log_columns[f"{kind}_alpha"], log_columns[f"{kind}_beta"]
        phases[f"{kind}_a"] = alpha
        phases[f"{kind}_b"] = -0.5 * alpha + s3 / 2 * beta
        phases[f"{kind}_c"] = -0.5 * alpha - s3 / 2 * beta
    write_table(tmp_path / "phases.csv", phases)
    write_table(tmp_path / "ab.csv", {k: log_columns[k] for k in
                                      ("t", "u_alpha", "u_beta", "i_alpha", "i_beta")})
    for name in ("phases", "ab"):
        assert main(["estimate", str(tmp_path / f"{name}.csv"), "--motor", "motulator-2.2kw",
                     "--out", str(tmp_path / f"{name}-est.csv"), "--no-progress",
                     "--digits", "17"]) == 0
    a = read_table(tmp_path / "phases-est.csv")["speed_rpm_hat"]
    b = read_table(tmp_path / "ab-est.csv")["speed_rpm_hat"]
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-6)


def test_config_file_and_euler(tmp_path, log_csv, capsys):
    cfg = tmp_path / "ekf.toml"
    cfg.write_text('[ekf]\ndiscretization = "euler"\nprocess_noise_speed_density = 100.0\n')
    out = tmp_path / "est.csv"
    assert main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--config", str(cfg), "--no-progress"]) == 0
    assert "model 'euler'" in capsys.readouterr().out


def _edit_csv(path, row, column, value):
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row].split(",")
    cells[header.index(column)] = value
    lines[row] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    "mutate, words",
    [
        (lambda p: p.write_text(p.read_text().replace("i_alpha", "i_alfa", 1)),
         ["i_alpha", "i_alfa"]),
        (lambda p: _edit_csv(p, 17, "u_beta", "abc"), ["u_beta", "abc"]),
        (lambda p: _edit_csv(p, 40, "i_beta", "nan"), ["i_beta", "NaN"]),
        (lambda p: _edit_csv(p, 40, "i_beta", "inf"), ["i_beta"]),
        (lambda p: _edit_csv(p, 30, "t", "0.0001"), ["t", "increasing"]),
        (lambda p: _edit_csv(p, 30, "t", "0.00295"), ["t", "uniform"]),
        (lambda p: p.write_text("\n".join(p.read_text().splitlines()[:4]) + "\n"), ["rows"]),
    ],
)
def test_bad_input_exits_2_and_keeps_old_output(tmp_path, log_csv, capsys, mutate, words):
    out = tmp_path / "est.csv"
    out.write_text("old results\n")
    mutate(log_csv)
    code = main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1, err
    for word in words:
        assert word.lower() in err.lower(), err
    assert out.read_text() == "old results\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["est.csv", "log.csv"]


def test_unknown_motor_and_bad_config_key(tmp_path, log_csv, capsys):
    out = tmp_path / "est.csv"
    assert main(["estimate", str(log_csv), "--motor", "nope", "--out", str(out)]) == 2
    assert "unknown motor 'nope'" in capsys.readouterr().err
    cfg = tmp_path / "ekf.toml"
    cfg.write_text("[ekf]\nprocess_noise_sped = 0.01\n")
    assert main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'process_noise_sped'" in err and "process_noise_speed_density" in err
    assert not out.exists()


def test_sample_period_mismatch(tmp_path, log_csv, capsys):
    out = tmp_path / "est.csv"
    assert main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--sample-period", "5e-5"]) == 2
    assert "sample" in capsys.readouterr().err.lower()


def test_voltage_timing_applied_until(tmp_path, log_columns, capsys):
    """A log whose voltage column is the one applied up to t_k gives the same estimates."""
    shifted = dict(log_columns)
    for key in ("u_alpha", "u_beta"):
        shifted[key] = np.concatenate([[0.0], log_columns[key][:-1]])
    write_table(tmp_path / "until.csv", shifted)
    write_table(tmp_path / "from.csv", log_columns)
    for name, timing in (("until", "applied-until"), ("from", "applied-from")):
        assert main(["estimate", str(tmp_path / f"{name}.csv"), "--motor", "motulator-2.2kw",
                     "--out", str(tmp_path / f"{name}-est.csv"), "--voltage-timing", timing,
                     "--no-progress", "--digits", "17"]) == 0
    a = read_table(tmp_path / "until-est.csv")
    b = read_table(tmp_path / "from-est.csv")
    assert len(a["t"]) == len(b["t"])  # one row per input row
    np.testing.assert_allclose(a["speed_rpm_hat"], b["speed_rpm_hat"], rtol=1e-12)


def test_estimate_runs_another_registered_estimator(tmp_path, log_csv, capsys):
    out = tmp_path / "est.csv"
    assert main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--estimator", "ekf-load", "--no-progress"]) == 0
    table = read_table(out)
    assert list(table)[-1] == "load_torque_nm_hat" and "load_torque_hat" not in table
    out_text = capsys.readouterr().out
    assert "estimator ekf-load" in out_text
    tail = table["load_torque_nm_hat"][500:]  # the last 90 % of the 5,000 rows
    assert (f"estimated T_L: mean {np.mean(tail):.4g} N m over the last 90 %, final "
            f"{table['load_torque_nm_hat'][-1]:.4g} N m") in out_text


@pytest.mark.parametrize("name", ["ekf-rr", "current-model", "nope"])
def test_estimate_refuses_an_estimator_a_log_cannot_run(tmp_path, log_csv, capsys, name):
    out = tmp_path / "est.csv"
    assert main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--estimator", name]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "mras" in err and err.count("\n") == 1
    assert not out.exists()


def test_a_config_sample_period_that_contradicts_the_log_is_refused(tmp_path, log_csv, capsys):
    config = tmp_path / "ekf.toml"
    config.write_text("[ekf]\nsample_period = 2e-4\n")
    out = tmp_path / "est.csv"
    assert main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert "sample_period" in err and "log" in err
    assert not out.exists()


@pytest.mark.parametrize("given, refused", [("2e-4", True), ("1.00000001e-4", False)])
def test_a_config_and_a_flag_agree_on_the_sample_period_to_1_ppm(tmp_path, log_csv, capsys,
                                                                  given, refused):
    """--sample-period against the config's [ekf] sample_period: one reconciliation,
    the 1 ppm of EkfConfig (0.1 ppm apart is the same period), the file named."""
    config = tmp_path / "ekf.toml"
    config.write_text("[ekf]\nsample_period = 1e-4\n")
    out = tmp_path / "est.csv"
    code = main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--config", str(config), "--sample-period", given, "--no-progress"])
    err = capsys.readouterr().err
    if refused:
        assert code == 2 and err.count("\n") == 1 and not out.exists()
        assert err.startswith(f"error: {config} [ekf]: ekf.sample_period = 0.0001 s "
                              "contradicts the sample period of --sample-period (0.0002 s)")
    else:
        assert code == 0 and out.exists()


def test_digits_round_each_estimate_to_its_resolution(tmp_path, log_csv):
    """The default CSV holds every estimate to 8 significant digits of its column's peak
    (against the exact float64 of --digits 17), the time column exactly, in less text."""
    runs = (("exact", ["--digits", "17"]), ("default", []), ("four", ["--digits", "4"]))
    for name, extra in runs:
        assert main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out",
                     str(tmp_path / f"{name}.csv"), "--no-progress", *extra]) == 0
    exact = read_table(tmp_path / "exact.csv")
    for name, digits in (("default", 8), ("four", 4)):
        table = read_table(tmp_path / f"{name}.csv")
        assert list(table) == list(exact)
        np.testing.assert_array_equal(table["t"], exact["t"])
        for column, values in exact.items():
            peak = np.max(np.abs(values))
            resolution = 10.0 ** (np.floor(np.log10(peak)) - digits + 1)
            error = np.max(np.abs(table[column] - values))
            assert error <= 0.5 * resolution * (1 + 1e-9), (column, error, resolution)
            if column != "t" and digits == 4:
                assert error > 0.0  # it did round
        assert (tmp_path / f"{name}.csv").stat().st_size < (tmp_path / "exact.csv").stat().st_size


def test_digits_out_of_range_is_refused(tmp_path, log_csv, capsys):
    out = tmp_path / "est.csv"
    with pytest.raises(SystemExit) as stop:
        main(["estimate", str(log_csv), "--motor", "motulator-2.2kw", "--out", str(out),
              "--digits", "18"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "--digits" in err and err.count("\n") == 1
    assert not out.exists()
