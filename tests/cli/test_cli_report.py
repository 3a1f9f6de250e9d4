"""report.html from the run commands, `--no-html`, and `imekf report RUN_DIR`: the
rebuilt page is the one the run wrote; bad folders exit 2 naming the file. The same for
the pages of sweep and tune folders and of an identification (MOTOR.html), from small
real runs of the commands."""

import json
import shutil

import numpy as np
import pytest

from imekf.cli.main import main
from imekf.io.tables import write_table
from imekf.reports.html.document import format_value


def test_simulate_writes_the_page_and_report_rebuilds_it_identically(quick_run_folder, tmp_path,
                                                                     capsys):
    page = quick_run_folder / "report.html"
    written = page.read_bytes()
    assert b"quick: motulator-2.2kw, sensorless (ekf)" in written
    document = json.loads((quick_run_folder / "metrics.json").read_text())
    assert document["assessment"]["verdict"] in ("ok", "biased", "failed")
    copy = tmp_path / "copy"
    shutil.copytree(quick_run_folder, copy)
    (copy / "report.html").unlink()
    assert main(["report", str(copy)]) == 0
    assert "report.html" in capsys.readouterr().out
    assert (copy / "report.html").read_bytes() == written
    # a coarser page on request
    assert main(["report", str(copy), "--max-points", "2000"]) == 0
    assert b"decimated to 2,000 points" in (copy / "report.html").read_bytes()


