"""report.html from the run commands, `--no-html`, and `imekf report RUN_DIR`: the
rebuilt page is the one the run wrote; bad folders exit 2 naming the file."""

import json
import shutil

import numpy as np
import pytest

from imekf.cli.main import main
from imekf.io.tables import write_table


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
                 "--no-html"]) == 0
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
