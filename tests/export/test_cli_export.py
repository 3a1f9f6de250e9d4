"""imekf export-c: files, counts, byte-for-byte repeatability, bad input."""

import pytest

from imekf.cli.main import main
from imekf.export.c_code import FILES


def test_writes_the_files_and_prints_the_counts(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["export-c", "--motor", "motulator-2.2kw", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    assert "floating-point operations per step:" in printed
    assert "state: 88 bytes" in printed
    assert "stack, host: " in printed and "stack, Cortex-M4F: " in printed
    assert "cycles per step, Cortex-M4F: " in printed
    assert "instructions on an emulated Cortex-M4" in printed
    header = (out / "imekf_ekf.h").read_text()
    assert "floating-point operations per step:" in header and "state: 88 bytes" in header
    # again: the same bytes
    first = {name: (out / name).read_bytes() for name in FILES}
    assert main(["export-c", "--motor", "motulator-2.2kw", "--out", str(out)]) == 0
    assert first == {name: (out / name).read_bytes() for name in FILES}


def test_saturated_motor_warns_that_the_constant_lm_filter_is_exported(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["export-c", "--motor", "motulator-2.2kw-saturated", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.startswith("warning: motulator-2.2kw-saturated: the motor has a saturation curve")
    assert main(["export-c", "--motor", "motulator-2.2kw", "--out", str(out)]) == 0
    assert "warning" not in capsys.readouterr().err


def test_config_and_discretization(tmp_path):
    config = tmp_path / "ekf.toml"
    config.write_text('[ekf]\nprocess_noise_speed_density = 5000\ndiscretization = "euler"\n')
    out = tmp_path / "c"
    assert main(["export-c", "--motor", "paper-2.2kw", "--config", str(config),
                 "--precision", "float64", "--out", str(out)]) == 0
    header = (out / "imekf_ekf.h").read_text()
    assert "euler filter model" in header and "process_noise_speed_density = 5000" in header
    assert "typedef double imekf_real;" in header
    assert main(["export-c", "--motor", "paper-2.2kw", "--config", str(config),
                 "--discretization", "zoh", "--out", str(out)]) == 0
    assert "zoh filter model" in (out / "imekf_ekf.h").read_text()


@pytest.mark.parametrize("arguments, message", [
    (["--precision", "float16"],
     "error: --precision: precision must be one of float32, float64, got 'float16'"),
    (["--discretization", "rk4"], "error: --discretization must be one of euler, zoh"),
    (["--motor", "no-such-motor"], "no-such-motor"),
])
def test_bad_input_exits_2_names_it_and_writes_nothing(tmp_path, capsys, arguments, message):
    out = tmp_path / "c"
    argv = ["export-c", "--motor", "motulator-2.2kw", "--out", str(out), *arguments]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and message in err
    assert not out.exists()


def test_invalid_motor_file(tmp_path, capsys):
    motor = tmp_path / "m.toml"
    motor.write_text("[motor]\nname = 'x'\nstator_resistance = -1\n")
    out = tmp_path / "c"
    assert main(["export-c", "--motor", str(motor), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "m.toml" in err and err.count("\n") == 1
    assert not out.exists()


def test_output_folder_that_is_a_file(tmp_path, capsys):
    out = tmp_path / "c"
    out.write_text("keep me")
    assert main(["export-c", "--motor", "motulator-2.2kw", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (f"error: --out {out}: is an existing file, expected a "
                                       "folder for the run's files\n")
    assert out.read_text() == "keep me"


def test_a_missing_compiler_is_said_not_measured(tmp_path, monkeypatch):
    from imekf.export import export, toolchain

    monkeypatch.setattr(toolchain, "have", lambda tool: False)
    counts, host, arm, text, emulated = export.measure(tmp_path, "zoh", "float32",
                                                       samples=((), ()))
    assert (counts, host, arm, emulated) == (None, None, None, None)
    assert text.flops == "not measured (g++ not found)"
    assert text.stack.splitlines() == ["Cortex-M4F: not measured (arm-none-eabi-gcc not found)",
                                       "host: not measured (gcc not found)"]
    assert text.cortex_m4f_object == "not measured (arm-none-eabi-gcc not found)"
    assert text.cycles == "not estimated (g++ not found)"
    assert text.instructions == ("instructions on an emulated Cortex-M4: not measured "
                                 "(arm-none-eabi-gcc not found)")


def test_a_missing_arm_toolchain_is_said_on_every_line_it_empties(tmp_path, monkeypatch,
                                                                   capsys):
    """Without arm-none-eabi-gcc the command's output says so where the Cortex-M4F
    figures would be, and still gives the host's."""
    from imekf.export import toolchain

    real = toolchain.have
    monkeypatch.setattr(toolchain, "have", lambda tool: not tool.startswith("arm-none-eabi")
                        and real(tool))
    assert main(["export-c", "--motor", "motulator-2.2kw", "--out", str(tmp_path / "c")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "stack, Cortex-M4F: not measured (arm-none-eabi-gcc not found)" in out
    assert "Cortex-M4F object: not measured (arm-none-eabi-gcc not found)" in out
    if real("gcc"):
        assert any(line.startswith("stack, host: deepest call path ") for line in out)
    header = (tmp_path / "c" / "imekf_ekf.h").read_text()
    assert "stack, Cortex-M4F: not measured (arm-none-eabi-gcc not found)" in header


def test_only_the_size_tool_missing_is_named(tmp_path, monkeypatch):
    from imekf.export import export, toolchain

    monkeypatch.setattr(toolchain, "have", lambda tool: tool != toolchain.ARM_SIZE)
    monkeypatch.setattr(export.flops, "count_c_step", lambda folder, cxx: None)
    monkeypatch.setattr(toolchain, "host_stack", lambda folder: None)
    _, _, arm, text, _ = export.measure(tmp_path, "zoh", "float32")
    assert arm is None
    assert text.cortex_m4f_object == "not measured (arm-none-eabi-size not found)"
