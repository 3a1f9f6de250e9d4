"""The pages run: every command and Python example of README.md and docs/*.md is executed
here, in a temporary folder, and must exit 0; the numbers the pages quote from a
command's output are checked against that output.

``COMMANDS`` says how each command of the pages is run, one entry per command as the
page writes it: as written, or shortened where its full run is long (each shortening
stated in its ``why``), or not at all (``not_run``: why, and where it is tested
instead). ``PYTHON`` does the same for the Python blocks. A command or block added to a
page fails the first two tests until it has its entry, and an entry whose command left
the pages fails them too.

``QUOTES`` are the numbers the pages quote from what a command prints (timings aside):
each is found in its page's words and compared with the program's value, within the
rounding of both the page and the print, and for the closed-loop figures that the last
bits of another CPU move, within the band stated beside it.

A few runs measured on the full data (the tuning on scenarios, about two minutes; other
seeds and logs of the tuning) are marked ``slow`` and run with ``--run-slow``.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from doc_pages import (
    ROOT,
    doc_command_lines,
    doc_commands,
    python_blocks,
    run_python_block,
    working_in,
)

# ---------------------------------------------------------------------------------------
# How each command of the pages is run


@dataclass(frozen=True)
class Run:
    """How a page's command is run here.

    Attributes
    ----------
    args : tuple of str
        The command lines run, in order; empty: the page's command as written.
    why : str
        How ``args`` differ from the page's command, and why (given whenever they do).
    inputs : tuple of str
        Files the page takes as there (made by :data:`INPUTS`).
    needs : tuple of str
        Page commands whose files it reads: run first, their files copied in.
    makes : tuple of str
        Files the page says the command writes.
    not_run : str
        Why it is not run here, and where it is tested instead.
    """

    args: tuple[str, ...] = ()
    why: str = ""
    inputs: tuple[str, ...] = ()
    needs: tuple[str, ...] = ()
    makes: tuple[str, ...] = ()
    not_run: str = ""


TUNE_SHORT = "--budget 16 --population 8"
TUNE_WHY = "2 generations of 8 candidates instead of 50 of 32 (the budget: docs/tune.md)"
SCENARIO_TUNE = ("imekf tune --scenarios load-step,low-speed,reversal --out tuned-sc "
                 "--budget 4 --population 4 --validate zero-frequency")
SCENARIO_TUNE_WHY = ("one generation of 4 candidates, validated on one held-out scenario: "
                     "the full run (about two minutes) is the slow test below")
SHORT_COMPARE = "imekf compare --scenarios load-step low-speed --duration 0.3"
COMPARE_WHY = ("two scenarios cut to 0.3 s: every scenario with every estimator runs in "
               "tests/cli/test_cli_compare.py (cut to 0.8 s)")
LOGS = ("dc.csv", "single-axis.csv", "no-load.csv")
BENCHMARK = "a measurement script, run on demand (README.md): not a test"
CLUSTER = ("needs a Dask cluster at that address: tests/sweep/test_dask_cluster.py starts "
           "one and runs `imekf sweep --scheduler` on it")
IDENTIFY = ("imekf identify dc.csv single-axis.csv no-load.csv --out my-motor.toml "
            "--rated my-nameplate.toml")
TUNE_40K = "imekf tune --log /tmp/imekf-tune-40k.csv --motor motulator-2.2kw --out tuned"
TUNE_LOG_40K = "python benchmarks/tune_log.py /tmp/imekf-tune-40k.csv"
REPRODUCE = "imekf reproduce"
SWEEP_LIMIT = "imekf sweep detuning-rr-lm --out det --limit 20"
SWEEP_LIMIT_4 = "imekf sweep detuning-rr-lm --out det --limit 4"
TUNE_LOG = "imekf tune --log drive.csv --motor motulator-2.2kw --out tuned"
LOAD_STEP = "imekf simulate load-step"
SIL_COMPARE = "imekf compare --scenarios load-step reversal --estimators ekf ekf-c ekf-c32"
MODEL_EIGENVALUES = (
    "python -c import numpy as np; from imekf.motor.motor_file import load_motor; from "
    "imekf.estimators.reference import continuous_matrices as c; ev = "
    "np.linalg.eigvals(c(load_motor('paper-2.2kw'), 2 * np.pi * 50)[0]); print(ev, (-2 * "
    "ev.real / abs(ev)**2).min())")
MOTORS_1470 = (
    "python -c from imekf.motor.motor_file import load_motor; from "
    "imekf.motor.steady_state import operating_point_at_speed as op; m = "
    "load_motor('paper-2.2kw'); [print(n, op(m, n).stator_current_rms, op(m, n).torque, "
    "op(m, n).power_factor) for n in (1440, 1470)]")

COMMANDS: dict[str, Run] = {
    # README.md, "What it does"
    REPRODUCE: Run(makes=("imekf-reproduce/report.html", "imekf-reproduce/metrics.json")),
    "imekf motor paper-2.2kw": Run(),
    "imekf motor motulator-2.2kw --plot ts.png": Run(makes=("ts.png",)),
    "imekf estimate log.csv --motor motulator-2.2kw --out est.csv --plot est.png": Run(
        inputs=("log.csv",), makes=("est.csv", "est.png")),
    "imekf estimate log.csv --motor motulator-2.2kw --estimator ekf-load --out est.csv": Run(
        inputs=("log.csv",), makes=("est.csv",)),
    LOAD_STEP: Run(makes=("imekf-load-step/report.html",)),
    "imekf simulate realism-compensated --estimator mras": Run(),
    "imekf simulate hot-motor-estimated --estimator ekf-rs-rr": Run(),
    "imekf compare": Run((SHORT_COMPARE,), COMPARE_WHY, makes=("imekf-compare/report.html",)),
    "imekf compare --scenarios saturation --estimators ekf ekf-sat": Run(),
    "imekf report imekf-reproduce": Run(needs=(REPRODUCE,)),
    # docs/export-c.md, "Software in the loop"
    "imekf simulate load-step --estimator ekf-c": Run(makes=("imekf-load-step/report.html",)),
    SIL_COMPARE: Run((f"{SIL_COMPARE} --duration 0.5",),
                     "cut to 0.5 s: the C's rows against the kernel's over whole runs are "
                     "tests/export/test_sil.py and benchmarks/bench_sil.py"),
    "imekf export-c --motor motulator-2.2kw --out ekf-c": Run(
        makes=tuple(f"ekf-c/{name}" for name in ("imekf_ekf.h", "imekf_ekf.c", "main.c",
                                                 "Makefile"))),
    "imekf identify dc.csv single-axis.csv no-load.csv --out my-motor.toml --rated NAMEPLATE":
        Run((IDENTIFY,), "NAMEPLATE: a motor file with a nameplate (the paper preset's file, "
            "as the logs are of that motor)", inputs=(*LOGS, "my-nameplate.toml"),
            makes=("my-motor.toml", "my-motor.html", "my-motor-fits.json",
                   "my-motor-fits.parquet")),
    "imekf sweep detuning-rr-lm --out det": Run(
        ("imekf sweep detuning-rr-lm --out det --limit 2",), "2 of its 507 runs",
        makes=("det/results.parquet",)),
    "imekf sweep STUDY --scheduler tcp://host:8786": Run(not_run=CLUSTER),
    TUNE_LOG: Run((f"{TUNE_LOG} {TUNE_SHORT}",), TUNE_WHY, inputs=("drive.csv",),
                  makes=tuple(f"tuned/{name}" for name in (
                      "ekf.toml", "validation.csv", "convergence.png", "history.csv",
                      "summary.json", "report.html"))),
    "python -m pytest -q": Run(not_run="the suite itself"),
    "python docs/build.py": Run(not_run="the documentation site, minutes: CI's site step "
                                "(.ci/run), whose pages tests/docs/test_site.py opens"),
    # docs/cli-contract.md
    "python -m pytest -q tests/cli -k contract -p contract_count": Run(
        not_run="part of this suite (tests/cli), counted there"),
    # docs/compare.md
    "imekf compare --scenarios hot-motor low-speed --estimators ekf ekf-rr mras": Run(
        ("imekf compare --scenarios hot-motor low-speed --estimators ekf ekf-rr mras "
         "--duration 0.5",), "cut to 0.5 s"),
    "imekf compare --duration 1.0": Run((SHORT_COMPARE,), COMPARE_WHY),
    "imekf compare --scenarios saturation --no-html": Run(),
    "imekf compare --scenarios saturation --estimators ekf ekf-sat --out sat": Run(
        makes=("sat/saturation.png",)),
    "python benchmarks/warm_motor.py --figure warm-motor.png": Run(not_run=BENCHMARK),
    "python benchmarks/real_world_identify.py": Run(
        not_run="it rewrites the shipped motor files: tests/scenarios/"
        "test_real_world_scenario.py runs it into a folder of its own and compares"),
    "imekf compare --estimators recommended": Run(
        ("imekf compare --estimators recommended --duration 0.5",), "cut to 0.5 s"),
    "imekf simulate real-world": Run(makes=("imekf-real-world/metrics.json",)),
    "python benchmarks/peer_cases.py --estimators recommended": Run(not_run=BENCHMARK),
    # docs/drive.md
    "python benchmarks/bench_drive.py": Run(not_run=BENCHMARK),
    "python benchmarks/inverter_errors.py": Run(not_run=BENCHMARK),
    "imekf simulate my-scenario.toml --out run": Run(inputs=("my-scenario.toml",),
                                                     makes=("run/report.html",)),
    "imekf simulate reversal --sensored": Run(),
    "imekf simulate realism --estimator mras --inverter averaged": Run(),
    # docs/estimator.md
    "python benchmarks/accuracy_discretization.py": Run(not_run=BENCHMARK),
    "imekf estimate log.csv --motor motulator-2.2kw --out est.csv --plot est.png "
    "[--config EKF.toml] [--sample-period 1e-4] [--voltage-timing applied-until] "
    "[--time-unit auto|s|ms|us|ns] [--log-format FORMAT.toml] [--dead-time S] "
    "[--time-tolerance REL]": Run(
        ("imekf estimate log.csv --motor motulator-2.2kw --out est.csv --plot est.png "
         "--config EKF.toml --sample-period 1e-4 --voltage-timing applied-until "
         "--time-unit s --time-tolerance 1e-3",),
        "a synopsis: each optional flag a log of voltages takes given once (--log-format "
        "and --dead-time, for a log of duty cycles: tests/cli/test_cli_estimate_formats.py)",
        inputs=("log.csv", "EKF.toml")),
    "python benchmarks/bench_estimate.py --rows 1250000,6000000": Run(not_run=BENCHMARK),
    # docs/export-c.md
    "imekf export-c --motor my-motor.toml --config ekf.toml --precision float64 "
    "--discretization euler --out ekf-c": Run(inputs=("my-motor.toml", "ekf.toml")),
    "imekf export-c --motor motulator-2.2kw --precision float32 --discretization zoh "
    "--out c": Run(),
    # docs/identify.md
    IDENTIFY: Run(inputs=(*LOGS, "my-nameplate.toml"), makes=("my-motor.toml",
                                                                "my-motor.html")),
    "imekf report my-motor.toml": Run(needs=(IDENTIFY,)),
    "imekf motor my-motor.toml": Run(needs=(IDENTIFY,)),
    "imekf estimate log.csv --motor my-motor.toml --out est.csv": Run(
        inputs=("log.csv",), needs=(IDENTIFY,)),
    # docs/model.md, docs/motors.md
    MODEL_EIGENVALUES: Run(),
    MOTORS_1470: Run(),
    "imekf motor NAME": Run(
        tuple(f"imekf motor {name}" for name in ("paper-2.2kw", "motulator-2.2kw",
                                                 "motulator-2.2kw-saturated", "simscape-4kw")),
        "NAME: each shipped preset"),
    "python benchmarks/saturation_curve.py": Run(not_run=BENCHMARK),
    # docs/performance.md
    "python benchmarks/run_all.py --json benchmarks-result.json": Run(not_run=BENCHMARK),
    "python benchmarks/bench_first_run.py": Run(not_run=BENCHMARK),
    "python benchmarks/bench_ekf.py --clock cpu --no-batch --json bench.json": Run(
        not_run=BENCHMARK),
    "python benchmarks/bench_log_io.py /tmp/logs/log-1250000.csv --repeat 3 --rounds 2": Run(
        not_run=BENCHMARK),
    "python -X importtime -c from imekf.cli.main import main; main(['motor', "
    "'motulator-2.2kw'])": Run(),
    # docs/reports.md
    "imekf report RUN_DIR": Run(("imekf report imekf-reproduce",),
                                "RUN_DIR: the folder of imekf reproduce", needs=(REPRODUCE,)),
    "imekf report RUN_DIR --max-points 40000": Run(
        ("imekf report imekf-reproduce --max-points 40000",),
        "RUN_DIR: the folder of imekf reproduce", needs=(REPRODUCE,)),
    SWEEP_LIMIT_4: Run(makes=("det/report.html", "det/results.parquet")),
    # docs/sweep.md
    "imekf sweep --list": Run(),
    SWEEP_LIMIT: Run(("imekf sweep detuning-rr-lm --out det --limit 2",), "2 runs, not 20"),
    "imekf sweep detuning-rr-lm --out det --resume": Run(
        ("imekf sweep detuning-rr-lm --out det --resume --limit 4",),
        "continued to 4 runs, not all 507", needs=(SWEEP_LIMIT,)),
    "imekf sweep noise-monte-carlo --scheduler tcp://10.0.0.5:8786": Run(not_run=CLUSTER),
    "imekf sweep detuning-rr-lm --out det --scheduler tcp://10.0.0.5:8786": Run(
        not_run=CLUSTER),
    # docs/testing.md
    "python benchmarks/mutation.py": Run(not_run=BENCHMARK + " (hours)"),
    "python benchmarks/mutation.py --report --survivors": Run(
        not_run="reads the results of a mutation run"),
    # docs/tune.md
    "imekf tune --scenarios load-step,low-speed,reversal --out tuned-sc --budget 640": Run(
        (SCENARIO_TUNE,), SCENARIO_TUNE_WHY),
    "imekf tune --log drive.csv --motor M --objective weighted --weights 1,0.2 --budget 800":
        Run(("imekf tune --log drive.csv --motor motulator-2.2kw --objective weighted "
             f"--weights 1,0.2 {TUNE_SHORT}",), f"M: motulator-2.2kw; {TUNE_WHY}",
            inputs=("drive.csv",)),
    "imekf tune --log drive.csv --motor M --config start.toml --time-limit 30 --seed 4": Run(
        ("imekf tune --log drive.csv --motor motulator-2.2kw --config start.toml "
         f"--time-limit 30 --seed 4 {TUNE_SHORT}",), f"M: motulator-2.2kw; {TUNE_WHY}",
        inputs=("drive.csv", "start.toml")),
    "imekf estimate other.csv --motor M --config tuned/ekf.toml --out est.csv": Run(
        ("imekf estimate other.csv --motor motulator-2.2kw --config tuned/ekf.toml "
         "--out est.csv",), "M: motulator-2.2kw", inputs=("other.csv",), needs=(TUNE_LOG,)),
    TUNE_LOG_40K: Run(("python benchmarks/tune_log.py imekf-tune-40k.csv",),
                      "the log in the test's folder, not in /tmp",
                      makes=("imekf-tune-40k.csv",)),
    TUNE_40K: Run(("imekf tune --log imekf-tune-40k.csv --motor motulator-2.2kw --out tuned",),
                  "the log in the test's folder, not in /tmp", needs=(TUNE_LOG_40K,)),
    "imekf tune --scenarios load-step,low-speed,reversal --population 32 --budget 640 "
    "--out tuned-sc": Run((SCENARIO_TUNE,), SCENARIO_TUNE_WHY),
    "python benchmarks/bench_tune.py --repeat 3": Run(not_run=BENCHMARK),
    "python benchmarks/bench_tune.py --repeat 2 --cold": Run(not_run=BENCHMARK),
}
"""Every command of the pages (``imekf ...`` and ``python ...``), as the page writes it
(its words joined by one space), and how it is run here."""


def _export(precision: str, discretization: str) -> str:
    return (f"imekf export-c --motor motulator-2.2kw --precision {precision} "
            f"--discretization {discretization} --out c")


NOT_ON_A_PAGE = {
    _export(p, d): Run() for p in ("float32", "float64") for d in ("zoh", "euler")
    if (p, d) != ("float32", "zoh")}
"""Commands a page names without writing them out: export-c.md's "(and the same with
``float64``, ``euler``)"; run for the numbers the page quotes from them."""
COMMANDS.update(NOT_ON_A_PAGE)



