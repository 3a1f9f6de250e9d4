"""The contract for ``imekf export-c``: every bad input refused before the C is generated
(exit 2, one named line, nothing written, no input changed: the output folder's four
files never replace the motor or EKF file they were made from); a full disk, Ctrl-C or
SIGTERM while the files are written leaves none of them."""

from __future__ import annotations

import os

import pytest
from contract_check import MOTOR_TOML, assert_refused, error_lines, fail_at_write, run_cli, snapshot

from imekf.errors import Terminated
from imekf.export import c_code, export

EKF = '[ekf]\ndiscretization = "zoh"\n'


@pytest.fixture()
def folder(tmp_path):
    (tmp_path / "m.toml").write_text(MOTOR_TOML)
    (tmp_path / "ekf.toml").write_text(EKF)
    (tmp_path / "file").write_text("kept\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "main.c").write_text(EKF)                    # an EKF file named main.c
    (tmp_path / "c" / "Makefile").write_text(MOTOR_TOML)           # a motor file named Makefile
    (tmp_path / "clink").symlink_to("c")
    (tmp_path / "holds").mkdir()
    (tmp_path / "holds" / "imekf_ekf.h").write_text("")            # an export's folder
    (tmp_path / "holds" / "imekf_ekf.c").mkdir()                   # a folder where a file goes
    os.link(tmp_path / "ekf.toml", tmp_path / "c" / "imekf_ekf.h")  # a hard link to an input
    return tmp_path


@pytest.fixture()
def no_toolchain(monkeypatch):
    """The export without running the compilers (what is checked here does not need them)."""
    monkeypatch.setattr(export, "measure", lambda folder, discretization, precision, samples: (
        None, None, None, c_code.MeasuredCounts(flops="not measured", stack="not measured"),
        None))


def export_c(*extra, motor="m.toml", out="out") -> list[str]:
    return ["export-c", "--motor", motor, "--out", out, *extra]


FLAGS = [
    pytest.param(["--precision", "float16"], ["--precision", "float16"], id="precision-16"),
    pytest.param(["--precision", ""], ["--precision"], id="precision-empty"),
    pytest.param(["--precision", "FLOAT32"], ["--precision"], id="precision-upper-case"),
    pytest.param(["--precision", "double"], ["--precision"], id="precision-c-name"),
    pytest.param(["--discretization", "rk4"], ["--discretization", "rk4"], id="model-unknown"),
    pytest.param(["--discretization", ""], ["--discretization"], id="model-empty"),
    pytest.param(["--frobnicate"], ["--frobnicate"], id="unknown-option"),
    pytest.param(["--config"], ["--config"], id="config-without-value"),
]


@pytest.mark.parametrize("extra, words", FLAGS)
def test_flags(folder, extra, words):
    assert_refused(export_c(*extra), folder, words, "export-c: flags")


@pytest.mark.parametrize("argv, words", [
    pytest.param(["export-c", "--out", "out"], ["--motor"], id="no-motor"),
    pytest.param(["export-c", "--motor", "m.toml"], ["--out"], id="no-out"),
    pytest.param(["export-c"], ["--motor"], id="nothing"),
])
def test_missing_options(folder, argv, words):
    assert_refused(argv, folder, words, "export-c: missing")


MOTORS = [
    pytest.param("stator_resistance = 3.7", "stator_resistance = -3.7", ["stator_resistance"],
                 id="negative-resistance"),
    pytest.param("stator_resistance = 3.7", "stator_resistance = 0.0", ["stator_resistance"],
                 id="zero-resistance"),
    pytest.param("rotor_resistance = 2.1", "rotor_resistance = \"2.1\"", ["rotor_resistance"],
                 id="resistance-as-text"),
    pytest.param("rotor_resistance = 2.1", "rotor_resistance = inf", ["rotor_resistance"],
                 id="infinite-resistance"),
    pytest.param("pole_pairs = 2", "pole_pairs = 0", ["pole_pairs"], id="no-pole-pairs"),
    pytest.param("pole_pairs = 2", "pole_pairs = 2.5", ["pole_pairs"], id="pole-pairs-fraction"),
    pytest.param("pole_pairs = 2", "pole_pairs = true", ["pole_pairs"], id="pole-pairs-boolean"),
    pytest.param("inertia = 0.015", "", ["inertia"], id="no-inertia"),
    pytest.param("inertia = 0.015", "inertia = -0.015", ["inertia"], id="negative-inertia"),
    pytest.param("magnetizing_inductance = 0.22", "magnetizing_inductance = 0.3",
                 ["magnetizing_inductance"], id="lm-above-ls"),
    pytest.param("stator_inductance = 0.245", "stator_inductance = 1e200",
                 ["float32"], id="inductance-beyond-float32"),
    pytest.param("friction = 0.0", "friction = 0.0\nwindage = 1.0", ["windage"],
                 id="unknown-key"),
    pytest.param("[motor]", "[moter]", ["moter"], id="misspelt-table"),
    pytest.param("name = \"t\"", "name = \"t\"\nname = \"u\"", [], id="key-twice"),
    pytest.param("[motor.rated]", "[motor.rated]\nefficiency = 2.0", ["efficiency"],
                 id="unknown-nameplate-key"),
    pytest.param("power = 2200", "power = -2200", ["power"], id="negative-rated-power"),
    pytest.param("frequency = 50", "frequency = \"50 Hz\"", ["frequency"],
                 id="rated-frequency-as-text"),
]


@pytest.mark.parametrize("old, new, words", MOTORS)
def test_motor_files(folder, old, new, words):
    assert old in MOTOR_TOML
    (folder / "m.toml").write_text(MOTOR_TOML.replace(old, new, 1))
    assert_refused(export_c(), folder, ["m.toml", *words], "export-c: motor")


@pytest.mark.parametrize("motor, words", [
    pytest.param("no-such-motor", ["no-such-motor"], id="preset-unknown"),
    pytest.param("missing.toml", ["missing.toml"], id="file-missing"),
    pytest.param("sub", ["sub"], id="a-folder"),
    pytest.param("file", ["file"], id="not-toml"),
    pytest.param("", ["empty motor name"], id="empty-name"),
])
def test_motor_references(folder, motor, words):
    assert_refused(export_c(motor=motor), folder, words, "export-c: motor")


def test_motor_not_utf8(folder):
    (folder / "m.toml").write_bytes(b"[motor]\nname = \"\xff\"\n")
    assert_refused(export_c(), folder, ["m.toml", "UTF-8"], "export-c: motor")


EKF_FILES = [
    pytest.param("[ekf]\nprocess_noise_current = 1.0\n", ["process_noise_current"],
                 id="unknown-key"),
    pytest.param("[ekf]\nmeasurement_noise = -1.0\n", ["measurement_noise"], id="negative-r"),
    pytest.param("[ekf]\nmeasurement_noise = 0.0\n", ["measurement_noise"], id="zero-r"),
    pytest.param("[ekf]\nmeasurement_noise = \"big\"\n", ["measurement_noise"], id="text-r"),
    pytest.param("[ekf]\nmeasurement_noise = nan\n", ["measurement_noise"], id="nan-r"),
    pytest.param("[ekf]\ndiscretization = \"rk4\"\n", ["discretization"], id="unknown-model"),
    pytest.param("[ekf]\nsample_period = -1e-4\n", ["sample_period"], id="negative-period"),
    pytest.param("[ekf]\nsample_period = true\n", ["sample_period"], id="boolean-period"),
    pytest.param("[ekf]\ninitial_covariance = [1.0, 2.0]\n", ["initial_covariance"],
                 id="covariance-too-short"),
    pytest.param("[ekf]\ninitial_covariance = [1.0, 1.0, 1.0, 1.0, -1.0]\n",
                 ["initial_covariance"], id="covariance-negative"),
    pytest.param("[ekf]\ninitial_state = [0, 0, 0, 0, true]\n", ["initial_state"],
                 id="state-with-boolean"),
    pytest.param("[ekf]\ninitial_state = \"zero\"\n", ["initial_state"], id="state-as-text"),
    pytest.param("[kalman]\n", ["kalman"], id="unknown-table"),
    pytest.param("[ekf\n", [], id="not-toml"),
    pytest.param("ekf = 5\n", ["ekf"], id="table-as-number"),
]


@pytest.mark.parametrize("text, words", EKF_FILES)
def test_ekf_files(folder, text, words):
    (folder / "ekf.toml").write_text(text)
    assert_refused(export_c("--config", "ekf.toml"), folder, ["ekf.toml", *words],
                   "export-c: config")


@pytest.mark.parametrize("config, words", [
    pytest.param("none.toml", ["none.toml"], id="missing"),
    pytest.param("sub", ["sub"], id="a-folder"),
])
def test_ekf_references(folder, config, words):
    assert_refused(export_c("--config", config), folder, words, "export-c: config")


OUTS = [
    pytest.param(export_c("--config", "c/main.c", out="c"), ["main.c", "input"],
                 id="main-c-is-the-config"),
    pytest.param(export_c(motor="c/Makefile", out="c"), ["Makefile", "input"],
                 id="makefile-is-the-motor"),
    pytest.param(export_c("--config", "c/main.c", out="clink"), ["main.c", "input"],
                 id="link-to-the-folder-of-the-config"),
    pytest.param(export_c(motor="clink/Makefile", out="c"), ["Makefile", "input"],
                 id="motor-through-a-link"),
    pytest.param(export_c("--config", "ekf.toml", out="c"), ["imekf_ekf.h", "input"],
                 id="header-is-a-hard-link-of-the-config"),
    pytest.param(export_c(out=""), ["--out", "empty"], id="empty-name"),
    pytest.param(export_c(out="   "), ["--out", "empty"], id="blank-name"),
    pytest.param(export_c(out="file"), ["--out file"], id="an-existing-file"),
    pytest.param(export_c(out="file/c"), ["file"], id="under-a-file"),
    pytest.param(export_c(out="m.toml"), ["--out m.toml"], id="the-motor-file"),
    pytest.param(export_c(out="holds"), ["imekf_ekf.c", "folder"], id="a-file-is-a-folder"),
    pytest.param(export_c(out="a" * 256), ["--out", "bytes long"], id="name-too-long"),
    pytest.param(export_c(out="sub/" + "b" * 300 + "/c"), ["--out", "bytes long"],
                 id="component-too-long"),
]


@pytest.mark.parametrize("argv, words", OUTS)
def test_output_folder(folder, argv, words):
    assert_refused(argv, folder, words, "export-c: paths")


@pytest.mark.parametrize("nth", range(1, len(c_code.FILES) + 1),
                         ids=[f"disk-full-at-{name}" for name in c_code.FILES])
def test_disk_full_leaves_no_file(folder, monkeypatch, no_toolchain, nth):
    fail_at_write(monkeypatch, nth, OSError(28, "No space left on device"))
    line = assert_refused(export_c(), folder, ["No space left on device",
                                               c_code.FILES[nth - 1]], "export-c: disk full")
    assert "out" in line


def test_disk_full_in_a_folder_that_exists_keeps_its_files(folder, monkeypatch,
                                                           no_toolchain):
    assert run_cli(export_c(out="sub"), folder)[0] == 0
    fail_at_write(monkeypatch, 2, OSError(28, "No space left on device"))
    (folder / "ekf.toml").write_text('[ekf]\ndiscretization = "euler"\n')
    assert_refused(export_c("--config", "ekf.toml", out="sub"), folder,
                   ["sub", "No space left on device"], "export-c: disk full")


@pytest.mark.parametrize("exc, status", [(KeyboardInterrupt, 130), (Terminated, 143)],
                         ids=["ctrl-c-while-writing", "sigterm-while-writing"])
def test_signal_while_writing_leaves_no_file(folder, monkeypatch, no_toolchain, exc, status):
    fail_at_write(monkeypatch, 3, exc())
    before = snapshot(folder)
    code, _, err = run_cli(export_c(), folder)
    assert code == status and "Traceback" not in err, err
    lines = error_lines(err)
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert snapshot(folder) == before


def test_a_good_export_writes_the_four_files(folder, no_toolchain):
    code, out, err = run_cli(export_c("--config", "ekf.toml"), folder)
    assert code == 0, err
    assert sorted(os.listdir(folder / "out")) == sorted(c_code.FILES)




def test_a_second_export_replaces_the_first_whole(folder, no_toolchain):
    """The folder of an earlier export is replaced whole: nothing of the earlier one is
    mixed in (a file it no longer writes, one added by hand, is gone)."""
    assert run_cli(export_c(), folder)[0] == 0
    (folder / "out" / "stale.c").write_text("/* from another export */\n")
    code, _, err = run_cli(export_c(), folder)
    assert code == 0, err
    assert sorted(os.listdir(folder / "out")) == sorted(c_code.FILES)


def test_a_folder_no_export_wrote_is_refused_untouched(folder, no_toolchain):
    (folder / "firmware").mkdir()
    (folder / "firmware" / "main.c").write_text("int main(void) { return 0; }\n")
    assert_refused(export_c(out="firmware"), folder, ["firmware", "imekf_ekf.h",
                                                      "another folder"],
                   "export-c: a foreign folder")
