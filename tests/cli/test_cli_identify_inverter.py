"""`imekf identify` with a DC test at several levels writes the inverter's voltage error
as the drive's compensation settings (MOTOR-inverter.toml), right against the plant's
inverter; with today's two levels it writes none."""

import json
import math
import tomllib

import pytest
from identify_data import designed_logs, timing

from imekf.cli.main import main
from imekf.identify import runs
from imekf.inverter.config import InverterConfig

REAL = {"dead_time": 2e-6, "sign_current": 0.21, "threshold_voltage": 1.0,
        "on_resistance": 0.1}
"""The plant's inverter: smooth-sign dead time, threshold voltage, on-state resistance."""


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    motor, dc, sa, nl = designed_logs("motulator-2.2kw")
    hold, duration, longest = timing(motor)
    made = {
        "staircase": runs.dc_test_log(motor, levels=runs.DC_CURVE_LEVELS, hold=hold, **REAL),
        "sa": runs.standstill_test_log(motor, duration=duration, dwells=(0.002, longest),
                                       **REAL),
        "nl": nl, "dc": dc, "sa_hard": sa,
    }
    return motor, {k: str(runs.write_log(v, folder / f"{k}.csv")) for k, v in made.items()}


def _identify(capsys, out, *logs) -> str:
    """``imekf identify LOGS --out OUT`` of the 2.2 kW motor's nameplate gaps; what it
    printed."""
    assert main(["identify", *logs, "--out", str(out), "--pole-pairs", "2", "--inertia",
                 "0.015", "--no-progress", "--no-plots", "--no-html"]) == 0
    return capsys.readouterr().out


def test_identify_writes_the_inverters_compensation_settings(tmp_path, logs, capsys):
    motor, paths = logs
    out = tmp_path / "mine.toml"
    printed = _identify(capsys, out, paths["staircase"], paths["sa"], paths["nl"])
    inverter = tmp_path / "mine-inverter.toml"
    assert f"inverter: {inverter}" in printed
    assert "u_0 per inverter leg" in printed and "i_c of its soft sign" in printed
    table = tomllib.loads(inverter.read_text())["drive"]["inverter"]
    config = InverterConfig(model="switched", dead_time_compensation=True, **table)
    # the plant's u_0 = u_dc T_d / T + u_th, its i_c; R_s of the motor file with r_on in it
    u_dc = math.sqrt(2.0) * motor.rated.voltage
    assert config.compensation_threshold_voltage == pytest.approx(u_dc * 0.02 + 1.0, rel=0.005)
    assert config.compensation_sign_current == pytest.approx(0.21, rel=0.03)
    assert config.compensation_dead_time == 0.0 and config.compensation_sign == "smooth"
    assert tomllib.loads(out.read_text())["motor"]["stator_resistance"] == pytest.approx(
        motor.stator_resistance + 0.1, rel=0.005)
    fits = json.loads((tmp_path / "mine-fits.json").read_text())
    dc = next(t for t in fits["tests"] if t["kind"] == "dc")
    points = dc["inverter_curve"]["points"]
    assert len(points) == len(runs.DC_CURVE_LEVELS)
    assert points[-1]["error_v"] > points[0]["error_v"] > 0  # the soft sign at low current
    assert fits["identified"]["inverter_voltage_error"]["origin"] == "dc"


def test_two_levels_write_no_inverter_file(tmp_path, logs, capsys):
    _, paths = logs
    out = tmp_path / "mine.toml"
    printed = _identify(capsys, out, paths["dc"], paths["sa_hard"], paths["nl"])
    assert "inverter:" not in printed and "u_0 per inverter leg" not in printed
    assert not (tmp_path / "mine-inverter.toml").exists()


def test_a_later_run_without_a_curve_removes_the_earlier_inverter_file(tmp_path, logs,
                                                                       capsys):
    _, paths = logs
    out, inverter = tmp_path / "mine.toml", tmp_path / "mine-inverter.toml"
    common = ["--out", str(out), "--pole-pairs", "2", "--inertia", "0.015", "--no-progress",
              "--no-plots", "--no-html"]
    assert main(["identify", paths["staircase"], paths["sa"], paths["nl"], *common]) == 0
    assert inverter.exists()
    assert main(["identify", paths["dc"], paths["sa_hard"], paths["nl"], *common]) == 0
    assert f"inverter: {inverter} removed" in capsys.readouterr().out
    assert not inverter.exists()
    inverter.write_text("# my own notes\n")  # a file of the user's: left as it is
    assert main(["identify", paths["dc"], paths["sa_hard"], paths["nl"], *common]) == 0
    assert inverter.read_text() == "# my own notes\n"
