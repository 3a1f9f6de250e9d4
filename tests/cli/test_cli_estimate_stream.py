"""`imekf estimate` reads its log in batches: the estimates equal, bit for bit, those of
the whole log read at once (the path of ``--plot``), whatever the batch size; a log
with blank lines (which the line count before reading takes for rows) is counted again
and gives the same estimates; a bad value in a later batch leaves nothing written."""

import numpy as np
import pytest
from contract_check import error_lines
from sim_data import loaded_steady_state_log

from imekf.cli.main import main
from imekf.io.tables import read_table, write_table
from imekf.logs import reading as logs
from imekf.motor.motor_file import load_motor


@pytest.fixture(scope="module")
def log_columns(loaded_motor):
    voltage, current, truth = loaded_steady_state_log(
        loaded_motor, loaded_motor.rated_torque, duration=0.2
    )
    n = len(current)
    return {
        "t": np.arange(n) * 1e-4, "u_alpha": voltage[:, 0], "u_beta": voltage[:, 1],
        "i_alpha": current[:, 0], "i_beta": current[:, 1],
        "speed_rpm": loaded_motor.rpm_from_electrical(truth[:, 4]),
    }


def estimate(tmp_path, log, name, *extra):
    out = tmp_path / name
    assert main(["estimate", str(log), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--no-progress", *extra]) == 0
    return out


@pytest.mark.parametrize("estimator", ["ekf", "ekf-load", "ekf-rs-rr"])
def test_streamed_estimates_equal_the_whole_log_bit_for_bit(tmp_path, log_columns, estimator,
                                                            monkeypatch, capsys):
    log = tmp_path / "log.csv"
    write_table(log, log_columns)
    whole = estimate(tmp_path, log, "whole.csv", "--plot", str(tmp_path / "w.png"),
                     "--no-html", "--digits", "17", "--estimator", estimator)
    whole_text = capsys.readouterr().out.splitlines()[1:-2]  # the summary
    monkeypatch.setattr(logs, "BATCH_ROWS", 333)  # 2,000 rows: 7 batches, the last short
    streamed = estimate(tmp_path, log, "streamed.csv", "--digits", "17",
                        "--estimator", estimator)
    assert capsys.readouterr().out.splitlines()[1:-1] == whole_text
    assert streamed.read_bytes() == whole.read_bytes()
    columns = read_table(streamed)
    assert len(columns["t"]) == len(log_columns["t"])
    if estimator == "ekf-rs-rr":  # both resistance estimates written, starting nominal
        for name, nominal in (("stator_resistance_ohm_hat", "stator_resistance"),
                              ("rotor_resistance_ohm_hat", "rotor_resistance")):
            value = getattr(load_motor("motulator-2.2kw"), nominal)
            assert columns[name][0] == pytest.approx(value)
            assert np.all(np.isfinite(columns[name]))
        assert not np.array_equal(columns["rotor_resistance_ohm_hat"],
                                  columns["stator_resistance_ohm_hat"])


def test_blank_lines_are_counted_again(tmp_path, log_columns, monkeypatch, capsys):
    log = tmp_path / "log.csv"
    write_table(log, log_columns)
    plain = estimate(tmp_path, log, "plain.csv")
    lines = log.read_text().splitlines()
    lines.insert(700, "")
    log.write_text("\n".join(lines) + "\n\n\n")
    monkeypatch.setattr(logs, "BATCH_ROWS", 500)
    blank = estimate(tmp_path, log, "blank.csv")
    assert blank.read_bytes() != b""
    monkeypatch.setattr(logs, "BATCH_ROWS", 1 << 18)
    np.testing.assert_array_equal(read_table(blank)["speed_rpm_hat"],
                                  read_table(plain)["speed_rpm_hat"])
    assert "samples 2000," in capsys.readouterr().out


def test_a_bad_value_in_a_late_batch_writes_nothing(tmp_path, log_columns, monkeypatch, capsys):
    log = tmp_path / "log.csv"
    write_table(log, log_columns)
    lines = log.read_text().splitlines()
    fields = lines[1900].split(",")
    fields[3] = "oops"
    lines[1900] = ",".join(fields)
    log.write_text("\n".join(lines) + "\n")
    monkeypatch.setattr(logs, "BATCH_ROWS", 256)
    out = tmp_path / "est.csv"
    code = main(["estimate", str(log), "--motor", "motulator-2.2kw", "--out", str(out),
                 "--no-progress"])
    err = error_lines(capsys.readouterr().err)
    assert code == 2
    assert err == [f"error: {log}: column 'i_alpha', data row 1900 (line 1901): 'oops' is not "
                   "a number"]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]