@dataclass(frozen=True)
class PythonRun:
    """How a page's Python block is run here: ``changes`` (as printed, as run) with
    ``why``; ``inputs`` as :attr:`Run.inputs`; ``fixture``: run by that fixture instead."""

    changes: tuple[tuple[str, str], ...] = ()
    why: str = ""
    inputs: tuple[str, ...] = ()
    fixture: str = ""


def _pandas_missing() -> bool:
    try:
        import pandas  # noqa: F401
    except ImportError:
        return True
    return False


PYTHON: dict[str, PythonRun] = {
    "README.md: from imekf import DriveConfig, EkfConfig, Profile, load_motor, run_ekf, "
    "simulate_drive": PythonRun(),
    "docs/identify.md: from imekf.motor.motor_file import load_motor": PythonRun(
        fixture="identification_logs"),
    "docs/sweep.md: from imekf.sweep import load_study, sweep": PythonRun(
        (("limit=20", "limit=2"), ("resume=True)", "resume=True, limit=4)"))
        + ((("frame = table.to_pandas()", "pass"),) if _pandas_missing() else ()),
        "2 runs, then 4 in the folder, not 20 and all 507"
        + ("; pandas is not installed here" if _pandas_missing() else "")),
    "docs/tune.md: from imekf.logs.reading import read_log": PythonRun(
        (("budget=1600", "budget=64"),), "2 generations of 32, not 50",
        inputs=("drive.csv",)),
}
"""Every Python block of the pages, by ``page: first line``, and how it is run here."""


