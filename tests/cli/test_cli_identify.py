"""`imekf identify`: logs in, a motor file out that motor, estimate and simulate accept;
bad input exits 2 with one line and writes nothing."""

import numpy as np
import pytest
from identify_data import designed_logs

from imekf.cli import identify_command
from imekf.cli.main import main
from imekf.identify import checks, circuit, runs, session
from imekf.io.tables import read_table, write_table
from imekf.motor.motor_file import load_motor


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    motor, dc, sa, nl = designed_logs("motulator-2.2kw")
    paths = {}
    for kind, log in (("dc", dc), ("sa", sa), ("nl", nl)):
        paths[kind] = str(runs.write_log(log, folder / f"{kind}.csv"))
    paths["run"] = str(runs.write_log(runs.no_load_log(motor, duration=1.5, with_speed=True),
                                      folder / "run.csv"))
    return paths


def test_constants_match_the_library():
    assert identify_command.KINDS == checks.KINDS
    assert identify_command.LEAKAGE_SPLITS == circuit.LEAKAGE_SPLITS
    assert identify_command.DEFAULT_LEAKAGE_SPLIT == circuit.DEFAULT_LEAKAGE_SPLIT
    assert identify_command.MAX_POLE_PAIRS == session.MAX_POLE_PAIRS


def test_identify_motor_estimate_simulate(tmp_path, logs, capsys):
    out = tmp_path / "mine.toml"
    code = main(["identify", logs["dc"], logs["sa"], logs["nl"], "--out", str(out),
                 "--pole-pairs", "2", "--inertia", "0.015", "--split", "inverse-gamma",
                 "--no-progress"])
    assert code == 0
    text = capsys.readouterr().out
    assert "residual RMS" in text and "+-" in text and "leakage split inverse-gamma" in text
    assert "four inverse-Gamma parameters" in text
    for kind in ("dc", "single-axis", "no-load"):  # one figure per fit, each a PNG
        assert (tmp_path / f"mine-{kind}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the motor file holds the plant's values (its preset is given in the inverse-Gamma
    # split, so the T circuit comes back as it was): R_s within 1 %, the rest within 3 %
    plant = designed_logs("motulator-2.2kw")[0]
    written = load_motor(out)
    assert written.stator_resistance == pytest.approx(plant.stator_resistance, rel=0.01)
    for key in ("rotor_resistance", "stator_inductance", "rotor_inductance",
                "magnetizing_inductance", "transient_inductance"):
        assert getattr(written, key) == pytest.approx(getattr(plant, key), rel=0.03), key
    assert written.rotor_inductance == written.magnetizing_inductance  # L_lr = 0
    assert (written.pole_pairs, written.inertia, written.friction) == (2, 0.015, 0.0)
    assert main(["motor", str(out)]) == 0
    assert "nameplate check skipped" in capsys.readouterr().out
    est = tmp_path / "est.csv"
    assert main(["estimate", logs["run"], "--motor", str(out), "--out", str(est),
                 "--no-progress"]) == 0
    estimate = read_table(est)
    assert np.all(np.isfinite(estimate["speed_rpm_hat"]))
    # simulate: without a nameplate the drive names the settings it needs ...
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'[scenario]\nmotor = "{out}"\nduration = 0.6\n'
                        "[scenario.speed_reference]\ntimes = [0.4, 0.6]\nvalues = [0, 300]\n")
    capsys.readouterr()
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "sim"),
                 "--no-progress", "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "give drive.inverter.dc_link_voltage" in err
    assert "drive.controller.field_weakening_gain (its default needs the rated frequency" in err
    # ... and runs when they are given
    scenario.write_text(scenario.read_text() + "[drive.inverter]\ndc_link_voltage = 566.0\n"
                        "[drive.sensing]\nadc_full_scale = 17.7\n"
                        "[drive.limits]\ntorque_limit = 29.0\ncurrent_limit = 10.6\n"
                        "[drive.controller]\nflux_reference = 0.9\n"
                        "field_weakening_gain = 30.0\n")
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "sim"),
                 "--no-progress", "--no-figures"]) == 0


