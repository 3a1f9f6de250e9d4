"""The contract for ``imekf sweep``: study files, flags, output folders, resume, a full
disk and interruptions.

Bad inputs are tables of cases, each checked by :func:`contract_check.assert_refused`
(exit 2, one ``error:`` line naming the file and the key, no traceback, nothing
written, every file under the test folder unchanged by SHA-256). The few cases that
run a study use runs of 0.05 s; the others are refused before anything runs.
"""

from __future__ import annotations

import errno
import gc
import os
import shutil
import socket
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from contract_check import MOTOR_TOML, assert_refused, error_lines, run_cli, snapshot

try:
    from imekf.errors import Terminated
except ImportError:  # pragma: no cover - before it moved to imekf.errors
    from imekf.cli.main import Terminated

BASE = """\
[scenario]
name = "b"
motor = "motulator-2.2kw"
duration = 0.05
steady_window = 0.01
speed_reference = 100.0
"""
"""A base scenario of 0.05 s (500 sample periods): a run takes milliseconds."""

STUDY = """\
[study]
name = "t"
description = "tiny"
scenario = "base.toml"
metrics = ["speed_error_rms_rpm_steady"]
failure_speed_error_rpm = 500.0

[axes]
"estimator.Rr" = [-10.0, 10.0]

[monte_carlo]
count = 2
seed = 3
[monte_carlo.axes]
noise = { distribution = "uniform", low = 0.0, high = 0.01 }
"""
"""A valid study of 2 x 2 = 4 runs; the bad cases below break one thing of it."""

LOG = "t,u_alpha,u_beta,i_alpha,i_beta\n" + "".join(
    f"{k * 1e-4:.4f},{300.0 if k % 2 else -300.0},0,{0.1 * k},0\n" for k in range(40))
LOG_STUDY = """\
[study]
name = "l"
log = "log.csv"
motor = "m.toml"
metrics = ["final_speed_rpm"]

[axes]
"estimator.Rr" = [-10.0, 10.0]
"""
LONG = "a" * 256

# a warning (NumPy's RuntimeWarning of an overflow, say) would be a second line on stderr
# at the command line; pytest captures warnings, so here they fail the case
pytestmark = pytest.mark.filterwarnings("error")


