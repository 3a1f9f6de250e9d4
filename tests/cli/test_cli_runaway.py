"""A closed loop that fails its reference exits 1, says so in one line and in metrics.json."""

import json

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
    status, out, err = run_cli(["simulate", str(tmp_path / "s.toml"), "--out",
                                str(tmp_path / "run"), "--no-progress"])
    assert status == 1, err
    lines = error_lines(err)
    assert len(lines) == 1 and lines[0].startswith("error: the run failed its reference")
    report = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert report["verdict"] in ("runaway", "failed-reference")
    assert report["failed_reference"] is True
    assert report["final_speed_error_rpm"] > 700.0


def test_a_good_run_exits_0_with_verdict_ok(tmp_path):
    (tmp_path / "s.toml").write_text(SCENARIO.split("[scenario.plant_scaling]")[0])
    status, out, err = run_cli(["simulate", str(tmp_path / "s.toml"), "--out",
                                str(tmp_path / "run"), "--no-progress"])
    assert status == 0, err
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["verdict"] == "ok"
