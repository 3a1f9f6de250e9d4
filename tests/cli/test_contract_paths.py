"""The contract for output paths and flags, for every command.

Output paths are checked before the work starts: an output that is (or
resolves to) an input, a missing folder, a name too long, a folder where a
file is expected (and the reverse), an unknown format. Flags: bad numbers,
unknown choices, unknown options.
"""

from __future__ import annotations

import os

import pytest
from contract_check import MOTOR_TOML, assert_refused, run_cli
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

LOG = "t,u_alpha,u_beta,i_alpha,i_beta\n" + "".join(
    f"{k * 1e-4:.4f},{300.0 if k % 2 else -300.0},0,{0.1 * k},0\n" for k in range(40))
MOTOR_FILE = MOTOR_TOML
EKF_FILE = "[ekf]\ndiscretization = \"zoh\"\n"
SCENARIO_FILE = """\
[scenario]
motor = "m.toml"
duration = 0.5
speed_reference = 100.0
"""
LONG = "a" * 256  # one byte beyond the usual 255-byte name limit


@pytest.fixture()
def folder(tmp_path):
    (tmp_path / "log.csv").write_text(LOG)
    (tmp_path / "m.toml").write_text(MOTOR_FILE)
    (tmp_path / "ekf.toml").write_text(EKF_FILE)
    (tmp_path / "s.toml").write_text(SCENARIO_FILE)
    (tmp_path / "old.csv").write_text("kept\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "link.csv").symlink_to("log.csv")
    (tmp_path / "link-motor.csv").symlink_to("m.toml")
    (tmp_path / "same.png").symlink_to("e.csv")                # dangling until e.csv exists
    os.link(tmp_path / "log.csv", tmp_path / "hard.csv")
    return tmp_path


def estimate(*extra) -> list[str]:
    return ["estimate", "log.csv", "--motor", "m.toml", "--config", "ekf.toml",
            "--no-progress", *extra]


@pytest.mark.parametrize("out, words", [
    ("log.csv", ["--out log.csv", "input"]),                    # the log itself
    ("./log.csv", ["input"]),
    ("sub/../log.csv", ["input"]),
    ("link.csv", ["--out link.csv", "input"]),                  # a symlink to the log
    ("hard.csv", ["--out hard.csv", "input"]),                  # a hard link to the log
    ("link-motor.csv", ["input", "m.toml"]),                    # a symlink to the motor file
    ("nodir/e.csv", ["--out nodir/e.csv", "does not exist"]),
    ("old.csv/e.csv", ["old.csv", "not a folder"]),
    ("sub", ["--out sub", "folder"]),
    (".", ["--out .", "folder"]),
    (LONG + ".csv", ["--out", "bytes long"]),
    ("e.txt", ["--out e.txt", "'.txt'"]),
    ("e", ["--out e", "no suffix"]),
    ("e.CSV.gz", ["--out", "'.gz'"]),
    ("", ["--out", "empty"]),
])
def test_estimate_out(folder, out, words):
    assert_refused(estimate("--out", out), folder, words, "paths: estimate --out")


@pytest.mark.parametrize("plot, words", [
    ("e.csv", ["--plot e.csv", "'.csv'"]),
    ("same.png", ["--plot same.png", "--out"]),                 # a link to the --out file
    ("log.csv", ["--plot log.csv"]),                            # an input (and not a figure)
    ("nodir/e.png", ["--plot nodir/e.png", "does not exist"]),
    ("sub", ["--plot sub"]),
    ("e.xyz", ["--plot e.xyz", "'.xyz'"]),
    ("e", ["--plot e", "no suffix"]),
    (LONG + ".png", ["--plot", "bytes long"]),
    ("m.toml", ["--plot m.toml"]),
])
def test_estimate_plot(folder, plot, words):
    assert_refused(estimate("--out", "e.csv", "--plot", plot), folder, words,
                   "paths: estimate --plot")


def test_estimate_out_as_the_config_file(folder):
    (folder / "ekf.csv").symlink_to("ekf.toml")
    assert_refused(estimate("--out", "ekf.csv"), folder, ["--out ekf.csv", "ekf.toml"],
                   "paths: estimate --out")


def test_a_250_byte_output_name_is_written_and_no_temporary_is_left(folder, monkeypatch):
    monkeypatch.chdir(folder)
    name = "b" * 246 + ".csv"   # 250 bytes: legal, though its temporary name would not be
    status, out, err = run_cli(estimate("--out", name))
    assert status == 0, err
    assert (folder / name).stat().st_size > 0
    assert not [p for p in os.listdir(folder) if ".tmp-" in p]


@pytest.mark.parametrize("command", [["simulate", "s.toml"], ["reproduce"],
                                     ["compare", "--scenarios", "s.toml"]])
@pytest.mark.parametrize("out, words", [
    ("old.csv", ["--out old.csv", "existing file"]),
    ("old.csv/run", ["old.csv", "is a file"]),
    ("log.csv", ["--out log.csv", "existing file"]),
    ("sub/" + LONG, ["--out", "bytes long"]),
    ("", ["--out", "empty"]),
])
def test_run_folders(folder, command, out, words):
    assert_refused(command + ["--out", out, "--no-progress"], folder, words,
                   f"paths: {command[0]} --out")


def test_run_folder_whose_files_would_replace_an_input(folder):
    (folder / "run").mkdir()
    (folder / "run" / "metrics.json").write_text(               # a motor file, oddly named
        MOTOR_FILE.replace("[motor]\n", '[motor]\nsource = "data sheet"\n'))
    (folder / "s2.toml").write_text(SCENARIO_FILE.replace('"m.toml"', '"run/metrics.json"'))
    assert_refused(["simulate", "s2.toml", "--out", "run", "--no-progress"], folder,
                   ["--out run", "metrics.json", "input"], "paths: simulate --out")


@pytest.mark.parametrize("plot, words", [
    ("m.toml", ["--plot m.toml"]), ("nodir/t.png", ["does not exist"]),
    ("sub", ["--plot sub"]), ("t.docx", ["'.docx'"]), (LONG + ".png", ["bytes long"]),
    ("link-motor.csv", ["--plot link-motor.csv"]),
])
def test_motor_plot(folder, plot, words):
    assert_refused(["motor", "m.toml", "--plot", plot], folder, words, "paths: motor --plot")


def test_motor_plot_onto_its_motor_file_through_a_link(folder):
    (folder / "m.png").symlink_to("m.toml")
    assert_refused(["motor", "m.toml", "--plot", "m.png"], folder, ["m.png", "input"],
                   "paths: motor --plot")


def test_an_implausible_sample_period_is_warned_not_refused(folder, monkeypatch):
    monkeypatch.chdir(folder)
    status, out, err = run_cli(estimate("--out", "e.csv", "--time-unit", "ms"))
    assert status == 0, err
    assert "read in ms" in err
    assert "warning: log.csv: sample period 1e-07 s is implausible" in err


# --------------------------------------------------------------------------- flags

@pytest.mark.parametrize("argv, words", [
    (estimate("--out", "e.csv", "--sample-period", "0"), ["--sample-period", "'0'"]),
    (estimate("--out", "e.csv", "--sample-period", "-1e-4"), ["--sample-period"]),
    (estimate("--out", "e.csv", "--sample-period", "nan"), ["--sample-period"]),
    (estimate("--out", "e.csv", "--sample-period", "inf"), ["--sample-period"]),
    (estimate("--out", "e.csv", "--sample-period", "1s"), ["--sample-period", "'1s'"]),
    (estimate("--out", "e.csv", "--sample-period", "2e-4"), ["log.csv", "sample_period"]),
    (estimate("--out", "e.csv", "--time-unit", "min"), ["--time-unit", "'min'"]),
    (estimate("--out", "e.csv", "--voltage-timing", "before"), ["--voltage-timing"]),
    (estimate(), ["--out"]),
    (["estimate", "log.csv", "--out", "e.csv"], ["--motor"]),
    (estimate("--out", "e.csv", "--colour"), ["--colour"]),
    (["simulate", "s.toml", "--duration", "0"], ["--duration", "'0'"]),
    (["simulate", "s.toml", "--duration", "-1"], ["--duration"]),
    (["simulate", "s.toml", "--duration", "abc"], ["--duration", "'abc'"]),
    (["simulate", "s.toml", "--duration", "9"], ["--duration", "longer"]),
    (["simulate", "s.toml", "--duration", "1e-7"], ["--duration", "sample periods"]),
    (["simulate", "nope"], ["nope"]),
    (["simulate"], ["scenario"]),
    (["simulate", "s.toml", "--sensorles"], ["--sensorles"]),
    (["compare", "--estimators", "kalman"], ["--estimators kalman"]),
    (["compare", "--duration", "0"], ["--duration"]),
    (["compare", "--scenarios"], ["--scenarios"]),
    (["reproduce", "--duration", "1"], ["--duration"]),
    (["motor"], ["motor"]),
    (["motor", "paper-2.2kv"], ["paper-2.2kv", "did you mean"]),
    (["frobnicate"], ["frobnicate"]),
    (["--colour"], ["--colour"]),
])
def test_flags(folder, argv, words):
    assert_refused(argv, folder, words, f"flags: {argv[0]}")


@settings(max_examples=40, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(steps=st.lists(st.sampled_from(["./", "sub/../", "sub/./../", ".//", "chain/../"]),
                      max_size=4),
       via=st.sampled_from(["log.csv", "link.csv", "hard.csv", "chain-link.csv"]))
def test_property_any_spelling_of_an_input_is_refused_as_output(tmp_path_factory, steps, via):
    folder = tmp_path_factory.mktemp("spell")
    (folder / "log.csv").write_text(LOG)
    (folder / "m.toml").write_text(MOTOR_FILE)
    (folder / "sub").mkdir()
    (folder / "chain").mkdir()
    (folder / "link.csv").symlink_to("log.csv")
    (folder / "chain-link.csv").symlink_to("chain/../link.csv")   # a link to a link
    os.link(folder / "log.csv", folder / "hard.csv")
    out = "".join(steps) + via
    assert_refused(["estimate", "log.csv", "--motor", "m.toml", "--out", out, "--no-progress"],
                   folder, [f"--out {out}", "input"], "paths: estimate --out (generated)")