def _python_key(block) -> str:
    return f"{block.doc}: {block.text.splitlines()[0]}"


# ---------------------------------------------------------------------------------------
# The files the pages take as there


def _drive_log(path: Path, seed: int, duration: float = 1.5) -> None:
    """A closed-loop log with measured speed (the tune and estimate format): start to
    900 rpm, a load step, then 600 rpm."""
    from dataclasses import replace

    from imekf.io.tables import write_table
    from imekf.scenarios.scenario import run_scenario
    from imekf.scenarios.scenario_file import load_scenario
    from imekf.simulation.profiles import Profile

    base = load_scenario("load-step")
    scenario = replace(
        base, duration=duration, steady_window=0.2,
        speed_reference=Profile(times=(0.0, 0.1, 0.5, 1.1, 1.3),
                                values=(0.0, 0.0, 900.0, 900.0, 600.0)),
        load_torque=Profile(times=(0.0, 0.7, 0.71),
                            values=(0.0, 0.0, 0.7 * base.motor.rated_torque)),
    ).with_drive(seed=seed)
    r = run_scenario(scenario)
    write_table(path, {"t": r.time, "u_alpha": r.applied_voltage[:, 0],
                       "u_beta": r.applied_voltage[:, 1], "i_alpha": r.sampled_current[:, 0],
                       "i_beta": r.sampled_current[:, 1], "speed_rpm": r.speed_rpm})


def _readme_motor_file(path: Path) -> None:
    """The motor file the README shows."""
    readme = (ROOT / "README.md").read_text()
    path.write_text(readme.split("```toml\n", 1)[1].split("```", 1)[0])


def _preset_file(name: str) -> Callable[[Path], None]:
    def copy(path: Path) -> None:
        from imekf.motor.motor_file import preset_path

        shutil.copy(preset_path(name), path)
    return copy


def _scenario_file(name: str) -> Callable[[Path], None]:
    def copy(path: Path) -> None:
        from imekf.scenarios.scenario_file import scenario_library_path

        shutil.copy(scenario_library_path(name), path)
    return copy


def _ekf_file(path: Path) -> None:
    path.write_text("[ekf]\nprocess_noise_speed_density = 2500.0  # (electrical rad/s)^2/s\n"
                    "measurement_noise = 0.0025  # A^2\n")


INPUTS: dict[str, Callable[[Path], None]] = {
    "log.csv": lambda path: _drive_log(path, seed=7),
    "drive.csv": lambda path: _drive_log(path, seed=5),
    "other.csv": lambda path: _drive_log(path, seed=11),
    "my-motor.toml": _readme_motor_file,
    "my-nameplate.toml": _preset_file("paper-2.2kw"),
    "my-scenario.toml": _scenario_file("load-step"),
    "ekf.toml": _ekf_file,
    "EKF.toml": _ekf_file,
    "start.toml": _ekf_file,
}
"""How each file a page takes as there is made (the identification logs come from
docs/identify.md's own Python: the ``identification_logs`` fixture)."""


# ---------------------------------------------------------------------------------------
# Running them


@dataclass(frozen=True)
class Ran:
    """A command run: its folder, exit status and what it printed."""

    folder: Path
    status: int
    out: str
    err: str


@dataclass
class Runner:
    """Runs the pages' commands and blocks once each (per process), in folders of their own."""

    base: Path
    logs: Path
    done: dict = field(default_factory=dict)

    def _inputs(self, folder: Path, names) -> None:
        for name in names:
            if name in LOGS:
                shutil.copy(self.logs / name, folder / name)
            else:
                cached = self.base / "inputs" / name
                if not cached.exists():
                    cached.parent.mkdir(exist_ok=True)
                    INPUTS[name](cached)
                shutil.copy(cached, folder / name)

    def run(self, command: str) -> Ran:
        """The run of a page's command (its :data:`COMMANDS` entry)."""
        spec = COMMANDS[command]
        assert not spec.not_run, command
        lines = spec.args or (doc_command_lines().get(command, command),)
        key = (lines, spec.inputs, spec.needs)
        if key not in self.done:
            folder = Path(tempfile.mkdtemp(prefix="run-", dir=self.base))
            for need in spec.needs:
                shutil.copytree(self.run(need).folder, folder, dirs_exist_ok=True)
            self._inputs(folder, spec.inputs)
            out, err, status = io.StringIO(), io.StringIO(), 0
            for line in lines:
                status = self._one(line, folder, out, err)
                if status != 0:
                    break
            self.done[key] = Ran(folder, status, out.getvalue(), err.getvalue())
        return self.done[key]

    @staticmethod
    def _one(line: str, folder: Path, out, err) -> int:
        words = shlex.split(line)
        if words[0] == "python":
            args = [str(ROOT / w) if w.startswith("benchmarks/") else w for w in words[1:]]
            done = subprocess.run([sys.executable, *args], cwd=folder, capture_output=True,
                                  text=True, timeout=600)
            out.write(done.stdout)
            err.write(done.stderr)
            return done.returncode
        assert words[0] == "imekf", line
        from imekf.cli.main import main

        with working_in(folder), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            try:
                return main(words[1:])
            except SystemExit as exc:  # argparse
                return int(exc.code or 0)

    def python(self, key: str) -> tuple[dict, str]:
        """The names and output of a page's Python block (its :data:`PYTHON` entry)."""
        if key not in self.done:
            spec = PYTHON[key]
            block = {_python_key(b): b for b in python_blocks().values()}[key]
            code = block.text
            for printed, run in spec.changes:
                assert printed in code, (key, printed)
                code = code.replace(printed, run)
            folder = Path(tempfile.mkdtemp(prefix="python-", dir=self.base))
            self._inputs(folder, spec.inputs)
            self.done[key] = run_python_block(code, folder, f"{block.doc}:{block.line}")
        return self.done[key]