def test_no_html_skips_the_page(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text('[scenario]\nname = "tiny"\nmotor = "motulator-2.2kw"\nduration = 0.3\n'
                        "steady_window = 0.1\n[scenario.speed_reference]\ntimes = [0.0]\n"
                        "values = [0.0]\n")
    out = tmp_path / "run"
    assert main(["simulate", str(scenario), "--out", str(out), "--no-progress",
                 "--no-html", "--no-figures"]) == 0
    assert (out / "metrics.json").exists() and not (out / "report.html").exists()


def test_reproduce_limits_reach_the_metrics_file_and_page(quick_run_folder, tmp_path):
    """A run folder from an older version (no limits, fewer columns) still gets a page."""
    from imekf.io.tables import read_table

    old = tmp_path / "old"
    old.mkdir()
    traces = read_table(quick_run_folder / "traces.csv")
    write_table(old / "traces.csv", {k: v for k, v in traces.items()
                                     if not k.startswith("p_") and k not in ("i_d", "i_q")})
    document = json.loads((quick_run_folder / "metrics.json").read_text())
    document.pop("assessment")
    document["limits"] = {"speed_error_rms_rpm_steady": {"text": "< 0.001 rpm", "lower": None,
                                                         "upper": 0.001, "met": False}}
    (old / "metrics.json").write_text(json.dumps(document))
    assert main(["report", str(old)]) == 0
    html = (old / "report.html").read_text()
    assert "NOT MET" in html and "&lt; 0.001 rpm" in html
    assert "Not drawn" in html and "sigma omega" in html


def test_report_refuses_what_is_not_a_run_folder(tmp_path, capsys):
    assert main(["report", str(tmp_path / "none")]) == 2
    assert "no such folder" in capsys.readouterr().err
    assert main(["report", str(tmp_path)]) == 2
    assert "neither metrics.json" in capsys.readouterr().err
    (tmp_path / "metrics.json").write_text("{not json")
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "metrics.json: not JSON" in err
    assert "Traceback" not in err
    (tmp_path / "metrics.json").write_text('{"metrics": {}}')
    assert main(["report", str(tmp_path)]) == 2
    assert "no traces.csv" in capsys.readouterr().err
    write_table(tmp_path / "traces.csv", {"x": np.arange(3.0)})
    assert main(["report", str(tmp_path)]) == 2
    assert "no column 't'" in capsys.readouterr().err
    assert not (tmp_path / "report.html").exists()  # nothing half-written


def test_compare_writes_traces_and_a_page_that_report_rebuilds(quick_compare_folder, tmp_path):
    page = quick_compare_folder / "report.html"
    written = page.read_bytes()
    for scenario in ("load-step", "low-speed"):
        for estimator in ("ekf", "mras"):
            assert (quick_compare_folder / "traces" / scenario / f"{estimator}.parquet").exists()
    settings = json.loads((quick_compare_folder / "settings.json").read_text())
    assert settings["estimators"] == ["ekf", "mras"]
    assert [s["scenario"] for s in settings["scenarios"]] == ["load-step", "low-speed"]
    copy = tmp_path / "cmp"
    shutil.copytree(quick_compare_folder, copy)
    (copy / "report.html").unlink()
    assert main(["report", str(copy)]) == 0
    assert (copy / "report.html").read_bytes() == written
    # without the traces (a folder from an older version) the table still comes
    shutil.rmtree(copy / "traces")
    assert main(["report", str(copy)]) == 0
    assert b"No traces of this scenario" in (copy / "report.html").read_bytes()


def test_estimate_plot_writes_a_page_beside_the_figure(tmp_path, loaded_motor, capsys):
    from sim_data import loaded_steady_state_log

    voltage, current, truth = loaded_steady_state_log(loaded_motor, loaded_motor.rated_torque,
                                                      duration=0.2)
    n = len(current)
    log = tmp_path / "log.csv"
    write_table(log, {"t": np.arange(n) * 1e-4, "u_alpha": voltage[:, 0],
                      "u_beta": voltage[:, 1], "i_alpha": current[:, 0],
                      "i_beta": current[:, 1],
                      "speed_rpm": loaded_motor.rpm_from_electrical(truth[:, 4])})
    args = ["estimate", str(log), "--motor", "motulator-2.2kw", "--out",
            str(tmp_path / "est.csv"), "--plot", str(tmp_path / "est.png"), "--no-progress"]
    assert main(args) == 0
    html = (tmp_path / "est.html").read_text()
    assert "estimated - measured" in html and "innovation" in html and "motulator" in html
    assert "page:" in capsys.readouterr().out
    (tmp_path / "est.html").unlink()
    assert main(args + ["--no-html"]) == 0
    assert not (tmp_path / "est.html").exists()


@pytest.mark.parametrize("command", ["reproduce", "simulate", "estimate", "compare"])
def test_every_run_command_has_no_html(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    assert "--no-html" in capsys.readouterr().out


# ------------------------------------------- sweep, tune, identify: the command's page

SWEEP_BASE = """\
[scenario]
name = "b"
motor = "motulator-2.2kw"
duration = 0.05
steady_window = 0.01
speed_reference = 100.0
"""
SWEEP_STUDY = """\
[study]
name = "t"
description = "a tiny study"
scenario = "base.toml"
metrics = ["speed_error_rms_rpm_steady", "flux_angle_error_deg"]
failure_speed_error_rpm = 500.0

[axes]
"estimator.Rr" = [-10.0, 10.0]
"estimator.Lm" = [-5.0, 0.0, 5.0]
"""


def _rebuilt_identically(page, argv: list[str]) -> None:
    """``imekf report`` writes the page the command wrote, byte for byte."""
    written = page.read_bytes()
    page.unlink()
    assert main(argv) == 0
    assert page.read_bytes() == written


def test_sweep_writes_its_page_and_report_rebuilds_it(tmp_path, capsys):
    (tmp_path / "base.toml").write_text(SWEEP_BASE)
    (tmp_path / "s.toml").write_text(SWEEP_STUDY)
    out = tmp_path / "run"
    assert main(["sweep", str(tmp_path / "s.toml"), "--out", str(out), "--no-progress",
                 "--limit", "5"]) == 0
    assert f"page:    {out / 'report.html'}" in capsys.readouterr().out
    page = (out / "report.html").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert "<title>imekf sweep: t</title>" in page
    assert "<b>5 of 6 runs finished</b>" in page
    for metric, entry in summary["metrics"].items():
        assert (f"<td>{metric}</td><td class=\"num\">{entry['runs']}</td><td class=\"num\">"
                f"{format_value(entry['median'])}</td>") in page
    assert "white: 1 cell not run" in page  # the sixth run, cut by --limit
    _rebuilt_identically(out / "report.html", ["report", str(out)])


def test_tune_writes_its_page_and_report_rebuilds_it(tmp_path, capsys):
    t = np.arange(1200) * 1e-4
    w = 2 * np.pi * 48.0
    write_table(tmp_path / "log.csv", {
        "t": t, "u_alpha": 300 * np.cos(w * t), "u_beta": 300 * np.sin(w * t),
        "i_alpha": 4 * np.cos(w * t - 0.5), "i_beta": 4 * np.sin(w * t - 0.5),
        "speed_rpm": np.full(t.size, 1400.0)})
    out = tmp_path / "tuned"
    assert main(["tune", "--log", str(tmp_path / "log.csv"), "--motor", "motulator-2.2kw",
                 "--out", str(out), "--budget", "8", "--population", "4",
                 "--no-progress"]) == 0
    assert f"page: {out / 'report.html'}" in capsys.readouterr().out
    page = (out / "report.html").read_text()
    summary = json.loads((out / "summary.json").read_text())
    for name, entry in summary["tuned"].items():
        assert (f"<td>{name}</td><td>{entry['unit']}</td><td class=\"num\">"
                f"{format_value(entry['base'])}</td><td class=\"num\">"
                f"{format_value(entry['value'])}</td>") in page
    assert summary["tuned"]["q_speed"]["base"] == 2500.0  # the defaults, per second
    assert page.count("<tr><td>tuned</td><td>validation</td>") == 1
    _rebuilt_identically(out / "report.html", ["report", str(out)])


def test_identify_writes_its_page_and_report_rebuilds_it(tmp_path, capsys):
    from imekf.identify import runs
    from imekf.motor.motor_file import load_motor

    log = runs.standstill_test_log(load_motor("motulator-2.2kw"), duration=0.5,
                                   dwells=(0.002, 0.13))
    runs.write_log(log, tmp_path / "sa.csv")
    out = tmp_path / "m.toml"
    assert main(["identify", str(tmp_path / "sa.csv"), "--test", "single-axis", "--out",
                 str(out), "--pole-pairs", "2", "--inertia", "0.015", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert f"page: {tmp_path / 'm.html'}" in printed
    fits = json.loads((tmp_path / "m-fits.json").read_text())
    page = (tmp_path / "m.html").read_text()
    assert fits["motor_file"] == "m.toml" and [t["kind"] for t in fits["tests"]] == \
        ["single-axis"]
    l_m = fits["identified"]["magnetizing_inductance"]
    assert f"<td>L_M</td><td class=\"num\">{format_value(l_m['value'] * 1e3)}</td>" in page
    assert f"Residual RMS {fits['tests'][0]['residual_rms_a']:.4g} A." in page
    _rebuilt_identically(tmp_path / "m.html", ["report", str(out)])


@pytest.mark.parametrize("command", ["sweep", "identify"])
def test_no_html_skips_their_page(tmp_path, command):
    if command == "sweep":
        (tmp_path / "base.toml").write_text(SWEEP_BASE)
        (tmp_path / "s.toml").write_text(SWEEP_STUDY)
        argv = ["sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "run"),
                "--limit", "1", "--no-progress", "--no-figures", "--no-html"]
        page = tmp_path / "run" / "report.html"
    else:
        from imekf.identify import runs
        from imekf.motor.motor_file import load_motor

        log = runs.standstill_test_log(load_motor("motulator-2.2kw"), duration=0.5,
                                       dwells=(0.002, 0.13))
        runs.write_log(log, tmp_path / "sa.csv")
        argv = ["identify", str(tmp_path / "sa.csv"), "--test", "single-axis", "--out",
                str(tmp_path / "m.toml"), "--pole-pairs", "2", "--inertia", "0.015",
                "--no-progress", "--no-html", "--no-plots"]
        page = tmp_path / "m.html"
    assert main(argv) == 0
    assert not page.exists()
    assert main(["report", str(page.parent if command == "sweep" else tmp_path / "m.toml")]) \
        == 0
    assert page.stat().st_size > 1e6  # and imekf report builds it later
