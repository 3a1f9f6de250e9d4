"""A closed loop that fails its reference exits 1, says so in one line (what was observed,
then the likely causes from the run's own settings) and in metrics.json and the page."""

import json
import re

from contract_check import error_lines, run_cli

SCENARIO = """\
[scenario]
name = "wrong-model"
description = "estimator model Rs 5 x, Rr 0.2 x the real motor's, half rated load"
motor = "motulator-2.2kw"
duration = 2.0
steady_window = 0.2

[scenario.speed_reference]
times = [0.0, 0.4, 1.0]
values = [0.0, 0.0, 1400.0]

[scenario.load_torque]
times = [0.0]
values = [0.5]
unit = "rated"

[scenario.plant_scaling]   # the real motor: Rs / 5, Rr x 5 of the model's
stator_resistance = 0.2
rotor_resistance = 5.0
"""


def test_simulate_flags_a_run_that_failed_its_reference(tmp_path):
    (tmp_path / "s.toml").write_text(SCENARIO)
    status, out, err = run_cli(["simulate", str(tmp_path / "s.toml"), "--estimator", "ekf",
                                "--out", str(tmp_path / "run"), "--no-progress",
                                "--no-figures"])
    assert status == 1, err
    lines = error_lines(err)
    assert len(lines) == 1 and lines[0].startswith("error: the run failed its reference")
    report = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert report["verdict"] in ("runaway", "failed-reference", "tripped")
    assert report["failed_reference"] is True
    assert report["final_speed_error_rpm"] > 700.0
    # the drive is sound (averaged inverter, no offsets): the model is the first cause
    message = report["failure_message"]
    assert lines[0] == f"error: the run failed its reference: {message}"
    assert "the reference was +1400 rpm" in message or "reference +1400 rpm" in message
    assert "(1) the controller's and the estimator's (ekf) model of the motor differs from " \
           "the motor: R_s of the motor x 0.2 the model's" in message
    assert "R_r of the motor x 5 the model's" in message and "dead time" not in message
    page = (tmp_path / "run" / "report.html").read_text()
    assert 'id="failure"' in page and "R_s of the motor x 0.2" in page


def test_the_runaway_of_realism_blames_the_dead_time_first(tmp_path):
    """imekf simulate realism with the MRAS: the motor runs away backwards (docs/compare.md,
    protection); the uncompensated dead time is the first cause, and the model of the motor
    (the plant's own) none."""
    status, out, err = run_cli(["simulate", "realism", "--estimator", "mras", "--out",
                                str(tmp_path / "run"), "--no-progress", "--no-figures",
                                "--no-html"])
    assert status == 1, err
    message = error_lines(err)[0]
    assert "the motor ran away: the true speed passed -1500 rpm" in message
    assert re.search(r"the reference was \+1000 rpm, the true speed -1500 rpm and the "
                     r"estimate [+-]\d+ rpm; it peaked at -\d+ rpm", message)
    assert "the speed estimate first left the true speed by more than 100 rpm at t = " \
        in message
    causes = message.split("likely causes, most likely first: ")[1]
    assert causes.startswith("(1) the inverter's dead time of 2 us, not compensated: the "
                             "estimator (mras) is given the commanded voltage")
    assert "(2) the current sensors' offsets (0.02, -0.015) A" in causes
    assert "model of the motor" not in causes
    assert causes.endswith("(3) the tuning of the estimator (mras): its settings (the "
                           "scenario's [estimator] table)")


def test_a_good_run_exits_0_with_verdict_ok(tmp_path):
    (tmp_path / "s.toml").write_text(SCENARIO.split("[scenario.plant_scaling]")[0])
    status, out, err = run_cli(["simulate", str(tmp_path / "s.toml"), "--out",
                                str(tmp_path / "run"), "--no-progress", "--no-figures"])
    assert status == 0, err
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["verdict"] == "ok"