@pytest.fixture(scope="module")
def runner(tmp_path_factory, identification_logs) -> Runner:
    return Runner(tmp_path_factory.mktemp("docs"), identification_logs)


# ---------------------------------------------------------------------------------------
# Every command and block has its entry, and runs


def test_every_command_of_the_pages_has_an_entry():
    found = doc_commands("imekf") | doc_commands("python")
    missing = {c: where for c, where in found.items() if c not in COMMANDS}
    assert not missing, f"commands of the pages without an entry in COMMANDS: {missing}"
    stale = {c for c in set(COMMANDS) - set(found) - set(NOT_ON_A_PAGE)
             if not c.startswith(SLOW_PREFIX)}
    assert not stale, f"entries of COMMANDS no page has (any more): {sorted(stale)}"


def test_every_python_block_of_the_pages_has_an_entry():
    found = {_python_key(b) for b in python_blocks().values()}
    assert found == set(PYTHON), (found - set(PYTHON), set(PYTHON) - found)


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_an_entry_says_how_it_differs_from_its_page(command):
    spec = COMMANDS[command]
    if spec.not_run:
        assert not spec.args
        return
    if spec.args and spec.args != (command,):
        assert spec.why, f"{command}: the test runs {spec.args} but does not say why"
    assert set(spec.inputs) <= set(INPUTS) | set(LOGS)
    assert all(need in COMMANDS and not COMMANDS[need].not_run for need in spec.needs)


RUN_HERE = sorted(c for c, spec in COMMANDS.items() if not spec.not_run)


@pytest.mark.parametrize("command", RUN_HERE)
def test_a_command_of_the_pages_runs(runner, command):
    ran = runner.run(command)
    assert ran.status == 0, f"{command}: exit {ran.status}\n{ran.err[-3000:]}"
    for name in COMMANDS[command].makes:
        assert (ran.folder / name).is_file(), f"{command}: the page says it writes {name}"


@pytest.mark.parametrize("key", sorted(k for k, spec in PYTHON.items() if not spec.fixture))
def test_a_python_block_of_the_pages_runs_and_prints_what_it_says(runner, key):
    """It runs, and each ``# prints: TEXT`` of its lines is a line of what it printed."""
    _, printed = runner.python(key)
    block = {_python_key(b): b for b in python_blocks().values()}[key]
    said = re.findall(r"# prints: (.*)$", block.text, re.M)
    lines = [line.strip() for line in printed.splitlines()]
    for text in said:
        assert text.strip() in lines, (text, printed)


# ---------------------------------------------------------------------------------------
# The numbers the pages quote


_NUMBER = r"([-+]?\d[\d,]*(?:\.\d+)?(?:e[-+]?\d+)?)"


def _half_unit(text: str) -> float:
    """Half the unit of the last digit of a number as written (``1.85``: 0.005,
    ``5.36e-4``: 5e-7, ``6,276``: 0.5)."""
    mantissa, _, exponent = text.replace(",", "").lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


@dataclass(frozen=True)
class Value:
    """A value of the program: ``value``, and ``rounding`` (half the unit of the last
    digit, in the value's unit) when it is read from a print."""

    value: float
    rounding: float = 0.0


def printed(command: str, pattern: str, *, scale: float = 1.0, python: bool = False):
    """The numbers ``pattern``'s groups match in what a page's command printed (or, with
    ``python``, its Python block), times ``scale``."""
    def read(runner: Runner) -> list[Value]:
        out = runner.python(command)[1] if python else runner.run(command).out
        found = re.search(pattern, out, re.M)
        assert found, f"{command} printed nothing that matches {pattern!r}:\n{out[-3000:]}"
        return [Value(float(g.replace(",", "")) * scale, _half_unit(g) * abs(scale))
                for g in found.groups()]
    return read


def computed(function: Callable[[Runner], tuple | float]):
    """Numbers the program computes (full precision)."""
    def read(runner: Runner) -> list[Value]:
        values = function(runner)
        values = values if isinstance(values, tuple) else (values,)
        return [Value(float(v)) for v in values]
    return read


@dataclass(frozen=True)
class Quote:
    """Numbers a page quotes from the program.

    Attributes
    ----------
    doc : str
        The page.
    words : str
        The page's words (whitespace as one space), each number quoted as ``{}``.
    values : callable
        ``values(runner)``: the program's numbers, in the order of the ``{}``.
    band : float
        How far the program's value may move beyond the rounding (a closed-loop figure
        that the last bits of another CPU's arithmetic move), in the value's unit.
    at_most : bool
        The page's number is a bound the program's value stays within.
    """

    doc: str
    words: str
    values: Callable[[Runner], list[Value]]
    band: float = 0.0
    at_most: bool = False

    def __str__(self) -> str:
        return f"{self.doc}: {self.words}"


def _page_numbers(quote: Quote) -> list[str]:
    text = " ".join((ROOT / quote.doc).read_text().split())
    pattern = re.escape(" ".join(quote.words.split())).replace(r"\{\}", _NUMBER)
    found = re.findall(pattern, text)
    assert len(found) == 1, f"{quote}: found {len(found)} times on the page"
    return list(found[0]) if isinstance(found[0], tuple) else [found[0]]


def _readme_example(runner: Runner) -> dict:
    return runner.python("README.md: from imekf import DriveConfig, EkfConfig, Profile, "
                         "load_motor, run_ekf, simulate_drive")[0]


def _readme_sensing(runner: Runner):
    return _readme_example(runner)["result"].config.sensing


def _adc_step(runner: Runner) -> float:
    sensing = _readme_sensing(runner)
    return 2 * sensing.adc_full_scale / 2**sensing.adc_bits


def _predicted_nis(runner: Runner) -> float:
    from imekf import EkfConfig

    noise = _readme_sensing(runner).current_noise
    return 2 * (noise**2 + _adc_step(runner) ** 2 / 12) / EkfConfig().measurement_noise


def _metrics(command: str, folder: str) -> Callable[[Runner], dict]:
    def read(runner: Runner) -> dict:
        path = runner.run(command).folder / folder / "metrics.json"
        return json.loads(path.read_text())["metrics"]
    return read


# the bands of `imekf reproduce`'s figures: about 3 standard deviations of their spread
# over ten seeds of the drive's noise (tests/cli/test_cli_reproduce.py says how measured)
RIPPLE, PHASE, FLUX, SPEED_RMS, SPEED_MAX = 0.06, 0.02, 0.015, 0.1, 2.5
REPRODUCED = {
    "ripple": r"flux magnitude ripple \(peak-peak / mean\)\s+(\S+) %",
    "phase": r"phase shift\s+(\S+) deg",
    "flux": r"flux estimation error \(RMS vector / \|psi\|\)\s+(\S+) %",
    "angle": r"flux angle error \(RMS\)\s+(\S+) deg",
    "rms_start": r"speed estimation error RMS, start-up\s+(\S+) rpm",
    "max_start": r"speed estimation error max, start-up\s+(\S+) rpm",
    "rms_steady": r"speed estimation error RMS, steady state\s+(\S+) rpm",
    "speed": r"steady-state speed \(true\)\s+(\S+) rpm",
}