@pytest.fixture()
def folder(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(STUDY)
    (tmp_path / "log.csv").write_text(LOG)
    (tmp_path / "m.toml").write_text(MOTOR_TOML)
    (tmp_path / "ls.toml").write_text(LOG_STUDY)
    (tmp_path / "old.csv").write_text("kept\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "mine.txt").write_text("keep")
    return tmp_path


def sweep(*extra: str, study: str = "s.toml") -> list[str]:
    return ["sweep", study, "--no-progress", "--no-figures", *extra]


def changed(old: str, new: str, text: str = STUDY) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


# --------------------------------------------------------------------------- study files
# (id, old text, new text, words the error names besides the file)

STUDY_CASES = [
    # [study] keys: types (a boolean is never a number), values, unknown keys
    ("name-number", 'name = "t"', "name = 5", ["name", "a string"]),
    ("name-boolean", 'name = "t"', "name = true", ["name", "a boolean"]),
    ("name-empty", 'name = "t"', 'name = ""', ["name"]),
    ("name-path", 'name = "t"', 'name = "../up"', ["name", "'/'"]),
    ("name-dot", 'name = "t"', 'name = ".hidden"', ["name"]),
    ("name-long", 'name = "t"', f'name = "{"n" * 101}"', ["name", "100"]),
    ("name-control", 'name = "t"', 'name = "a\\tb"', ["name"]),
    ("description-list", 'description = "tiny"', "description = [1]", ["description"]),
    ("scenario-number", 'scenario = "base.toml"', "scenario = 5", ["scenario", "a string"]),
    ("scenario-boolean", 'scenario = "base.toml"', "scenario = true", ["scenario"]),
    ("scenario-missing-file", 'scenario = "base.toml"', 'scenario = "nowhere.toml"',
     ["nowhere.toml", "not found"]),
    ("scenario-unknown-name", 'scenario = "base.toml"', 'scenario = "no-such-base"',
     ["no-such-base"]),
    ("scenario-and-log", 'scenario = "base.toml"', 'scenario = "base.toml"\nlog = "log.csv"',
     ["exactly one"]),
    ("neither-scenario-nor-log", 'scenario = "base.toml"\n', "", ["exactly one"]),
    ("motor-with-scenario", 'scenario = "base.toml"', 'scenario = "base.toml"\nmotor = "m.toml"',
     ["'motor'"]),
    ("duration-boolean", 'name = "t"', 'name = "t"\nduration = true', ["duration", "a boolean"]),
    ("duration-zero", 'name = "t"', 'name = "t"\nduration = 0.0', ["duration", "positive"]),
    ("duration-negative", 'name = "t"', 'name = "t"\nduration = -1.0', ["duration"]),
    ("duration-nan", 'name = "t"', 'name = "t"\nduration = nan', ["duration", "finite"]),
    ("duration-inf", 'name = "t"', 'name = "t"\nduration = inf', ["duration", "finite"]),
    ("duration-string", 'name = "t"', 'name = "t"\nduration = "3"', ["duration"]),
    ("duration-huge-int", 'name = "t"', 'name = "t"\nduration = 1' + "0" * 30, ["duration"]),
    ("duration-longer-than-base", 'name = "t"', 'name = "t"\nduration = 9.0',
     ["duration", "longer"]),
    ("metrics-string", 'metrics = ["speed_error_rms_rpm_steady"]', 'metrics = "speed"',
     ["metrics", "list"]),
    ("metrics-number-item", 'metrics = ["speed_error_rms_rpm_steady"]', "metrics = [1]",
     ["metrics", "item 1"]),
    ("metrics-empty", 'metrics = ["speed_error_rms_rpm_steady"]', "metrics = []",
     ["metrics", "empty"]),
    ("metrics-unknown", 'metrics = ["speed_error_rms_rpm_steady"]', 'metrics = ["nope"]',
     ["'nope'"]),
    ("metrics-twice", 'metrics = ["speed_error_rms_rpm_steady"]',
     'metrics = ["steady_speed_rpm", "steady_speed_rpm"]', ["steady_speed_rpm", "twice"]),
    ("main-axes-unknown", 'name = "t"', 'name = "t"\nmain_axes = ["speed"]',
     ["main_axes", "'speed'"]),
    ("main-axes-three", 'name = "t"',
     'name = "t"\nmain_axes = ["estimator.Rr", "noise", "estimator.Rr"]', ["main_axes", "two"]),
    ("main-axes-boolean", 'name = "t"', 'name = "t"\nmain_axes = [true]',
     ["main_axes", "a boolean"]),
    ("main-axes-twice", 'name = "t"', 'name = "t"\nmain_axes = ["estimator.Rr", "estimator.Rr"]',
     ["main_axes", "twice"]),
    ("main-axes-string", 'name = "t"', 'name = "t"\nmain_axes = "estimator.Rr"',
     ["main_axes", "list"]),
    ("tolerance-boolean", "failure_speed_error_rpm = 500.0", "failure_speed_error_rpm = true",
     ["failure_speed_error_rpm", "a boolean"]),
    ("tolerance-zero", "failure_speed_error_rpm = 500.0", "failure_speed_error_rpm = 0",
     ["failure_speed_error_rpm", "positive"]),
    ("tolerance-negative", "failure_speed_error_rpm = 500.0", "failure_speed_error_rpm = -5.0",
     ["failure_speed_error_rpm"]),
    ("tolerance-nan", "failure_speed_error_rpm = 500.0", "failure_speed_error_rpm = nan",
     ["failure_speed_error_rpm", "finite"]),
    ("tolerance-inf", "failure_speed_error_rpm = 500.0", "failure_speed_error_rpm = 1e400",
     ["failure_speed_error_rpm", "finite"]),
    ("tolerance-string", "failure_speed_error_rpm = 500.0", 'failure_speed_error_rpm = "72"',
     ["failure_speed_error_rpm"]),
    ("study-unknown-key", 'name = "t"', 'name = "t"\ncolour = "red"', ["'colour'"]),
    ("unknown-table", "[axes]", "[extra]\nx = 1\n\n[axes]", ["'extra'"]),
    ("ekf-in-scenario-study", "[axes]", "[ekf]\nmeasurement_noise = 0.01\n\n[axes]",
     ["[ekf]"]),
    # grid axes: names, specs, values
    ("axis-unknown-parameter", '"estimator.Rr" = [-10.0, 10.0]', '"estimator.Xy" = [1.0]',
     ["estimator.Xy"]),
    ("axis-unknown", '"estimator.Rr" = [-10.0, 10.0]', "wobble = [1.0]", ["wobble"]),
    ("axis-ekf-in-drive-study", '"estimator.Rr" = [-10.0, 10.0]',
     '"ekf.measurement_noise" = [0.01]', ["ekf.measurement_noise"]),
    ("axis-drive-unknown-field", '"estimator.Rr" = [-10.0, 10.0]', '"drive.colour" = [1.0]',
     ["drive.colour"]),
    ("grid-empty", "[-10.0, 10.0]", "[]", ["estimator.Rr", "empty grid"]),
    ("grid-number", "[-10.0, 10.0]", "5", ["estimator.Rr", "list of values"]),
    ("grid-string", "[-10.0, 10.0]", '"abc"', ["estimator.Rr"]),
    ("linspace-two-items", "[-10.0, 10.0]", "{ linspace = [0.0, 1.0] }",
     ["estimator.Rr.linspace", "[start, stop, count]"]),
    ("linspace-count-zero", "[-10.0, 10.0]", "{ linspace = [0.0, 1.0, 0] }",
     ["estimator.Rr.linspace", "count"]),
    ("linspace-count-boolean", "[-10.0, 10.0]", "{ linspace = [0.0, 1.0, true] }",
     ["estimator.Rr.linspace", "count", "a boolean"]),
    ("linspace-count-fraction", "[-10.0, 10.0]", "{ linspace = [0.0, 1.0, 2.5] }",
     ["estimator.Rr.linspace", "count"]),
    ("linspace-start-boolean", "[-10.0, 10.0]", "{ linspace = [true, 1.0, 3] }",
     ["estimator.Rr.linspace start", "a boolean"]),
    ("linspace-start-nan", "[-10.0, 10.0]", "{ linspace = [nan, 1.0, 3] }",
     ["estimator.Rr.linspace start", "finite"]),
    ("linspace-stop-string", "[-10.0, 10.0]", '{ linspace = [0.0, "1", 3] }',
     ["estimator.Rr.linspace stop"]),
    ("linspace-count-huge", "[-10.0, 10.0]", "{ linspace = [0.0, 1.0, 2000000] }",
     ["estimator.Rr.linspace", "MAX_GRID_POINTS"]),
    ("logspace-overflow", "[-10.0, 10.0]", "{ logspace = [0, 400, 3] }",
     ["estimator.Rr.logspace", "inf", "beyond the range"]),
    ("linspace-overflow", "[-10.0, 10.0]", "{ linspace = [-1.7e308, 1.7e308, 3] }",
     ["estimator.Rr.linspace", "beyond the range"]),
    ("linspace-and-logspace", "[-10.0, 10.0]",
     "{ linspace = [0.0, 1.0, 3], logspace = [0.0, 1.0, 3] }", ["estimator.Rr", "not both"]),
    ("grid-spec-unknown-key", "[-10.0, 10.0]", "{ range = [0.0, 1.0, 3] }",
     ["estimator.Rr", "'range'"]),
    ("grid-mixed", "[-10.0, 10.0]", '[-10.0, "x"]', ["estimator.Rr", "item 2", "a string"]),
    ("grid-boolean-for-number", "[-10.0, 10.0]", "[true, false]",
     ["estimator.Rr", "numbers", "a boolean"]),
    ("grid-nan", "[-10.0, 10.0]", "[nan]", ["estimator.Rr", "item 1"]),
    ("grid-inf", "[-10.0, 10.0]", "[1.0, -inf]", ["estimator.Rr", "item 2"]),
    ("grid-huge-int", "[-10.0, 10.0]", "[1" + "0" * 30 + "]", ["estimator.Rr", "item 1"]),
    ("grid-table-item", "[-10.0, 10.0]", "[{ a = 1 }]", ["estimator.Rr", "a table"]),
    ("noise-boolean", '"estimator.Rr" = [-10.0, 10.0]', '"drive.sensing.current_noise" = [true]',
     ["drive.sensing.current_noise", "a boolean"]),
    ("boolean-field-numbers", '"estimator.Rr" = [-10.0, 10.0]',
     '"drive.sensing.sensorless" = [1, 0]',
     ["drive.sensing.sensorless", "true or false"]),
    ("string-field-numbers", '"estimator.Rr" = [-10.0, 10.0]', "estimator = [1.0]",
     ["estimator", "strings"]),
    ("string-field-linspace", '"estimator.Rr" = [-10.0, 10.0]',
     '"drive.inverter.model" = { linspace = [0.0, 1.0, 2] }', ["drive.inverter.model", "list"]),
    ("integer-field-fraction", '"estimator.Rr" = [-10.0, 10.0]', '"drive.sensing.adc_bits" = [3.5]',
     ["drive.sensing.adc_bits", "integers"]),
    ("estimator-unknown-value", '"estimator.Rr" = [-10.0, 10.0]', 'estimator = ["ekf", "kalman"]',
     ["run 2", "kalman"]),
    ("alias-twice", '"estimator.Rr" = [-10.0, 10.0]',
     '"estimator.Rr" = [-10.0, 10.0]\n"drive.sensing.current_noise" = [0.0]', ["noise", "again"]),
    ("rr-minus-100", "[-10.0, 10.0]", "[-100.0]", ["run 0", "rotor_resistance"]),
    ("ls-below-lm", '"estimator.Rr" = [-10.0, 10.0]', '"estimator.Ls" = [-10.0]',
     ["run 0", "estimator.Ls=-10.0"]),
    ("sample-period-tiny", '"estimator.Rr" = [-10.0, 10.0]',
     '"drive.sample_period" = [1e-10]\n"drive.inverter.dead_time" = [0.0]', ["run 0",
                                                                             "MAX_RUN_SAMPLES"]),
    ("sample-period-long", '"estimator.Rr" = [-10.0, 10.0]',
     '"drive.sample_period" = [0.02]', ["run 0", "too long"]),
    ("sample-period-zero", '"estimator.Rr" = [-10.0, 10.0]',
     '"drive.sample_period" = [0.0]', ["run 0", "sample_period"]),
    ("load-without-base-load", '"estimator.Rr" = [-10.0, 10.0]', "load = [0.5]",
     ["run 0", "load"]),
    # Monte Carlo
    ("mc-count-zero", "count = 2", "count = 0", ["[monte_carlo] count", "positive integer"]),
    ("mc-count-negative", "count = 2", "count = -1", ["[monte_carlo] count"]),
    ("mc-count-boolean", "count = 2", "count = true", ["[monte_carlo] count", "a boolean"]),
    ("mc-count-fraction", "count = 2", "count = 1.5", ["[monte_carlo] count", "a number"]),
    ("mc-count-string", "count = 2", 'count = "2"', ["[monte_carlo] count", "a string"]),
    ("mc-seed-negative", "seed = 3", "seed = -1", ["[monte_carlo] seed", "non-negative"]),
    ("mc-seed-boolean", "seed = 3", "seed = true", ["[monte_carlo] seed", "a boolean"]),
    ("mc-seed-fraction", "seed = 3", "seed = 1.5", ["[monte_carlo] seed"]),
    ("mc-unknown-key", "seed = 3", "seed = 3\ncolour = 1", ["[monte_carlo]", "'colour'"]),
    ("mc-axes-not-a-table", "[monte_carlo.axes]\n"
     'noise = { distribution = "uniform", low = 0.0, high = 0.01 }\n', "axes = 5\n",
     ["[monte_carlo].axes", "table"]),
    ("distribution-unknown", '"uniform"', '"poisson"', ["noise", "'poisson'"]),
    ("distribution-number", '"uniform"', "5", ["noise", "distribution"]),
    ("distribution-list", '"uniform"', "[1]", ["noise", "distribution"]),
    ("distribution-missing", 'distribution = "uniform", ', "", ["noise", "distribution"]),
    ("distribution-not-a-table", 'noise = { distribution = "uniform", low = 0.0, high = 0.01 }',
     "noise = 5", ["noise", "distribution"]),
    ("uniform-missing-high", ", high = 0.01", "", ["noise", "'high'"]),
    ("uniform-extra-key", "high = 0.01 }", "high = 0.01, mean = 1.0 }", ["noise", "'mean'"]),
    ("uniform-low-boolean", "low = 0.0", "low = true", ["noise.low", "a boolean"]),
    ("uniform-high-nan", "high = 0.01", "high = nan", ["noise.high", "finite"]),
    ("uniform-high-below-low", "high = 0.01", "high = -1.0", ["noise", "above low"]),
    ("uniform-overflow", "low = 0.0, high = 0.01", "low = -1.7e308, high = 1.7e308",
     ["noise", "range of a float"]),
    ("normal-std-negative", 'distribution = "uniform", low = 0.0, high = 0.01',
     'distribution = "normal", mean = 0.0, std = -1.0', ["noise", "std"]),
    ("normal-huge", 'distribution = "uniform", low = 0.0, high = 0.01',
     'distribution = "normal", mean = 0.0, std = 1e307', ["noise", "range of a float"]),
    ("integers-fraction", 'noise = { distribution = "uniform", low = 0.0, high = 0.01 }',
     'seed = { distribution = "integers", low = 0.5, high = 10 }', ["seed", "whole numbers"]),
    ("integers-beyond-int64", 'noise = { distribution = "uniform", low = 0.0, high = 0.01 }',
     'seed = { distribution = "integers", low = 0, high = 1e300 }', ["seed", "64-bit"]),
    ("distribution-for-strings", 'noise = { distribution = "uniform", low = 0.0, high = 0.01 }',
     'estimator = { distribution = "uniform", low = 0.0, high = 1.0 }',
     ["estimator", "strings"]),
    ("uniform-for-integers", 'noise = { distribution = "uniform", low = 0.0, high = 0.01 }',
     'seed = { distribution = "uniform", low = 0.0, high = 9.0 }', ["seed", "integers"]),
    ("axis-grid-and-mc", 'noise = { distribution = "uniform"',
     '"estimator.Rr" = { distribution = "uniform"', ["estimator.Rr", "both"]),
    ("mc-axis-unknown", 'noise = { distribution = "uniform"', 'wobble = { distribution = "uniform"',
     ["wobble"]),
    # sizes: refused before anything is built, naming the key that makes the study so big
    ("grid-1e9-runs", '"estimator.Rr" = [-10.0, 10.0]',
     '"estimator.Rr" = { linspace = [-30.0, 30.0, 1000] }\n'
     '"estimator.Lm" = { linspace = [-30.0, 30.0, 1000] }\n'
     "speed = { linspace = [100.0, 1000.0, 1000] }",
     ["[axes] estimator.Rr", "MAX_STUDY_RUNS", "--allow-large"]),
    ("grid-one-long-axis", '"estimator.Rr" = [-10.0, 10.0]',
     '"estimator.Rr" = [-10.0, 10.0]\nspeed = { linspace = [100.0, 1000.0, 200000] }',
     ["[axes] speed", "MAX_STUDY_RUNS", "--allow-large"]),
    ("mc-1e9-draws", "count = 2", "count = 1000000000",
     ["[monte_carlo] count", "MAX_STUDY_RUNS", "--allow-large"]),
]


@pytest.mark.parametrize(("old", "new", "words"), [c[1:] for c in STUDY_CASES],
                         ids=[c[0] for c in STUDY_CASES])
def test_bad_study_file(folder, old, new, words):
    (folder / "bad.toml").write_text(changed(old, new))
    assert_refused(sweep(study="bad.toml"), folder, ["bad.toml", *words], "sweep: study file")


LOG_CASES = [
    ("log-missing", 'log = "log.csv"', 'log = "nolog.csv"', ["nolog.csv"]),
    ("log-without-motor", 'motor = "m.toml"\n', "", ["'motor'"]),
    ("log-motor-missing", 'motor = "m.toml"', 'motor = "nomotor.toml"', ["nomotor.toml"]),
    ("log-plant-axis", '"estimator.Rr"', '"plant.Rr"', ["plant.Rr", "no plant"]),
    ("log-drive-axis", '"estimator.Rr" = [-10.0, 10.0]', "speed = [100.0]", ["speed"]),
    ("log-ekf-unknown-key", "[axes]", "[ekf]\nwobble = 1.0\n\n[axes]", ["[ekf]", "'wobble'"]),
    ("log-ekf-boolean", "[axes]", "[ekf]\nmeasurement_noise = true\n\n[axes]",
     ["[ekf]", "measurement_noise", "a boolean"]),
    ("log-ekf-axis-boolean", '"estimator.Rr" = [-10.0, 10.0]', '"ekf.measurement_noise" = [true]',
     ["ekf.measurement_noise", "a boolean"]),
    ("log-metric-of-drive", 'metrics = ["final_speed_rpm"]', 'metrics = ["steady_speed_rpm"]',
     ["'steady_speed_rpm'"]),
    ("log-log-number", 'log = "log.csv"', "log = 5", ["log", "a string"]),
]


@pytest.mark.parametrize(("old", "new", "words"), [c[1:] for c in LOG_CASES],
                         ids=[c[0] for c in LOG_CASES])
def test_bad_log_study(folder, old, new, words):
    (folder / "bad.toml").write_text(changed(old, new, LOG_STUDY))
    assert_refused(sweep(study="bad.toml"), folder, ["bad.toml", *words], "sweep: log study")


def test_bad_log_is_named_by_file_and_row(folder):
    (folder / "broken.csv").write_text(LOG.replace("0.0003,", "0.0003x,"))
    (folder / "bad.toml").write_text(changed('log = "log.csv"', 'log = "broken.csv"', LOG_STUDY))
    assert_refused(sweep(study="bad.toml"), folder, ["bad.toml", "broken.csv"],
                   "sweep: log study")


FILE_CASES = [
    ("study-not-a-table", b'study = 5\n[axes]\nspeed = [1.0]\n', ["[study]"]),
    ("axes-not-a-table", b'axes = 5\n[study]\nscenario = "base.toml"\n', ["[axes]", "table"]),
    ("mc-not-a-table", b'monte_carlo = 5\n[study]\nscenario = "base.toml"\n',
     ["[monte_carlo]", "table"]),
    ("mc-axes-a-list", b'[study]\nscenario = "base.toml"\n[monte_carlo]\naxes = [1]\n',
     ["[monte_carlo].axes", "table"]),
    ("not-toml", b"[study\nname = 1\n", ["not valid TOML"]),
    ("not-utf8", STUDY.replace('"tiny"', '"t\xe9"').encode("latin-1"), ["not UTF-8", "0xe9"]),
    ("too-large", b"# " + b"x" * (1 << 20) + b"\n", ["MAX_TOML_BYTES"]),
    ("empty", b"", ["[study]"]),
    ("binary", bytes(range(256)), ["bad.toml"]),
]


@pytest.mark.parametrize(("data", "words"), [c[1:] for c in FILE_CASES],
                         ids=[c[0] for c in FILE_CASES])
def test_bad_study_file_bytes(folder, data, words):
    (folder / "bad.toml").write_bytes(data)
    assert_refused(sweep(study="bad.toml"), folder, ["bad.toml", *words], "sweep: study file")


@pytest.mark.parametrize(("study", "words"), [
    ("missing.toml", ["missing.toml", "not found"]),
    ("sub", ["sub"]),                                         # a folder, not a file
    ("detuning-rr", ["detuning-rr", "did you mean"]),          # a typo of a shipped name
], ids=["missing", "folder", "unknown-name"])
def test_study_that_is_not_a_file(folder, study, words):
    assert_refused(sweep(study=study), folder, words, "sweep: study file")


@pytest.mark.parametrize(("base", "words"), [
    (BASE.replace("duration = 0.05", "duration = true"), ["base.toml", "duration"]),
    (BASE.encode("utf-8") + b"\xff", ["base.toml", "not UTF-8"]),
    (BASE.replace('"motulator-2.2kw"', '"nomotor.toml"'), ["base.toml", "nomotor.toml"]),
], ids=["bad-duration", "not-utf8", "missing-motor"])
def test_bad_base_scenario(folder, base, words):
    path = folder / "base.toml"
    path.write_bytes(base if isinstance(base, bytes) else base.encode())
    assert_refused(sweep(), folder, ["s.toml", *words], "sweep: base scenario")


def test_a_study_over_the_memory_cap_is_refused(folder, monkeypatch):
    from imekf.sweep import size

    monkeypatch.setattr(size, "MAX_STUDY_MEMORY_BYTES", 1000)
    assert_refused(sweep(), folder, ["s.toml", "[axes] estimator.Rr", "MAX_STUDY_MEMORY_BYTES",
                                     "--allow-large"], "sweep: study size")


def test_a_study_over_the_disk_cap_is_refused(folder, monkeypatch):
    from imekf.sweep import size

    monkeypatch.setattr(size, "MAX_STUDY_DISK_BYTES", 1000)
    assert_refused(sweep(), folder, ["s.toml", "MAX_STUDY_DISK_BYTES", "--allow-large"],
                   "sweep: study size")


def test_a_limit_above_the_cap_is_refused(folder):
    (folder / "big.toml").write_text(changed("count = 2", "count = 1000000000"))
    assert_refused(sweep("--limit", "200000", study="big.toml"), folder,
                   ["big.toml", "[monte_carlo] count", "first 200,000 runs", "--allow-large"],
                   "sweep: study size")


@pytest.mark.parametrize("extra", [["--limit", "2"], ["--limit", "2", "--allow-large"]],
                         ids=["limit", "limit-allow-large"])
def test_a_study_over_the_cap_runs_its_first_runs_with_limit(folder, monkeypatch, extra):
    (folder / "big.toml").write_text(changed("count = 2", "count = 200000"))
    monkeypatch.chdir(folder)
    status, out, err = run_cli(sweep("--out", "run", *extra, study="big.toml"))
    assert status == 0 and err == "", err
    assert "finished 2/400000 runs" in out
    assert pq.read_table(folder / "run" / "results.parquet").column("run").to_pylist() == [0, 1]


# --------------------------------------------------------------------------- flags

FLAG_CASES = [
    ("limit-zero", ["--limit", "0"], ["--limit", "'0'"]),
    ("limit-negative", ["--limit", "-1"], ["--limit"]),
    ("limit-word", ["--limit", "x"], ["--limit", "'x'"]),
    ("limit-fraction", ["--limit", "1.5"], ["--limit", "'1.5'"]),
    ("chunk-zero", ["--chunk", "0"], ["--chunk", "'0'"]),
    ("chunk-negative", ["--chunk", "-1"], ["--chunk"]),
    ("workers-word", ["--workers", "x"], ["--workers", "'x'"]),
    ("workers-zero", ["--workers", "0"], ["--workers", "'0'"]),
    ("mode-bad", ["--mode", "bad"], ["--mode", "'bad'"]),
    ("unknown-flag", ["--colour"], ["--colour"]),
    ("scheduler-word", ["--scheduler", "foo"], ["--scheduler 'foo'", "SCHEME://"]),
    ("scheduler-empty", ["--scheduler", ""], ["--scheduler ''", "empty"]),
    ("scheduler-blank", ["--scheduler", " "], ["--scheduler ' '", "empty"]),
    ("scheduler-no-port", ["--scheduler", "tcp://10.0.0.5"], ["--scheduler", "no port"]),
    ("scheduler-no-host", ["--scheduler", "tcp://:8786"], ["--scheduler", "no host"]),
    ("scheduler-port-zero", ["--scheduler", "tcp://h:0"], ["--scheduler", "port '0'"]),
    ("scheduler-port-big", ["--scheduler", "tcp://h:70000"], ["--scheduler", "port '70000'"]),
    ("scheduler-port-word", ["--scheduler", "tcp://h:http"], ["--scheduler", "port 'http'"]),
    ("scheduler-http", ["--scheduler", "http://h:8786"], ["--scheduler", "'http'"]),
    ("scheduler-no-scheme", ["--scheduler", "10.0.0.5:8786"], ["--scheduler", "SCHEME://"]),
    ("scheduler-space", ["--scheduler", "tcp://a b:1"], ["--scheduler", "spaces"]),
    ("scheduler-path", ["--scheduler", "tcp://h:1/x"], ["--scheduler", "port '1/x'"]),
    ("scheduler-bad-host", ["--scheduler", "tcp://h@x:1"], ["--scheduler", "host"]),
    ("scheduler-inproc", ["--scheduler", "inproc://x"], ["--scheduler", "inproc"]),
    ("scheduler-ipv6-open", ["--scheduler", "tcp://[::1:8786"], ["--scheduler", "no port"]),
]


@pytest.mark.parametrize(("extra", "words"), [c[1:] for c in FLAG_CASES],
                         ids=[c[0] for c in FLAG_CASES])
def test_bad_flag(folder, extra, words):
    assert_refused(sweep(*extra, "--out", "never"), folder, words, "flags: sweep")


def test_no_study_given(folder):
    assert_refused(["sweep"], folder, ["study", "--list"], "flags: sweep")


@pytest.mark.parametrize("scheme", ["tcp", "tls"],
                         ids=["tcp-nobody-listens", "tls-without-certificates"])
def test_an_unreachable_scheduler_leaves_no_client_behind(folder, monkeypatch, scheme):
    # the Client a failed connect leaves half made would, once garbage collected, wait
    # for the scheduler and print "Exception ignored in Client.__del__" with a traceback
    distributed = pytest.importorskip("distributed")
    from imekf.sweep import execute

    monkeypatch.setattr(execute, "CONNECT_TIMEOUT", 0.5)
    unraisable = []
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"{scheme}://127.0.0.1:{port}"
    gc.collect()
    gc.disable()  # as at the exit of the command: the collector may not run before it
    try:
        assert_refused(sweep("--scheduler", address, "--out", "never"), folder,
                       [f"scheduler {address}", "cannot connect"], "flags: sweep")
        left = [o.status for o in gc.get_objects() if isinstance(o, distributed.Client)]
    finally:
        gc.enable()
    assert set(left) <= {"closed"}, left  # closing one then returns at once, quietly
    gc.collect()
    assert not unraisable


# --------------------------------------------------------------------------- output paths

PATH_CASES = [
    ("the-study-file", ["--out", "s.toml"], ["--out s.toml", "existing file"]),
    ("the-base-scenario", ["--out", "base.toml"], ["--out base.toml", "existing file"]),
    ("a-file", ["--out", "old.csv"], ["--out old.csv", "existing file"]),
    ("under-a-file", ["--out", "old.csv/run"], ["old.csv", "is a file"]),
    ("deep-under-a-file", ["--out", "old.csv/a/b"], ["old.csv", "is a file"]),
    ("empty", ["--out", ""], ["--out", "empty"]),
    ("blank", ["--out", "  "], ["--out", "empty"]),
    ("name-too-long", ["--out", "sub/" + LONG], ["--out", "bytes long"]),
    ("foreign-folder", ["--out", "busy"], ["busy", "not empty"]),
    ("foreign-folder-resume", ["--out", "busy", "--resume"], ["busy", "not empty"]),
    ("the-inputs-folder", ["--out", "."], [".", "not empty"]),
    ("parent-of-inputs", ["--out", "sub/.."], ["sub/..", "not empty"]),
]


@pytest.mark.parametrize(("extra", "words"), [c[1:] for c in PATH_CASES],
                         ids=[c[0] for c in PATH_CASES])
def test_bad_output_folder(folder, extra, words):
    assert_refused(sweep(*extra), folder, words, "paths: sweep --out")


def test_out_is_the_log_of_a_log_study(folder):
    assert_refused(sweep("--out", "log.csv", study="ls.toml"), folder,
                   ["--out log.csv", "existing file"], "paths: sweep --out")


def test_out_folder_whose_table_is_the_input_log(folder):
    (folder / "run").mkdir()
    shutil.copy(folder / "log.csv", folder / "run" / "results.parquet")  # a log, oddly named
    (folder / "lr.toml").write_text(LOG_STUDY.replace('"log.csv"', '"run/results.parquet"'))
    assert_refused(sweep("--out", "run", study="lr.toml"), folder,
                   ["--out run", "results.parquet", "input"], "paths: sweep --out")


def test_out_folder_whose_summary_is_the_motor(folder):
    (folder / "run").mkdir()
    (folder / "run" / "summary.json").write_text(MOTOR_TOML)  # a motor file, oddly named
    (folder / "lm.toml").write_text(LOG_STUDY.replace('"m.toml"', '"run/summary.json"'))
    assert_refused(sweep("--out", "run", study="lm.toml"), folder,
                   ["--out run", "summary.json", "input"], "paths: sweep --out")


def test_out_through_a_link_to_the_study_file(folder):
    (folder / "link").symlink_to("s.toml")
    assert_refused(sweep("--out", "link"), folder, ["--out link", "existing file"],
                   "paths: sweep --out")


def test_default_out_name_is_checked_too(folder):
    (folder / "imekf-sweep-t").write_text("a file where the default folder would go")
    assert_refused(sweep(), folder, ["--out imekf-sweep-t", "existing file"],
                   "paths: sweep --out")


# --------------------------------------------------------------------------- resume

@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished study's folder (4 runs, one part each) and its table, made once."""
    root = tmp_path_factory.mktemp("finished")
    (root / "base.toml").write_text(BASE)
    (root / "s.toml").write_text(STUDY)
    status, out, err = run_cli(sweep("--out", "done", "--chunk", "1"), root)
    assert status == 0, err
    return root, pq.read_table(root / "done" / "results.parquet")


def copy_finished(finished, folder: Path) -> Path:
    root, _ = finished
    shutil.copytree(root / "done", folder / "done")
    return folder / "done"


def part_names(out: Path) -> list[str]:
    return sorted(p.name for p in (out / "parts").iterdir())


def assert_complete(out: Path, reference) -> None:
    """The folder holds the whole study, as in one go, and nothing half-written."""
    table = pq.read_table(out / "results.parquet")
    assert table.equals(reference.replace_schema_metadata(table.schema.metadata))
    assert not [p for p in out.rglob("*") if ".tmp-" in p.name]


@pytest.mark.parametrize("damage", [
    lambda data: b"garbage\n",
    lambda data: data[: len(data) // 2],
    lambda data: b"",
    lambda data: data[4:],
], ids=["garbage", "truncated", "empty", "headless"])
def test_resume_reruns_an_unreadable_part_and_says_so(folder, finished, damage, monkeypatch):
    out = copy_finished(finished, folder)
    part = out / "parts" / "runs-0000002-0000002.parquet"
    part.write_bytes(damage(part.read_bytes()))
    monkeypatch.chdir(folder)
    status, stdout, err = run_cli(sweep("--out", "done", "--resume"))
    assert status == 0, err
    lines = error_lines(err)
    assert lines == [f"note: done/parts/{part.name}: unreadable "
                     f"({lines[0].split('(', 1)[1].split(')')[0]}); removed, its runs are run "
                     "again"], err
    assert "this call: 1 runs" in stdout
    assert_complete(out, finished[1])


def test_resume_refuses_a_part_of_another_study(folder, finished):
    out = copy_finished(finished, folder)
    other = pq.read_table(out / "parts" / "runs-0000001-0000001.parquet")
    other = other.replace_schema_metadata({b"imekf.study_hash": b"0123456789abcdef"})
    pq.write_table(other, out / "parts" / "runs-0000001-0000001.parquet")
    (out / "parts" / "runs-0000002-0000002.parquet").write_bytes(b"garbage")  # kept as it is
    assert_refused(sweep("--out", "done", "--resume"), folder,
                   ["runs-0000001-0000001.parquet", "another study"], "sweep: resume")


@pytest.mark.parametrize(("edit", "extra", "words"), [
    (lambda s: s.replace("seed = 3", "seed = 4"), ["--resume"], ["another study", "hash"]),
    (lambda s: s, [], ["done", "use --resume"]),
], ids=["another-study", "without-resume"])
def test_resume_refuses_another_study_s_folder(folder, finished, edit, extra, words):
    copy_finished(finished, folder)
    (folder / "s.toml").write_text(edit(STUDY))
    assert_refused(sweep("--out", "done", *extra), folder, words, "sweep: resume")


@pytest.mark.parametrize("record", [b"{not json", b"", b'{"name": "t"}', b"[1, 2]"],
                         ids=["garbage", "empty", "no-hash", "a-list"])
def test_resume_refuses_an_unreadable_study_record(folder, finished, record):
    out = copy_finished(finished, folder)
    (out / "study.json").write_bytes(record)
    assert_refused(sweep("--out", "done", "--resume"), folder,
                   ["study.json", "unreadable study record"], "sweep: resume")


def test_resume_refuses_a_parts_file(folder, finished):
    out = copy_finished(finished, folder)
    shutil.rmtree(out / "parts")
    (out / "parts").write_text("not a folder")
    assert_refused(sweep("--out", "done", "--resume"), folder, ["parts", "not a folder"],
                   "sweep: resume")


def test_a_killed_writer_s_temporary_does_not_make_a_folder_foreign(folder, finished,
                                                                     monkeypatch):
    (folder / "fresh").mkdir()
    (folder / "fresh" / ".study.tmp-999999999-0123abcd.json").write_text("{")  # no such pid
    monkeypatch.chdir(folder)
    status, _, err = run_cli(sweep("--out", "fresh", "--chunk", "1"))
    assert status == 0, err
    assert_complete(folder / "fresh", finished[1])


# --------------------------------------------------------------------------- a full disk

ENOSPC_TEXT = "Error writing bytes to file. Detail: [errno 28] No space left on device"


def fail_nth(monkeypatch, owner, name: str, n: int, when=lambda *a, **k: True):
    """Make the ``n``-th call of ``owner.name`` that ``when`` selects raise ENOSPC as
    pyarrow reports it (no file name); return the list of calls so far."""
    real = getattr(owner, name)
    calls = []

    def faulty(*args, **kwargs):
        if when(*args, **kwargs):
            calls.append(args)
            if len(calls) == n:
                raise OSError(ENOSPC_TEXT)
        return real(*args, **kwargs)

    monkeypatch.setattr(owner, name, faulty)
    return calls


def no_space_for(path_part: str):
    """``Path.write_bytes`` of a temporary whose name holds ``path_part`` fails as the
    operating system does (ENOSPC naming the temporary)."""
    real = Path.write_bytes

    def write_bytes(self, data):
        if path_part in self.name and ".tmp-" in self.name:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return real(self, data)

    return write_bytes


def assert_resumable(folder: Path, out: str, finished, *extra: str) -> None:
    assert not [p for p in folder.rglob("*") if ".tmp-" in p.name]
    status, _, err = run_cli(sweep("--out", out, "--resume", "--chunk", "1", *extra))
    assert status == 0, err
    assert_complete(folder / out, finished[1])


def test_disk_full_creating_the_folder_leaves_nothing(folder, finished, monkeypatch):
    monkeypatch.chdir(folder)
    before = snapshot(folder)
    with monkeypatch.context() as m:
        m.setattr(Path, "write_bytes", no_space_for(".study"))
        status, _, err = run_cli(sweep("--out", "new/run"))
    assert status == 2
    assert err.splitlines() == [f"error: new/run/{err.split('new/run/')[1].split(':')[0]}: "
                                "cannot write (No space left on device)"], err
    assert "study.toml" in err or "study.json" in err
    assert snapshot(folder) == before  # not even the folders new/ and new/run/
    assert_resumable(folder, "new/run", finished)


def test_disk_full_writing_a_part_keeps_the_others(folder, finished, monkeypatch):
    import pyarrow.parquet

    monkeypatch.chdir(folder)
    with monkeypatch.context() as m:
        fail_nth(m, pyarrow.parquet, "write_table", 3)
        status, _, err = run_cli(sweep("--out", "run", "--chunk", "1", "--workers", "1"))
    assert status == 2
    assert err == ("error: run/parts/runs-0000002-0000002.parquet: cannot write "
                   "(No space left on device)\n"), err
    assert part_names(folder / "run") == ["runs-0000000-0000000.parquet",
                                          "runs-0000001-0000001.parquet"]
    assert (folder / "run" / "study.json").exists()
    assert_resumable(folder, "run", finished)


def test_disk_full_writing_the_table_keeps_every_part(folder, finished, monkeypatch):
    import pyarrow.parquet

    monkeypatch.chdir(folder)
    with monkeypatch.context() as m:
        fail_nth(m, pyarrow.parquet, "write_table", 1,
                 when=lambda table, where, **k: "results" in str(where))
        status, _, err = run_cli(sweep("--out", "run", "--chunk", "1"))
    assert status == 2
    assert err == "error: run/results.parquet: cannot write (No space left on device)\n", err
    assert len(part_names(folder / "run")) == 4
    assert not (folder / "run" / "results.parquet").exists()
    assert_resumable(folder, "run", finished)


@pytest.mark.parametrize(("what", "name"), [("summary", "summary.json"),
                                             ("figure", "stability.png")])
def test_disk_full_writing_summary_or_figures_leaves_neither(folder, finished, monkeypatch,
                                                             what, name):
    monkeypatch.chdir(folder)
    with monkeypatch.context() as m:
        if what == "summary":
            m.setattr(Path, "write_bytes", no_space_for(".summary"))
        else:
            from matplotlib.figure import Figure

            fail_nth(m, Figure, "savefig", 1, when=lambda fig, path, **k: "stability" in str(path))
        status, _, err = run_cli(["sweep", "s.toml", "--out", "run", "--no-progress",
                                  "--chunk", "1"])
    assert status == 2
    assert err.startswith("error: run/") and err.count("\n") == 1, err
    assert f"{name}: cannot write (No space left on device)" in err
    assert not (folder / "run" / "summary.json").exists()
    assert not (folder / "run" / "figures").exists()  # all figures or none
    assert pq.read_table(folder / "run" / "results.parquet").num_rows == 4
    assert_resumable(folder, "run", finished)


SWEEP_WRITES = ["study.toml", "study.json", "runs-0000000-0000000", "runs-0000001-0000001",
                "runs-0000002-0000002", "runs-0000003-0000003", "results", "summary"]
"""The files a 4-run sweep (one run a chunk, one worker, no figures) writes, in order."""


@pytest.mark.parametrize("nth", range(1, len(SWEEP_WRITES) + 1),
                         ids=[f"at-{name}" for name in SWEEP_WRITES])
def test_disk_full_at_any_write_names_it_and_the_folder_resumes(folder, finished, monkeypatch,
                                                                nth):
    from contract_check import fail_at_write

    monkeypatch.chdir(folder)
    with monkeypatch.context() as m:
        flushed = fail_at_write(m, nth, OSError(errno.ENOSPC, "No space left on device"))
        status, _, err = run_cli(sweep("--out", "run", "--chunk", "1", "--workers", "1"))
    lines = error_lines(err)
    assert status == 2 and len(lines) == 1 and "Traceback" not in err, err
    stem = flushed[nth - 1].split(".tmp-")[0].lstrip(".")  # (then the table, best effort)
    assert SWEEP_WRITES[nth - 1].startswith(stem), flushed
    assert lines[0].startswith("error: run/") and stem in lines[0], err
    assert lines[0].endswith("cannot write (No space left on device)"), err
    run = folder / "run"
    assert (run / "study.json").exists() == (nth > 2)  # the folder is made whole or not at all
    assert run.exists() == (nth > 2)
    assert_resumable(folder, "run", finished)


def test_a_page_that_cannot_be_written_keeps_the_results(folder, monkeypatch):
    """The page comes after the table, the summary and the figures: a full disk there is
    one error line that says they stand and how to build the page."""
    from contract_check import fail_at_write

    monkeypatch.chdir(folder)
    with monkeypatch.context() as m:
        fail_at_write(m, len(SWEEP_WRITES) + 1, OSError(errno.ENOSPC, "No space left"))
        status, _, err = run_cli(sweep("--out", "run", "--chunk", "1", "--workers", "1"))
    lines = error_lines(err)
    assert status == 2 and len(lines) == 1, err
    assert "run/report.html" in lines[0] and "imekf report run" in lines[0], lines[0]
    assert (folder / "run" / "summary.json").is_file()
    assert not (folder / "run" / "report.html").exists()
    assert pq.read_table(folder / "run" / "results.parquet").num_rows == 4


def test_the_page_is_written_last_and_no_html_skips_it(folder, finished):
    assert (finished[0] / "done" / "report.html").stat().st_size > 1e6
    status, out, err = run_cli(sweep("--out", "run", "--no-html"), folder)
    assert status == 0, err
    assert (folder / "run" / "summary.json").is_file()
    assert not (folder / "run" / "report.html").exists() and "page:" not in out


def test_a_page_path_that_is_a_folder_is_refused_before_the_runs(folder, finished):
    done = copy_finished(finished, folder)
    (done / "report.html").unlink()
    (done / "report.html").mkdir()
    assert_refused(sweep("--out", "done", "--resume"), folder,
                   ["--out done", "report.html", "folder"], "paths: sweep --out")


@pytest.mark.parametrize(("nth", "signal", "status"), [
    (1, KeyboardInterrupt, 130), (4, KeyboardInterrupt, 130), (2, Terminated, 143),
    (7, Terminated, 143),
], ids=["sigint-creating", "sigint-at-a-part", "sigterm-creating", "sigterm-at-the-table"])
def test_a_signal_at_a_write_keeps_what_is_finished(folder, finished, monkeypatch, nth,
                                                    signal, status):
    from contract_check import fail_at_write

    monkeypatch.chdir(folder)
    with monkeypatch.context() as m:
        fail_at_write(m, nth, signal())
        code, _, err = run_cli(sweep("--out", "run", "--chunk", "1", "--workers", "1"))
    assert code == status and err.count("\n") == 1 and err.startswith("error: "), err
    assert (folder / "run").exists() == (nth > 2)
    if nth > 2:
        assert len(part_names(folder / "run")) == min(nth - 3, 4)
    assert_resumable(folder, "run", finished)


# --------------------------------------------------------------------------- interruption

@pytest.mark.parametrize(("signal", "status", "line"), [
    (KeyboardInterrupt, 130, "error: interrupted"),
    (Terminated, 143, "error: terminated (SIGTERM)"),
], ids=["sigint", "sigterm"])
def test_interrupted_sweep_keeps_finished_chunks(folder, finished, monkeypatch, signal, status,
                                                 line):
    from imekf.sweep import execute

    real = execute.ResultFolder.write_part
    calls = []

    def write_then_stop(self, rows):  # inside the chunk's completion callback
        real(self, rows)
        calls.append(rows)
        if len(calls) == 2:
            raise signal()

    monkeypatch.chdir(folder)
    with monkeypatch.context() as m:
        m.setattr(execute.ResultFolder, "write_part", write_then_stop)
        code, stdout, err = run_cli(sweep("--out", "run", "--chunk", "1", "--workers", "1"))
    assert code == status
    assert err.startswith(line) and err.count("\n") == 1 and "Traceback" not in err, err
    assert "interrupted: 2 finished runs kept" in stdout and "--resume" in stdout
    assert part_names(folder / "run") == ["runs-0000000-0000000.parquet",
                                          "runs-0000001-0000001.parquet"]
    assert pq.read_table(folder / "run" / "results.parquet").num_rows == 2
    assert_resumable(folder, "run", finished)
