"""`imekf motor`: output, consistency warning, exit codes."""

import subprocess
import sys
from pathlib import Path

import pytest

from imekf.cli.main import main


def test_motor_report_of_paper_motor_warns(capsys):
    assert main(["motor", "paper-2.2kw"]) == 0
    out = capsys.readouterr().out
    assert "leakage factor sigma" in out
    assert "cannot carry rated torque" in out
    assert "4.98 N m" in out


def test_motor_report_of_loaded_motor_is_clean(capsys):
    assert main(["motor", "motulator-2.2kw"]) == 0
    out = capsys.readouterr().out
    assert "agree with the nameplate" in out
    assert "WARNING" not in out


def test_motor_list_says_where_each_preset_is(capsys, tmp_path):
    assert main(["motor", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = dict(parts for parts in map(str.split, lines)
                if len(parts) == 2 and parts[1].endswith(".toml"))
    assert set(rows) == {"paper-2.2kw", "motulator-2.2kw", "motulator-2.2kw-saturated",
                         "simscape-4kw"}
    # each path is the preset's file: a copy of it loads as the same motor
    from imekf.motor.motor_file import load_motor

    for name, path in rows.items():
        copy = tmp_path / f"mine-{name}.toml"
        copy.write_bytes(Path(path).read_bytes())
        assert load_motor(copy) == load_motor(name)
    assert any("imekf identify" in line for line in lines)


def test_motor_list_says_how_to_make_ones_own_and_its_commands_work(capsys, tmp_path,
                                                                     monkeypatch):
    """The copy it prints is of an installed preset's file (as importlib.resources finds
    it), and the commands it prints run on the copy."""
    import shlex
    import shutil
    from importlib import resources

    assert main(["motor", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    commands = [shlex.split(line) for line in lines if line.startswith("  ")]
    copy = next(c for c in commands if c[0] == "cp")
    assert Path(copy[1]) == Path(str(resources.files("imekf.motor") / "presets"
                                     / "motulator-2.2kw.toml"))
    monkeypatch.chdir(tmp_path)
    shutil.copy(copy[1], copy[2])
    motor = next(c for c in commands if c[:2] == ["imekf", "motor"])
    assert main(motor[1:]) == 0
    assert "motor motulator-2.2kw" in capsys.readouterr().out
    assert any(c[:2] == ["imekf", "estimate"] and "my-motor.toml" in c for c in commands)


def test_torque_speed_plot(tmp_path, capsys):
    fig = tmp_path / "ts.png"
    assert main(["motor", "motulator-2.2kw", "--plot", str(fig)]) == 0
    assert fig.read_bytes()[:4] == b"\x89PNG"


def test_unknown_preset_exits_2(capsys):
    assert main(["motor", "paper-2.2kv"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unknown motor 'paper-2.2kv'")
    assert "did you mean 'paper-2.2kw'" in err


GOOD_TOML = """
[motor]
name = "t"
stator_resistance = 3.7
rotor_resistance = 2.1
stator_inductance = 0.245
rotor_inductance = 0.224
magnetizing_inductance = 0.224
pole_pairs = 2
inertia = 0.015
friction = 0.0
[motor.rated]
power = 2200
voltage = 400
current = 5.0
speed = 1438
frequency = 50
"""


@pytest.mark.parametrize(
    "text, words",
    [
        ("[motor\nname=1", "not valid TOML"),
        (GOOD_TOML.replace("inertia = 0.015", "inertia = -0.015"),
         "motor.inertia must be positive"),
        (GOOD_TOML.replace("friction = 0.0\n", ""), "missing key 'friction'"),
        (GOOD_TOML.replace("pole_pairs", "pole_pair"), "unknown key 'pole_pair'"),
        (GOOD_TOML.replace("speed = 1438", "sped = 1438"), "[motor.rated]: unknown key 'sped'"),
        (GOOD_TOML.replace("[motor.rated]", "[other]"), "unknown key 'other'"),
        (GOOD_TOML.replace("frequency = 50\n", ""), "missing key 'frequency'"),
        (GOOD_TOML.replace("magnetizing_inductance = 0.224", "magnetizing_inductance = 0.3"),
         "magnetizing_inductance must be below stator_inductance"),
    ],
)
def test_bad_motor_file_exits_2(tmp_path, capsys, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["motor", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ")
    assert str(path) in err
    assert words in err


def test_good_motor_file(tmp_path, capsys):
    path = tmp_path / "good.toml"
    path.write_text(GOOD_TOML)
    assert main(["motor", str(path)]) == 0


def test_motor_file_without_nameplate_is_valid_and_check_is_skipped(tmp_path, capsys):
    path = tmp_path / "plain.toml"
    path.write_text(GOOD_TOML.split("[motor.rated]")[0])
    assert main(["motor", str(path)]) == 0
    out = capsys.readouterr().out
    assert "nameplate check skipped" in out
    assert "rotor time constant" in out
    assert main(["motor", str(path), "--plot", str(tmp_path / "ts.png")]) == 2
    assert "has no nameplate" in capsys.readouterr().err
    assert not (tmp_path / "ts.png").exists()


def test_missing_file_exits_2(tmp_path, capsys):
    assert main(["motor", str(tmp_path / "none.toml")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_console_script_has_no_traceback():
    proc = subprocess.run([sys.executable, "-m", "imekf.cli.main", "motor", "nope"],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("error: ")


def test_the_readme_motor_file_loads(tmp_path, capsys):
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    text = readme.split("```toml\n", 1)[1].split("```", 1)[0]
    (tmp_path / "my-motor.toml").write_text(text)
    assert main(["motor", str(tmp_path / "my-motor.toml")]) == 0
    assert "agree with the nameplate" in capsys.readouterr().out