def _motor(name: str, pattern: str, scale: float = 1.0):
    return printed(f"imekf motor {name}" if name == "paper-2.2kw" else "imekf motor NAME",
                   _motor_section(name) + pattern, scale=scale)


def _motor_section(name: str) -> str:
    # `imekf motor NAME` prints the four presets one after the other: from this one's
    # first line on
    return rf"^motor {re.escape(name)}\n(?:.*\n)*?.*?"


MOTORS_MD = "docs/motors.md"
EXPORT_MD = "docs/export-c.md"
TUNE_MD = "docs/tune.md"


_F32_ZOH = _export("float32", "zoh")
_F32_EULER = _export("float32", "euler")
_F64_ZOH = _export("float64", "zoh")
_F64_EULER = _export("float64", "euler")
_CORTEX = r"stack, Cortex-M4F: deepest call path (\d+) bytes \(imekf_ekf_step (\d+) \+ " \
          r"correct_into (\d+) \+ scalar_update (\d+)\)"
_TEXT = r"Cortex-M4F object: text (\d+) B"
_HOST = r"stack, host: deepest call path (\d+) bytes"


def _python_count(discretization: str):
    def count(runner: Runner):
        from imekf.export import flops

        key = f"python count {discretization}"
        if key not in runner.done:
            runner.done[key] = flops.count_python_step(discretization)
        c = runner.done[key]
        return c["add"], c["mul"], c["div"], flops.flops_of(c)
    return count


def _tuned(setting: str, part: str, folder: str = "tuned", command: str = TUNE_40K):
    """A row of a tuning's validation.csv: speed RMS, max, mean NIS, share of NIS above
    5.991, log-likelihood per sample."""
    def row(runner: Runner):
        from imekf.io.tables import read_table

        table = read_table(runner.run(command).folder / folder / "validation.csv")
        (k,) = [k for k in range(len(table["setting"]))
                if table["setting"][k] == setting and table["part"][k] == part]
        return tuple(table[c][k] for c in ("speed_rms_rpm", "speed_max_rpm", "mean_nis",
                                            "nis_above_95_share", "log_likelihood_per_sample"))
    return row


def _tuned_value(name: str, command: str = TUNE_40K, folder: str = "tuned"):
    def value(runner: Runner) -> float:
        summary = json.loads((runner.run(command).folder / folder / "summary.json")
                             .read_text())
        return summary["tuned"][name]["value"]
    return value


def _sweep_page(runner: Runner) -> tuple:
    """What the page of the 4 runs of ``detuning-rr-lm`` shows from its files: runs
    finished, the study's runs, the share in percent, failed and ok runs, the cells of
    its maps not run (13 x 13 x 3 cells)."""
    import pyarrow.parquet as pq

    from imekf.reports.sweep_report import status_counts

    folder = runner.run(SWEEP_LIMIT_4).folder / "det"
    study = json.loads((folder / "study.json").read_text())
    table = pq.read_table(folder / "results.parquet")
    counts = status_counts(table)
    page = (folder / "report.html").read_text()
    cells = math.prod(len(v) for v in study["grid"].values())
    assert f"white: {cells - table.num_rows} cells not run" in page
    return (table.num_rows, study["runs"], 100 * table.num_rows / study["runs"],
            counts.get("failed", 0), counts.get("ok", 0), cells - table.num_rows)


def _of_sweep_page(*keys: int):
    def read(runner: Runner) -> list[Value]:
        values = _sweep_page(runner)
        return computed(lambda _: tuple(values[k] for k in keys))(runner)
    return read