def test_rated_copies_the_nameplate(tmp_path, logs, capsys):
    out = tmp_path / "run.toml"
    assert main(["identify", logs["dc"], logs["sa"], logs["nl"], "--out", str(out),
                 "--rated", "motulator-2.2kw", "--no-progress", "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "pole pairs 2 copied from motulator-2.2kw" in text
    assert "inertia 0.015 kg m^2 copied from motulator-2.2kw" in text
    assert "[motor.rated]" in out.read_text()
    assert main(["motor", str(out)]) == 0
    assert "nameplate check skipped" not in capsys.readouterr().out
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'[scenario]\nmotor = "{out}"\nduration = 0.5\n'
                        "[scenario.speed_reference]\ntimes = [0.4, 0.5]\nvalues = [0, 200]\n")
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "sim"),
                 "--no-progress", "--no-figures"]) == 0


def test_kinds_given_with_test(tmp_path, logs, capsys):
    out = tmp_path / "m.toml"
    assert main(["identify", logs["sa"], "--test", "single-axis", "--out", str(out),
                 "--pole-pairs", "2", "--inertia", "0.015", "--no-plots",
                 "--no-progress"]) == 0
    assert "R_s and the voltage error fitted here (no DC test)" in capsys.readouterr().out


def _bad_log(tmp_path, name, columns):
    path = tmp_path / name
    write_table(path, columns)
    return str(path)


@pytest.mark.parametrize("case", ["missing-column", "no-excitation", "dead-phase", "out-is-log",
                                  "no-inertia", "no-pole-pairs", "too-short",
                                  "no-out-folder"])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, logs, capsys, case):
    columns = read_table(logs["nl"])
    out = tmp_path / "m.toml"
    args = ["--pole-pairs", "2", "--inertia", "0.015", "--no-progress"]
    if case == "missing-column":
        del columns["i_beta"]
        argv = [_bad_log(tmp_path, "log.csv", columns), "--out", str(out), *args]
        words = "missing column 'i_beta'"
    elif case == "no-excitation":
        columns["i_alpha"] = np.zeros_like(columns["i_alpha"])
        columns["i_beta"] = np.zeros_like(columns["i_beta"])
        argv = [_bad_log(tmp_path, "quiet.csv", columns), "--out", str(out), *args]
        words = "no excitation"
    elif case == "dead-phase":
        columns["i_beta"] = columns["i_alpha"] / np.sqrt(3.0)  # phase b open
        argv = [_bad_log(tmp_path, "open.csv", columns), "--out", str(out), *args]
        words = "no current in phase b"
    elif case == "out-is-log":
        out = tmp_path / "log.toml"
        out.write_text("not a log")
        argv = [str(out), "--out", str(out), *args]
        words = "is an input of this run"
    elif case == "no-out-folder":
        argv = [logs["dc"], "--out", str(tmp_path / "none" / "m.toml"), *args]
        words = "does not exist"
    elif case == "no-inertia":
        argv = [logs["dc"], logs["sa"], "--out", str(out), "--pole-pairs", "2"]
        words = "give --inertia"
    elif case == "no-pole-pairs":
        argv = [logs["dc"], logs["sa"], "--out", str(out), "--inertia", "0.015"]
        words = "give --pole-pairs"
    else:
        short = runs.dc_test_log(load_motor("paper-2.2kw"), hold=0.5)  # tau_r 1.43 s
        argv = [str(runs.write_log(short, tmp_path / "short.csv")), "--test", "dc", "--out",
                str(out), *args]
        words = "too short"
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["identify", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and words in err and "Traceback" not in err
    assert err.count("\n") == 1
    after = sorted(p.name for p in tmp_path.iterdir())
    assert after == before
