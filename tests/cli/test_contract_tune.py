"""The contract for ``imekf tune``: every bad input refused before the search (exit 2, one
named line, nothing written, no input changed); a full disk, Ctrl-C or SIGTERM while its
files are written leaves none of them; SIGTERM in the search exits 143 with the best so far.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from contract_check import MOTOR_TOML, assert_refused, fail_at_write, run_cli, snapshot

from imekf.errors import Terminated
from imekf.reports.tune_output import OUTPUT_FILES

ROWS = 1200
PERIOD = 1e-4


def log_columns(rows: int = ROWS) -> dict[str, np.ndarray]:
    """A steady 48 Hz log at 1400 rpm: enough for the filter and the search to run."""
    t = np.arange(rows) * PERIOD
    w = 2 * np.pi * 48.0
    return {"t": t, "u_alpha": 300 * np.cos(w * t), "u_beta": 300 * np.sin(w * t),
            "i_alpha": 4 * np.cos(w * t - 0.5), "i_beta": 4 * np.sin(w * t - 0.5),
            "speed_rpm": np.full(rows, 1400.0)}


def csv_text(columns: dict[str, np.ndarray]) -> str:
    names = list(columns)
    lines = [",".join(names)]
    lines += [",".join(repr(float(columns[n][k])) for n in names)
              for k in range(len(columns[names[0]]))]
    return "\n".join(lines) + "\n"


GOOD = csv_text(log_columns())
HEADER = "t,u_alpha,u_beta,i_alpha,i_beta,speed_rpm\n"


def with_row(k: int, text: str) -> str:
    """The good log with data row ``k`` (from 1) replaced."""
    lines = GOOD.splitlines()
    lines[k] = text
    return "\n".join(lines) + "\n"


def without(column: str) -> str:
    columns = log_columns()
    columns.pop(column)
    return csv_text(columns)


@pytest.fixture()
def folder(tmp_path):
    (tmp_path / "log.csv").write_text(GOOD)
    (tmp_path / "m.toml").write_text(MOTOR_TOML)
    (tmp_path / "ekf.toml").write_text('[ekf]\ndiscretization = "zoh"\n')
    (tmp_path / "file").write_text("kept\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "holds").mkdir()
    (tmp_path / "holds" / "history.csv").mkdir()            # a folder where a file goes
    (tmp_path / "inputs").mkdir()
    (tmp_path / "inputs" / "ekf.toml").write_text('[ekf]\ndiscretization = "zoh"\n')
    (tmp_path / "outlink").symlink_to("inputs")
    return tmp_path


def tune(*extra, log="log.csv", motor="m.toml", out="tuned") -> list[str]:
    return ["tune", "--no-progress", "--log", log, "--motor", motor, "--out", out,
            "--budget", "8", "--population", "4", *extra]


FLAGS = [
    pytest.param(["--budget", "0"], ["--budget"], id="budget-zero"),
    pytest.param(["--budget", "-5"], ["--budget"], id="budget-negative"),
    pytest.param(["--budget", "ten"], ["--budget", "ten"], id="budget-text"),
    pytest.param(["--budget", "1.5"], ["--budget"], id="budget-fraction"),
    pytest.param(["--budget", "2"], ["generation"], id="budget-below-one-generation"),
    pytest.param(["--population", "0"], ["--population"], id="population-zero"),
    pytest.param(["--population", "3"], ["population"], id="population-three"),
    pytest.param(["--population", "x"], ["--population"], id="population-text"),
    pytest.param(["--time-limit", "0"], ["--time-limit"], id="time-limit-zero"),
    pytest.param(["--time-limit", "-1"], ["--time-limit"], id="time-limit-negative"),
    pytest.param(["--time-limit", "nan"], ["--time-limit"], id="time-limit-nan"),
    pytest.param(["--time-limit", "inf"], ["--time-limit"], id="time-limit-inf"),
    pytest.param(["--time-limit", "soon"], ["--time-limit"], id="time-limit-text"),
    pytest.param(["--seed", "0"], ["--seed"], id="seed-zero"),
    pytest.param(["--seed", "-3"], ["--seed"], id="seed-negative"),
    pytest.param(["--seed", "abc"], ["--seed"], id="seed-text"),
    pytest.param(["--tune-fraction", "0"], ["--tune-fraction"], id="fraction-zero"),
    pytest.param(["--tune-fraction", "1"], ["--tune-fraction"], id="fraction-one"),
    pytest.param(["--tune-fraction", "1.5"], ["--tune-fraction"], id="fraction-above-one"),
    pytest.param(["--tune-fraction", "-0.2"], ["--tune-fraction"], id="fraction-negative"),
    pytest.param(["--tune-fraction", "nan"], ["--tune-fraction"], id="fraction-nan"),
    pytest.param(["--tune-fraction", "half"], ["--tune-fraction"], id="fraction-text"),
    pytest.param(["--tune-fraction", "0.001"], ["--tune-fraction"], id="fraction-too-few-rows"),
    pytest.param(["--tune-fraction", "0.999"], ["--tune-fraction"],
                 id="fraction-too-few-held-out"),
    pytest.param(["--weights", "1"], ["--weights"], id="weights-one-number"),
    pytest.param(["--weights", "1,2,3"], ["--weights"], id="weights-three-numbers"),
    pytest.param(["--weights", "a,b"], ["--weights"], id="weights-text"),
    pytest.param(["--weights", "-1,1"], ["weights"], id="weights-negative"),
    pytest.param(["--weights", "nan,1"], ["weights"], id="weights-nan"),
    pytest.param(["--weights", "inf,1"], ["weights"], id="weights-inf"),
    pytest.param(["--weights", "0,0"], ["weights"], id="weights-both-zero"),
    pytest.param(["--objective", "speed_rmse"], ["speed_rmse"], id="objective-unknown"),
    pytest.param(["--objective", "flux_angle_rms"], ["true flux angle"],
                 id="objective-needs-truth"),
    pytest.param(["--time-unit", "min"], ["--time-unit"], id="time-unit-unknown"),
    pytest.param(["--voltage-timing", "late"], ["--voltage-timing"], id="timing-unknown"),
    pytest.param(["--workers", "0"], ["--workers"], id="workers-zero"),
    pytest.param(["--frobnicate"], ["--frobnicate"], id="unknown-option"),
    pytest.param(["--scenarios", "load-step"], ["--log or --scenarios"], id="log-and-scenarios"),
]


@pytest.mark.parametrize("extra, words", FLAGS)
def test_flags(folder, extra, words):
    assert_refused(tune(*extra), folder, words, "tune: flags")


SCENARIO_FLAGS = [
    pytest.param(["--scenarios", ""], ["no scenario names"], id="scenarios-empty"),
    pytest.param(["--scenarios", ",,"], ["no scenario names"], id="scenarios-commas"),
    pytest.param(["--scenarios", "nope"], ["nope"], id="scenario-unknown"),
    pytest.param(["--scenarios", "load-step", "--validate", "load-step"],
                 ["both tuned on and held out"], id="scenario-tuned-and-held-out"),
    pytest.param(["--scenarios", "load-step", "--motor", "m.toml"], ["--motor is for --log"],
                 id="scenarios-with-motor"),
    pytest.param(["--scenarios", "load-step", "--validate", "nope"], ["nope"],
                 id="held-out-unknown"),
    pytest.param(["--scenarios", "missing.toml"], ["missing.toml"], id="scenario-file-missing"),
    pytest.param(["--scenarios", "load-step", "--out", "file"], ["--out file"],
                 id="scenarios-out-is-a-file"),
    pytest.param(["--scenarios", "load-step", "--validate", "field-weakening", "--config",
                  "log.csv"], ["log.csv"], id="scenarios-config-not-toml"),
]


@pytest.mark.parametrize("extra, words", SCENARIO_FLAGS)
def test_scenario_flags(folder, extra, words):
    argv = ["tune", "--no-progress", "--budget", "8", "--population", "4", *extra]
    if "--out" not in extra:
        argv += ["--out", "tuned"]
    assert_refused(argv, folder, words, "tune: scenarios")


MISSING = [
    pytest.param(["tune", "--no-progress"], ["--log"], id="nothing-given"),
    pytest.param(["tune", "--log", "log.csv"], ["--motor"], id="no-motor"),
    pytest.param(["tune", "--motor", "m.toml"], ["--log"], id="no-log"),
]


@pytest.mark.parametrize("argv, words", MISSING)
def test_missing_inputs(folder, argv, words):
    assert_refused(argv, folder, words, "tune: missing")


LOGS = [
    pytest.param("", ["bad.csv"], id="empty"),
    pytest.param(HEADER, ["bad.csv"], id="header-only"),
    pytest.param(HEADER + "0,1,2,3,4,5\n", ["bad.csv"], id="one-row"),
    pytest.param(without("speed_rpm"), ["bad.csv", "speed_rpm"], id="no-speed"),
    pytest.param(without("i_beta"), ["bad.csv", "i_beta"], id="no-i-beta"),
    pytest.param(without("u_alpha"), ["bad.csv", "u_alpha"], id="no-u-alpha"),
    pytest.param(without("t"), ["bad.csv"], id="no-time"),
    pytest.param(with_row(5, "0.0004,300,0,nan,0,1400"), ["bad.csv", "i_alpha", "5"],
                 id="nan-current"),
    pytest.param(with_row(7, "0.0006,300,0,1,0,inf"), ["bad.csv", "speed_rpm", "7"],
                 id="inf-speed"),
    pytest.param(with_row(9, "0.0008,abc,0,1,0,1400"), ["bad.csv", "u_alpha"],
                 id="text-voltage"),
    pytest.param(with_row(11, "0.0010,300,0,1"), ["bad.csv"], id="short-row"),
    pytest.param(with_row(11, "0.0010,300,0,1,0,1400,7"), ["bad.csv"], id="long-row"),
    pytest.param(with_row(20, "0.5,300,0,1,0,1400"), ["bad.csv", "t"], id="time-jump"),
    pytest.param(with_row(20, "0.0005,300,0,1,0,1400"), ["bad.csv", "t"], id="time-backwards"),
    pytest.param(with_row(30, "0.0029,1e9,0,1,0,1400"), ["bad.csv", "u_alpha"],
                 id="voltage-beyond-reason"),
    pytest.param(with_row(30, "0.0029,300,0,1e9,0,1400"), ["bad.csv", "i_alpha"],
                 id="current-beyond-reason"),
    pytest.param(GOOD.replace("speed_rpm", "t", 1), ["bad.csv", "t"], id="column-twice"),
    pytest.param("\xff\xfe" + GOOD, ["bad.csv"], id="not-utf8"),
    pytest.param("x" * 5000, ["bad.csv"], id="garbage"),
]


@pytest.mark.parametrize("text, words", LOGS)
def test_logs(folder, text, words):
    (folder / "bad.csv").write_bytes(text.encode("latin-1", errors="replace")
                                     if text.startswith("\xff") else text.encode("utf-8"))
    assert_refused(tune(log="bad.csv"), folder, words, "tune: logs")


def test_log_that_is_missing(folder):
    assert_refused(tune(log="nowhere.csv"), folder, ["nowhere.csv"], "tune: logs")


def test_log_that_is_a_folder(folder):
    assert_refused(tune(log="sub"), folder, ["sub"], "tune: logs")


def test_log_of_garbage_parquet(folder):
    (folder / "bad.parquet").write_bytes(b"PAR1 not really")
    assert_refused(tune(log="bad.parquet"), folder, ["bad.parquet"], "tune: logs")


def test_log_that_is_a_spreadsheet(folder):
    (folder / "log.xlsx").write_bytes(b"PK\x03\x04" + bytes(range(256)) * 8)
    assert_refused(tune(log="log.xlsx"), folder, ["log.xlsx"], "tune: logs")


MOTORS = [
    pytest.param("stator_resistance = 3.7", "stator_resistance = -3.7", ["stator_resistance"],
                 id="negative-resistance"),
    pytest.param("rotor_resistance = 2.1", "rotor_resistance = \"2.1\"", ["rotor_resistance"],
                 id="resistance-as-text"),
    pytest.param("pole_pairs = 2", "pole_pairs = 2.5", ["pole_pairs"], id="pole-pairs-fraction"),
    pytest.param("pole_pairs = 2", "pole_pairs = true", ["pole_pairs"], id="pole-pairs-boolean"),
    pytest.param("inertia = 0.015", "", ["inertia"], id="no-inertia"),
    pytest.param("magnetizing_inductance = 0.22", "magnetizing_inductance = 0.3",
                 ["magnetizing_inductance"], id="lm-above-ls"),
    pytest.param("friction = 0.0", "friction = 0.0\nwindage = 1.0", ["windage"],
                 id="unknown-key"),
    pytest.param("[motor]", "[moter]", ["moter"], id="misspelt-table"),
    pytest.param("stator_inductance = 0.245", "stator_inductance = nan",
                 ["stator_inductance"], id="nan-inductance"),
    pytest.param("name = \"t\"", "name = \"t\"\nname = \"u\"", ["m.toml"], id="key-twice"),
]


@pytest.mark.parametrize("old, new, words", MOTORS)
def test_motor_files(folder, old, new, words):
    assert old in MOTOR_TOML
    (folder / "m.toml").write_text(MOTOR_TOML.replace(old, new, 1))
    assert_refused(tune(), folder, ["m.toml", *words], "tune: motor")


def test_motor_preset_unknown(folder):
    assert_refused(tune(motor="no-such-motor"), folder, ["no-such-motor"], "tune: motor")


EKF_FILES = [
    pytest.param("[ekf]\nprocess_noise_current = 1.0\n", ["process_noise_current"],
                 id="unknown-key"),
    pytest.param("[ekf]\nmeasurement_noise = -1.0\n", ["measurement_noise"], id="negative-r"),
    pytest.param("[ekf]\nmeasurement_noise = \"big\"\n", ["measurement_noise"], id="text-r"),
    pytest.param("[ekf]\ndiscretization = \"rk4\"\n", ["discretization"], id="unknown-model"),
    pytest.param("[ekf]\nsample_period = 2e-4\n", ["sample_period"],
                 id="period-against-the-log"),
    pytest.param("[ekf]\ninitial_covariance = [1.0, 2.0]\n", ["initial_covariance"],
                 id="covariance-too-short"),
    pytest.param("[ekf]\ninitial_state = [0, 0, 0, 0, true]\n", ["initial_state"],
                 id="state-with-boolean"),
    pytest.param("[kalman]\n", ["kalman"], id="unknown-table"),
    pytest.param("[ekf\n", ["ekf.toml"], id="not-toml"),
]


@pytest.mark.parametrize("text, words", EKF_FILES)
def test_ekf_files(folder, text, words):
    (folder / "ekf.toml").write_text(text)
    assert_refused(tune("--config", "ekf.toml"), folder, ["ekf.toml", *words], "tune: config")


def test_ekf_file_missing(folder):
    assert_refused(tune("--config", "none.toml"), folder, ["none.toml"], "tune: config")


OUTS = [
    pytest.param("file", ["--out file"], id="an-existing-file"),
    pytest.param("file/tuned", ["--out file/tuned", "file"], id="under-a-file"),
    pytest.param("log.csv", ["--out log.csv"], id="the-log"),
    pytest.param("", ["--out", "empty"], id="empty-name"),
    pytest.param("  ", ["--out", "empty"], id="blank-name"),
    pytest.param("holds", ["--out holds", "no ekf.toml", "not one this command wrote"],
                 id="a-folder-tune-did-not-write"),
    pytest.param("a" * 256, ["--out", "bytes long"], id="name-too-long"),
]


@pytest.mark.parametrize("out, words", OUTS)
def test_output_folder(folder, out, words):
    assert_refused(tune(out=out), folder, words, "tune: paths")


def test_output_folder_that_would_replace_the_config(folder):
    assert_refused(tune("--config", "inputs/ekf.toml", out="outlink"), folder,
                   ["--out outlink", "ekf.toml", "input"], "tune: paths")


# --- a full disk and signals while the files are written: all of them or none ---------

@pytest.mark.parametrize("nth", range(1, len(OUTPUT_FILES) + 1),
                         ids=[f"disk-full-at-file-{k}" for k in range(1, 6)])
def test_disk_full_leaves_no_file(folder, monkeypatch, nth):
    fail_at_write(monkeypatch, nth, OSError(28, "No space left on device"))
    line = assert_refused(tune(), folder, ["tuned", "No space left on device"],
                          "tune: disk full")
    assert any(name in line for name in OUTPUT_FILES), line


@pytest.mark.parametrize("exc, status", [(KeyboardInterrupt, 130), (Terminated, 143)],
                         ids=["ctrl-c-while-writing", "sigterm-while-writing"])
def test_signal_while_writing_leaves_no_file(folder, monkeypatch, exc, status):
    fail_at_write(monkeypatch, 3, exc())
    before = snapshot(folder)
    code, _, err = run_cli(tune(), folder)
    assert code == status, err
    assert snapshot(folder) == before
    assert "Traceback" not in err


def test_sigterm_in_the_search_writes_the_best_so_far_and_exits_143(folder, monkeypatch):
    from imekf.tune.log_source import LogSource

    score, calls = LogSource.score, []

    def terminated(self, *a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise Terminated
        return score(self, *a, **k)

    monkeypatch.setattr(LogSource, "score", terminated)
    code, _, err = run_cli(tune("--budget", "40"), folder)
    assert code == 143, err
    assert "SIGTERM" in err
    summary = json.loads((folder / "tuned" / "summary.json").read_text())
    assert summary["stop_reason"] == "terminated" and summary["stopped_early"]
    assert sorted(os.listdir(folder / "tuned")) == sorted([*OUTPUT_FILES, "report.html"])
    page = (folder / "tuned" / "report.html").read_text()
    assert "STOPPED EARLY: the search was terminated (SIGTERM)" in page


def test_a_good_run_writes_every_file(folder):
    code, _, err = run_cli(tune(), folder)
    assert code == 0, err
    assert sorted(os.listdir(folder / "tuned")) == sorted([*OUTPUT_FILES, "report.html"])


def test_no_html_writes_no_page(folder):
    code, out, err = run_cli(tune("--no-html"), folder)
    assert code == 0, err
    assert sorted(os.listdir(folder / "tuned")) == sorted(OUTPUT_FILES)
    assert "page:" not in out


def test_a_page_that_cannot_be_written_keeps_the_results(folder, monkeypatch):
    """The page comes after the five files: a full disk there is one error line that says
    they stand and how to build the page."""
    fail_at_write(monkeypatch, len(OUTPUT_FILES) + 1, OSError(28, "No space left on device"))
    code, _, err = run_cli(tune(), folder)
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert code == 2 and len(lines) == 1, err
    assert "report.html" in lines[0] and "imekf report tuned" in lines[0], lines[0]
    assert sorted(os.listdir(folder / "tuned")) == sorted(OUTPUT_FILES)