QUOTES: list[Quote] = [
    Quote("docs/reports.md", "`{} of {} runs finished ({} %): {} ok`",
          _of_sweep_page(0, 1, 2, 4)),
    Quote("docs/reports.md", "(`white: {} cells not run`)", _of_sweep_page(5)),
    # README.md: what `imekf reproduce` measures
    Quote("README.md", "flux ripple {} %", printed(REPRODUCE, REPRODUCED["ripple"]), RIPPLE),
    Quote("README.md", "alpha-beta phase shift {} deg", printed(REPRODUCE, REPRODUCED["phase"]),
          PHASE),
    Quote("README.md", "flux estimation error {} %", printed(REPRODUCE, REPRODUCED["flux"]),
          FLUX),
    Quote("README.md", "steady-state speed error {} rpm RMS",
          printed(REPRODUCE, REPRODUCED["rms_steady"]), SPEED_RMS),
    Quote("README.md", "start-up maximum {} rpm", printed(REPRODUCE, REPRODUCED["max_start"]),
          SPEED_MAX),
    # README.md: the Python example's comment
    Quote("README.md", "EkfConfig's default R, ({} A)^2",
          computed(lambda r: math.sqrt(_readme_example(r)["EkfConfig"]().measurement_noise))),
    Quote("README.md", "{} A of noise and a {}-bit ADC over +-{} A (steps of {} mA)",
          computed(lambda r: (_readme_sensing(r).current_noise, _readme_sensing(r).adc_bits,
                              _readme_sensing(r).adc_full_scale, 1e3 * _adc_step(r)))),
    Quote("README.md", "/ 0.05^2 = {};", computed(_predicted_nis)),
    # docs/drive.md: the paper's experiment and load-step
    *(Quote("docs/drive.md", words, printed(REPRODUCE, REPRODUCED[key]), band)
      for words, key, band in (
          ("(peak-to-peak / mean, estimated) | {} % |", "ripple", RIPPLE),
          ("psi_beta phase shift | {} deg |", "phase", PHASE),
          ("/ mean |psi|) | {} % |", "flux", FLUX),
          ("| speed error RMS, start-up | {} rpm |", "rms_start", 0.5),
          ("| speed error max, start-up | {} rpm |", "max_start", SPEED_MAX),
          ("| speed error RMS, steady state | {} rpm |", "rms_steady", SPEED_RMS),
          ("| steady-state speed (true) | {} rpm |", "speed", 0.2))),
    Quote("docs/drive.md", "| flux angle error RMS / max | {} / {} deg |",
          computed(lambda r: tuple(_metrics(REPRODUCE, "imekf-reproduce")(r)[k] for k in (
              "flux_angle_error_deg", "flux_angle_error_max_deg"))), 0.05),
    Quote("docs/drive.md", "(`load-step`: {} rpm steady RMS",
          printed(LOAD_STEP, REPRODUCED["rms_steady"]), SPEED_RMS),
    Quote("docs/drive.md", "speed within {} rpm of the reference there",
          computed(lambda r: abs(_metrics(LOAD_STEP, "imekf-load-step")(r)[
              "speed_tracking_error_rpm"])), at_most=True),
    # docs/motors.md: `imekf motor NAME` (and the commands beside the figures)
    Quote(MOTORS_MD, "Derived: sigma = {}, tau_r = {} s, leakage {} mH on each side, "
          "transient inductance sigma Ls = {} mH; rated torque 2200 W / 150.8 rad/s = {} N m",
          lambda r: [*_motor("paper-2.2kw", r"leakage factor sigma\s+(\S+)")(r),
                     *_motor("paper-2.2kw", r"rotor time constant\s+(\S+) ms", scale=1e-3)(r),
                     *_motor("paper-2.2kw", r"leakage \(stator/rotor\)\s+(\S+) /")(r),
                     *_motor("paper-2.2kw", r"transient inductance\s+(\S+) mH")(r),
                     *_motor("paper-2.2kw", r"rated torque (\S+) N m")(r)]),
    Quote(MOTORS_MD, "| 1440 (rated) | {} | {} | {} |",
          _motor("paper-2.2kw", r"at rated speed\s+1440.0 rpm:\s+(\S+) A,\s+(\S+) N m, "
                                r"pf (\S+)")),
    Quote(MOTORS_MD, "| 1486 (breakdown) | {} | {} |",
          _motor("paper-2.2kw", r"breakdown\s+1486.\d rpm:\s+(\S+) A,\s+(\S+) N m")),
    Quote(MOTORS_MD, "| 1470 | {} | {} | {} |",
          printed(MOTORS_1470, r"^1470 (\S+) (\S+) (\S+)$")),
    Quote(MOTORS_MD, "No-load current {} A rms; no-load rotor flux {} Wb",
          lambda r: [*_motor("paper-2.2kw", r"no-load current\s+(\S+) A")(r),
                     *computed(lambda _: _no_load_flux("paper-2.2kw"))(r)]),
    Quote(MOTORS_MD, "prints the flux at rated speed, {} Wb",
          _motor("paper-2.2kw", r"rotor flux, rated speed (\S+) Wb")),
    Quote(MOTORS_MD, "Derived: sigma = {}, tau_r = {} ms, sigma Ls = {} mH. Equivalent "
          "circuit at {} V per phase, 50 Hz: {} N m at {} rpm, {} A, power factor {}; "
          "breakdown {} N m ({} x rated) at {} rpm; no-load current {} A.",
          lambda r: _motor_figures(r, "motulator-2.2kw")),
    Quote(MOTORS_MD, "Derived: sigma = {}, tau_r = {} ms, sigma Ls = {} mH; rated torque {} "
          "N m. Equivalent circuit at {} V per phase, 50 Hz: {} N m at {} rpm, {} A, power "
          "factor {}; breakdown {} N m ({} x rated) at {} rpm; no-load current {} A.",
          lambda r: _motor_figures(r, "simscape-4kw", rated_torque=True)),
    Quote(MOTORS_MD, "Lls = Llr = {} mH",
          _motor("simscape-4kw", r"leakage \(stator/rotor\)\s+(\S+) /")),
    Quote(MOTORS_MD, "constant {} H ({} N m at 1438 rpm, {} A, pf {}, breakdown {} N m)",
          lambda r: [*_motor("motulator-2.2kw-saturated",
                             r"magnetizing_inductance\s+(\S+) mH", scale=1e-3)(r),
                     *_motor("motulator-2.2kw-saturated",
                             r"at rated speed\s+1438.0 rpm:\s+\S+ A,\s+(\S+) N m")(r),
                     *_motor("motulator-2.2kw-saturated",
                             r"at rated speed\s+1438.0 rpm:\s+(\S+) A")(r),
                     *_motor("motulator-2.2kw-saturated",
                             r"at rated speed\s+1438.0 rpm:.*pf (\S+)")(r),
                     *_motor("motulator-2.2kw-saturated",
                             r"breakdown\s+\S+ rpm:\s+\S+ A,\s+(\S+) N m")(r)]),
    Quote(MOTORS_MD, "L_M is {} mH at 0.8 Wb",
          _motor("motulator-2.2kw-saturated", r"(\S+) mH at 0.8 Wb")),
    # docs/model.md: the Euler step's bound, as its command prints it
    Quote("docs/model.md", "lambda = -{} +- {} j (1/s), so Euler grows for T above {} us",
          lambda r: [*printed(MODEL_EIGENVALUES, r"^\[-(\S+)\s*\+(\S+)j")(r),
                     *printed(MODEL_EIGENVALUES, r"\] (\S+)$", scale=1e6)(r)]),
    # docs/sweep.md
    Quote("docs/sweep.md", "imekf sweep detuning-rr-lm --out det # {} runs of 3 s",
          printed("imekf sweep detuning-rr-lm --out det", r" of (\d+) runs")),
    # docs/tune.md: the tuning on the 40,000-row log
    Quote(TUNE_MD, "| default | tuning | {} rpm | {} rpm | {} | {} | {} |",
          computed(_tuned("default", "tuning"))),
    Quote(TUNE_MD, "| default | **validation** | **{} rpm** | {} rpm | {} | {} | {} |",
          computed(_tuned("default", "validation"))),
    Quote(TUNE_MD, "| tuned | tuning | {} rpm | {} rpm | {} | {} | {} |",
          computed(_tuned("tuned", "tuning"))),
    Quote(TUNE_MD, "| tuned | **validation** | **{} rpm** | {} rpm | {} | {} | {} |",
          computed(_tuned("tuned", "validation"))),
    Quote(TUNE_MD, "The tuned values: q_speed = {} (rad/s)^2/s ({} (rad/s)^2 per step, {} "
          "times below the default), r_current = {} A^2 = ({} A)^2, q_current = {} A^2/s, "
          "q_flux = {} Wb^2/s.",
          computed(lambda r: (_tuned_value("q_speed")(r), 1e-4 * _tuned_value("q_speed")(r),
                              2500 / _tuned_value("q_speed")(r), _tuned_value("r_current")(r),
                              math.sqrt(_tuned_value("r_current")(r)),
                              _tuned_value("q_current")(r), _tuned_value("q_flux")(r)))),
    Quote(TUNE_MD, "(in the run below, R ended {} decades above the default, mean NIS {})",
          computed(lambda r: _before_scaling(r))),
    # docs/export-c.md: what `imekf export-c` prints for the four builds
    Quote(EXPORT_MD, "| C, ZOH (series path) | {} | {} | {} | 0 | 0 | **{}** |",
          lambda r: _c_counts(r, "zoh")),
    Quote(EXPORT_MD, "| C, Euler | {} | {} | {} | 0 | 0 | **{}** |",
          lambda r: _c_counts(r, "euler")),
    Quote(EXPORT_MD, "| C, ZOH (closed-form path, large omega T) | {} | {} | {} | {} | {} | {} |",
          computed(lambda r: _closed_form_counts(r))),
    Quote(EXPORT_MD, "| Python kernel, ZOH (series path) | {} | {} | {} | 0 | 0 | **{}** |",
          computed(_python_count("zoh"))),
    Quote(EXPORT_MD, "| Python kernel, Euler | {} | {} | {} | 0 | 0 | **{}** |",
          computed(_python_count("euler"))),
    Quote(EXPORT_MD, "The differences ({} in ZOH, {} in Euler)",
          computed(lambda r: (_python_count("zoh")(r)[3] - _c_counts(r, "zoh")[3].value,
                              _python_count("euler")(r)[3] - _c_counts(r, "euler")[3].value))),
    Quote(EXPORT_MD, "takes about **{} cycles, {} us at 168 MHz: {} % of a 10 kHz interrupt "
          "period (100 us)**; Euler {} cycles, {} us, {} %.",
          computed(lambda r: _cycles(r))),
    Quote(EXPORT_MD, "State: {} bytes ({} floats)",
          lambda r: [*printed(_F32_ZOH, r"^state: (\d+) bytes")(r),
                     *printed(_F32_ZOH, r"^state: (\d+) bytes", scale=0.25)(r)]),
]
"""The numbers the pages quote from the program's output."""

