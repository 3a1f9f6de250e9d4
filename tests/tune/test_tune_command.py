"""``imekf tune`` on the command line: the folder, Ctrl-C, bad input (exit 2, nothing written)."""

import json

import pytest
from tune_data import write_drive_log

from imekf.cli.main import main
from imekf.estimators.config_file import read_ekf_config
from imekf.tune.log_source import LogSource


def run(args, capsys):
    code = main(["tune", "--no-progress", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_tune_writes_the_folder_estimate_accepts(log_file, tmp_path, capsys):
    out = tmp_path / "tuned"
    code, text, err = run(["--log", str(log_file), "--motor", "motulator-2.2kw", "--out",
                           str(out), "--budget", "96", "--population", "16"], capsys)
    assert code == 0, err
    assert "validation" in text and "tuned" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["generations"] == 6 and summary["stop_reason"] == "budget"
    table = (out / "validation.csv").read_text().splitlines()
    assert len(table) == 5 and table[0].startswith("setting,part,")
    config = read_ekf_config(out / "ekf.toml")
    assert config.sample_period == pytest.approx(1e-4)
    # the files agree on the values: the table's tuned score is the search's best, the
    # history's last best so far, and the EKF file holds the settings the summary states
    from imekf.io.tables import read_table

    rows = read_table(out / "validation.csv")
    tuned = [k for k in range(len(rows["setting"]))
             if rows["setting"][k] == "tuned" and rows["part"][k] == "tuning"]
    assert rows["objective"][tuned[0]] == pytest.approx(summary["objective_tuned"], rel=1e-6)
    assert read_table(out / "history.csv")["best_so_far"][-1] == pytest.approx(
        summary["objective_tuned"], rel=1e-9)
    assert config.measurement_noise == pytest.approx(
        summary["tuned"]["r_current"]["value"], rel=1e-9)
    assert config.process_noise_speed_density == pytest.approx(
        summary["tuned"]["q_speed"]["value"], rel=1e-9)
    # as docs/tune.md says: densities as keys, the per-step Q (density x T) as comments
    text = (out / "ekf.toml").read_text()
    step = next(line for line in text.splitlines() if line.startswith("#   q_speed x T ="))
    assert float(step.split("=")[1].split()[0]) == pytest.approx(
        config.process_noise_speed_density * 1e-4, rel=1e-5)
    assert step.endswith("(rad/s)^2") and "process_noise_speed_density = " in text
    est = tmp_path / "est.csv"
    assert main(["estimate", str(log_file), "--motor", "motulator-2.2kw", "--config",
                 str(out / "ekf.toml"), "--out", str(est), "--no-progress"]) == 0


def test_ctrl_c_writes_the_best_so_far_with_a_note(log_file, tmp_path, capsys, monkeypatch):
    calls = []
    score = LogSource.score

    def interrupted(self, *a, **k):
        calls.append(1)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return score(self, *a, **k)

    monkeypatch.setattr(LogSource, "score", interrupted)
    out = tmp_path / "early"
    code, text, err = run(["--log", str(log_file), "--motor", "motulator-2.2kw", "--out",
                           str(out), "--population", "8"], capsys)
    assert code == 130
    assert "stopped early" in err
    assert "STOPPED EARLY" in (out / "ekf.toml").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped_early"] and summary["generations"] == 2


@pytest.mark.parametrize("extra, message", [
    (["--objective", "speed_rmse"], "invalid choice: 'speed_rmse'"),
    (["--budget", "0"], "--budget"),
    (["--budget", "8"], "less than one generation"),
    (["--scenarios", "nope"], "unknown scenario 'nope'"),
    (["--scenarios", "load-step", "--validate", "load-step"], "both tuned on and held out"),
    (["--scenarios", "load-step", "--motor", "paper-2.2kw"], "--motor is for --log"),
    (["--objective", "flux_angle_rms"], "needs the true flux angle"),
    (["--motor", "no-such-motor"], "no-such-motor"),
])
def test_bad_input_exits_2_and_writes_nothing(log_file, tmp_path, capsys, extra, message):
    out = tmp_path / "never"
    args = ["--log", str(log_file), "--motor", "motulator-2.2kw", "--out", str(out)]
    if extra[0] == "--motor":
        args = args[:2] + extra + args[4:]
    elif extra[0] == "--scenarios":
        args = ["--out", str(out), *extra]
    else:
        args = args + extra
    try:
        code = main(["tune", "--no-progress", *args])
    except SystemExit as exc:  # argparse's refusals
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.startswith("error:") and "\n" not in err[:-1]
    assert not out.exists()


def test_log_without_speed_is_refused(drive_columns, tmp_path, capsys):
    log = tmp_path / "nospeed.csv"
    write_drive_log(log, {k: v for k, v in drive_columns.items() if k != "speed_rpm"})
    out = tmp_path / "never"
    code, _, err = run(["--log", str(log), "--motor", "motulator-2.2kw", "--out", str(out)],
                       capsys)
    assert code == 2 and "nospeed.csv: no speed_rpm column" in err
    assert not out.exists()


def test_out_that_is_a_file_is_refused_before_the_log_is_read(tmp_path, capsys):
    taken = tmp_path / "file"
    taken.write_text("x")
    code, _, err = run(["--log", str(tmp_path / "missing.csv"), "--motor", "motulator-2.2kw",
                        "--out", str(taken)], capsys)
    assert code == 2 and "--out" in err
    assert taken.read_text() == "x"


def test_time_limit_stops_the_search(log_file, tmp_path, capsys):
    out = tmp_path / "timed"
    code, text, err = run(["--log", str(log_file), "--motor", "motulator-2.2kw", "--out",
                           str(out), "--budget", "100000", "--population", "8",
                           "--time-limit", "0.5"], capsys)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] in ("time-limit", "tolfun") and summary["search_wall_s"] < 2
    assert "time limit" in (out / "ekf.toml").read_text() or summary["stop_reason"] != \
        "time-limit"


def test_the_parser_names_every_objective():
    from imekf.cli.tune_command import OBJECTIVE_NAMES
    from imekf.tune.objective import OBJECTIVES

    assert list(OBJECTIVE_NAMES) == list(OBJECTIVES)