ARM_BUILD = "arm-none-eabi-gcc 12.2.1"
HOST_BUILD = "gcc 12.2.0"
COMPILED: list[Quote] = [
    Quote(EXPORT_MD, "| ZOH | {} B | 0 | {} B (step {} + correct_into {} + scalar_update {}; "
          "closed-form branch {} beside it)",
          lambda r: [*printed(_F32_ZOH, _TEXT)(r), *printed(_F32_ZOH, _CORTEX)(r),
                     *printed(_F32_ZOH, r"stack, Cortex-M4F: .*closed_form_functions (\d+)")(r)]),
    Quote(EXPORT_MD, "| Euler | {} B | 0 | {} B (step {} + correct_into {} + scalar_update {}) |",
          lambda r: [*printed(_F32_EULER, _TEXT)(r), *printed(_F32_EULER, _CORTEX)(r)]),
    Quote(EXPORT_MD, "text {} B (ZOH) and {} B (Euler), stack {} and {} B",
          lambda r: [*printed(_F64_ZOH, _TEXT)(r), *printed(_F64_EULER, _TEXT)(r),
                     *printed(_F64_ZOH, r"stack, Cortex-M4F: deepest call path (\d+)")(r),
                     *printed(_F64_EULER, r"stack, Cortex-M4F: deepest call path (\d+)")(r)]),
    Quote(EXPORT_MD, "gcc 12.2.0 -O2) stack: float32 {} B (ZOH) and {} B (Euler)",
          lambda r: [*printed(_F32_ZOH, _HOST)(r), *printed(_F32_EULER, _HOST)(r)]),
    Quote(EXPORT_MD, "(ZOH, host: {} + {} + {} + {} + {} = {} bytes", lambda r: _host_frames(r)),
]
"""Numbers of export-c.md that the compilers give: checked with the page's compilers
(:data:`ARM_BUILD`, :data:`HOST_BUILD`) only, as other versions give other sizes."""

UNICORN_BUILD = "2.1.4"
_EMULATED = (r"instructions on an emulated Cortex-M4 \(unicorn [\d.]+\): (\d+) per step \(min / "
             r"median / max (\d+) / (\d+) / (\d+) over \d+ steps on steady-state samples\), of "
             r"them floating-point (\d+) \((\d+) add/sub, (\d+) mul, (\d+) div, (\d+) "
             r"abs/neg/cmp/cvt/mov, (\d+) load/store, (\d+) core-FP moves\)")


def _emulated(command: str):
    """The instruction counts of ``command``'s emulated line: min, median, max, the
    floating-point ones and their kinds (the median printed first and again in the span
    is quoted once)."""
    def read(runner: Runner) -> list[Value]:
        _, low, median, high, *kinds = printed(command, _EMULATED)(runner)
        return [low, median, high, *kinds]
    return read


def _emulated_cycles(runner: Runner):
    """export-c.md's estimate from the instruction count: the count plus 13 cycles per
    division, at 168 MHz, against the 100 us period: ZOH cycles, us, percent, then Euler
    cycles, us."""
    figures = []
    for command in (_F32_ZOH, _F32_EULER):
        counts = printed(command, _EMULATED)(runner)
        total, divisions = counts[0], counts[7]
        cycles = total.value + 13 * divisions.value
        figures += [cycles, cycles / 168.0]
        if command == _F32_ZOH:
            figures.append(cycles / 168.0)
    return tuple(figures)


EMULATED: list[Quote] = [
    Quote(EXPORT_MD, "| ZOH | {} / **{}** / {} | {} | {} | {} | {} | {} | {} | {} |",
          _emulated(_F32_ZOH)),
    Quote(EXPORT_MD, "| Euler | {} / **{}** / {} | {} | {} | {} | {} | {} | {} | {} |",
          _emulated(_F32_EULER)),
    Quote(EXPORT_MD, "the count plus 13 cycles per division, **{} cycles, {} us at 168 MHz, "
          "{} % of the 10 kHz period** for ZOH and {} cycles, {} us for Euler",
          computed(_emulated_cycles)),
]
"""Numbers of export-c.md that the emulated Cortex-M4 gives: checked with the page's
cross compiler (:data:`ARM_BUILD`) and unicorn (:data:`UNICORN_BUILD`) only."""


def _no_load_flux(name: str) -> float:
    from imekf.motor.motor_file import load_motor
    from imekf.motor.steady_state import operating_point

    return operating_point(load_motor(name), 0.0).rotor_flux_rms * math.sqrt(2)


def _motor_figures(runner: Runner, name: str, rated_torque: bool = False) -> list[Value]:
    figures = [*_motor(name, r"leakage factor sigma\s+(\S+)")(runner),
               *_motor(name, r"rotor time constant\s+(\S+) ms")(runner),
               *_motor(name, r"transient inductance\s+(\S+) mH")(runner)]
    if rated_torque:
        figures += _motor(name, r"rated torque (\S+) N m")(runner)
    torque_speed = _motor(name, r"at rated torque\s+(\S+) rpm:\s+(\S+) A,\s+(\S+) N m, "
                                r"pf (\S+)")(runner)
    speed, current, torque, pf = torque_speed
    return [*figures,
            *_motor(name, r"at rated voltage \((\S+) V phase\)")(runner),
            torque, speed, current, pf,
            *_motor(name, r"breakdown\s+(\S+) rpm:\s+\S+ A,\s+(\S+) N m \((\S+) x rated\)")(
                runner)[1:],
            *_motor(name, r"breakdown\s+(\S+) rpm")(runner),
            *_motor(name, r"no-load current\s+(\S+) A")(runner)]


def _c_counts(runner: Runner, discretization: str) -> list[Value]:
    run = _F32_ZOH if discretization == "zoh" else _F32_EULER
    total, add, mul, div = printed(
        run, r"per step: (\d+) \((\d+) add/sub, (\d+) mul, (\d+) div")(runner)
    return [add, mul, div, total]


def _closed_form_counts(runner: Runner):
    from imekf.export import flops

    c = flops.count_c_step(runner.run(_F32_ZOH).folder / "c")["closed_form"]
    return c["add"], c["mul"], c["div"], c["sqrt"], c["call"], flops.flops_of(c)


def _cycles(runner: Runner):
    """export-c.md's estimate: a cycle per flop of the C, at 168 MHz, against the
    100 us period of 10 kHz: cycles, us and percent for ZOH, then Euler."""
    figures = []
    for discretization in ("zoh", "euler"):
        cycles = _c_counts(runner, discretization)[3].value
        us = cycles / 168.0
        figures += [cycles, us, 100.0 * us / 100.0]
    return tuple(figures)


def _host_frames(runner: Runner) -> list[Value]:
    """The host's frames of the five functions, and their sum, as printed."""
    total, step, closed, correct, update, series = printed(
        _F32_ZOH, r"stack, host: .*frames of all 5 functions (\d+) bytes \(imekf_ekf_step "
                  r"(\d+), closed_form_functions (\d+), correct_into (\d+), scalar_update "
                  r"(\d+), series (\d+)\)")(runner)
    return [step, closed, correct, update, series, total]


def _before_scaling(runner: Runner):
    """How far R was above the default before the NIS scaling (decades), and the mean NIS
    then, from the scale the summary gives (Q, R, P0 times c divide the NIS by c)."""
    summary = json.loads((runner.run(TUNE_40K).folder / "tuned" / "summary.json").read_text())
    scale = summary["nis_scale"]
    r_found = summary["tuned"]["r_current"]["value"] / scale
    return math.log10(r_found / 0.0025), 2.0 * scale


def _check(quote: Quote, runner: Runner) -> None:
    page = _page_numbers(quote)
    program = quote.values(runner)
    assert len(page) == len(program), (str(quote), page, program)
    for shown, value in zip(page, program, strict=True):
        tolerance = _half_unit(shown) + value.rounding + quote.band + 1e-9 * abs(value.value)
        number = float(shown.replace(",", ""))
        if quote.at_most:
            assert value.value <= number + tolerance, (str(quote), shown, value)
        else:
            assert abs(number - value.value) <= tolerance, (str(quote), shown, value)


@pytest.mark.parametrize("quote", QUOTES, ids=str)
def test_a_number_a_page_quotes_is_the_programs(runner, quote):
    _check(quote, runner)


@pytest.mark.parametrize("quote", COMPILED, ids=str)
def test_a_size_a_page_quotes_is_the_compilers(runner, quote):
    from imekf.export import toolchain

    for tool, version in ((toolchain.ARM_CC, ARM_BUILD), (toolchain.HOST_CC, HOST_BUILD)):
        if not toolchain.have(tool) or toolchain.compiler_version(tool) != version:
            pytest.skip(f"the page's sizes are {version}'s")
    _check(quote, runner)


@pytest.mark.parametrize("quote", EMULATED, ids=str)
def test_an_instruction_count_a_page_quotes_is_the_emulators(runner, quote):
    from imekf.export import emulate, toolchain

    if (not toolchain.have(toolchain.ARM_CC) or toolchain.compiler_version(toolchain.ARM_CC)
            != ARM_BUILD or emulate.unicorn_version() != UNICORN_BUILD):
        pytest.skip(f"the page's counts are {ARM_BUILD}'s on unicorn {UNICORN_BUILD}")
    _check(quote, runner)


def test_the_readme_examples_comment_explains_what_it_prints(runner):
    """The README's Python prints the mean NIS its comment says, and the comment's reason
    holds: the sensor noise and the ADC's quantisation (uniform, q^2 / 12) against the
    filter's R predict it within 15 % (the filter's own prediction error adds the rest)."""
    names = _readme_example(runner)
    nis = names["estimate"].mean_nis
    assert _predicted_nis(runner) == pytest.approx(nis, rel=0.15)
    assert _predicted_nis(runner) < nis


def test_the_stack_line_the_page_shows_is_printed(runner):
    from imekf.export import toolchain

    if not toolchain.have(toolchain.HOST_CC) or \
            toolchain.compiler_version(toolchain.HOST_CC) != HOST_BUILD:
        pytest.skip(f"the page's line is {HOST_BUILD}'s")
    text = (ROOT / EXPORT_MD).read_text()
    (line,) = [line.strip() for line in text.splitlines()
               if line.startswith("    stack, host: ")]
    assert line in runner.run(_F32_ZOH).out.splitlines()


def test_the_tuned_ekf_file_is_what_tune_md_says(runner):
    """tune.md: the written ekf.toml holds the densities as its process_noise_*_density
    keys, the log's sample_period, and as comments the per-step values density x T; and
    the folder holds the five files the page lists."""
    from imekf.estimators.config_file import read_ekf_config

    page = " ".join((ROOT / TUNE_MD).read_text().split())
    assert ("holds the per-second densities as its `process_noise_*_density` keys, the "
            "log's `sample_period`") in page and "as comments, the per-step values" in page
    folder = runner.run(TUNE_LOG).folder / "tuned"
    text = (folder / "ekf.toml").read_text()
    config = read_ekf_config(folder / "ekf.toml")
    keys = [line.split("=")[0].strip() for line in text.splitlines()
            if "=" in line and not line.startswith("#")]
    assert {f"process_noise_{k}_density" for k in ("current", "flux", "speed")} <= set(keys)
    assert "sample_period" in keys and not any(k.startswith("process_noise_") and
                                               not k.endswith("_density") for k in keys)
    for name, density in (("current", config.process_noise_current_density),
                          ("flux", config.process_noise_flux_density),
                          ("speed", config.process_noise_speed_density)):
        (comment,) = [line for line in text.splitlines()
                      if line.startswith(f"#   q_{name} x T = ")]
        per_step = float(comment.split("=")[1].split()[0])
        assert per_step == pytest.approx(density * config.sample_period, rel=1e-5)
    listed = re.findall(r"^ {4}DIR/(\S+)", (ROOT / TUNE_MD).read_text(), re.M)
    assert sorted(listed) == sorted(p.name for p in folder.iterdir())


# ---------------------------------------------------------------------------------------
# The long runs the pages measured (--run-slow)

TUNE_SEED = "imekf tune --log imekf-tune-40k.csv --motor motulator-2.2kw --out tuned-{}"
SLOW: dict[str, tuple[str, ...]] = {
    "seeds": tuple(TUNE_SEED.format(s) + f" --seed {s}" for s in (2, 3)),
    "speed_max": ("imekf tune --log imekf-tune-40k.csv --motor motulator-2.2kw "
                  "--out tuned-max --objective speed_max",),
    "other log": ("python benchmarks/tune_log.py other.csv 4 11",
                  "imekf estimate other.csv --motor motulator-2.2kw --config tuned/ekf.toml "
                  "--out est-tuned.csv",
                  "imekf estimate other.csv --motor motulator-2.2kw --out est-default.csv"),
    "scenarios": ("imekf tune --scenarios load-step,low-speed,reversal --population 32 "
                  "--budget 640 --out tuned-sc",),
}


SLOW_PREFIX = "slow: "


def _slow(runner: Runner, name: str) -> Ran:
    """A run of :data:`SLOW`, as the entry ``slow: NAME`` of :data:`COMMANDS`."""
    command = SLOW_PREFIX + name
    if command not in COMMANDS:
        COMMANDS[command] = Run(SLOW[name], "the page's measured run",
                                needs=(TUNE_40K,) if name != "scenarios" else ())
    return runner.run(command)


@pytest.mark.slow
def test_the_other_seeds_and_objective_tune_md_measured(runner):
    seeds = _slow(runner, "seeds")
    assert seeds.status == 0, seeds.err[-2000:]

    def summary(folder):
        return json.loads((seeds.folder / folder / "summary.json").read_text())

    runs = [summary("tuned")] + [summary(f"tuned-{s}") for s in (2, 3)]
    quotes = [
        Quote(TUNE_MD, "Seeds 1, 2 and 3 reach the same objective ({}, {}, {} rpm) and the "
              "same q_speed ({}, {}, {} (rad/s)^2/s) and r_current ({}, {}, {} A^2)",
              computed(lambda r: (*(s["objective_tuned"] for s in runs),
                                  *(s["tuned"]["q_speed"]["value"] for s in runs),
                                  *(s["tuned"]["r_current"]["value"] for s in runs)))),
    ]
    maximum = _slow(runner, "speed_max")
    assert maximum.status == 0, maximum.err[-2000:]
    quotes.append(Quote(
        TUNE_MD, "`--objective speed_max` gives a validation RMS of {} rpm and peak of {} rpm "
        "(defaults {} and {})",
        computed(lambda r: (*_tuned("tuned", "validation", "tuned-max", "slow: speed_max")(r)
                            [:2], *_tuned("default", "validation")(r)[:2]))))
    for quote in quotes:
        _check(quote, runner)


@pytest.mark.slow
def test_the_second_log_tune_md_measured(runner):
    ran = _slow(runner, "other log")
    assert ran.status == 0, ran.err[-2000:]
    _check(Quote(TUNE_MD, "gives a speed RMS of {} rpm against {} rpm with the defaults",
                 printed("slow: other log", r"speed error vs speed_rpm .*: RMS (\S+) rpm"
                                            r"(?:.*\n)*?.*speed error vs speed_rpm .*: RMS "
                                            r"(\S+) rpm")), runner)


@pytest.mark.slow
def test_the_tuning_on_scenarios_tune_md_measured(runner):
    ran = _slow(runner, "scenarios")
    assert ran.status == 0, ran.err[-2000:]
    from imekf.io.tables import read_table

    table = read_table(ran.folder / "tuned-sc" / "validation.csv")
    rows = {(table["setting"][k], table["scenario"][k]): k for k in range(len(table["setting"]))}
    tuned_on = ("load-step", "low-speed", "reversal")
    for scenario in (*tuned_on, "zero-frequency", "paper-startup", "hot-motor", "realism",
                     "flying-start"):
        part = "tuning" if scenario in tuned_on else "**held out**"
        default = table["speed_rms_rpm"][rows["default", scenario]]
        tuned = table["speed_rms_rpm"][rows["tuned", scenario]]
        _check(Quote(TUNE_MD, f"| {scenario} | {part} | {{}} rpm | {{}} rpm |",
                     computed(lambda r, d=default, t=tuned: (d, t))), runner)
