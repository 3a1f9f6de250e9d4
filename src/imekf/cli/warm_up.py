"""Compile the first commands' loops ahead of time, into a cache folder that ships.

    python -m imekf.cli.warm_up FOLDER

Run by the project's build (``setup.py``) when ``pip install .`` builds the wheel: the
drive runs of the README's first commands (:data:`RUNS`: ``imekf simulate load-step``,
with ``--estimator mras``, ``imekf reproduce``, and the families of estimators of
``imekf compare``'s grid that fit), the EKF record loop of ``imekf tune --log`` (the
loop its first generation and its validation run) and the CSV formatter are compiled
as those commands compile them on a first run, with imekf's compiled-code cache
(:func:`imekf.precompiled.compiled_folder`) under ``FOLDER``. The wheel carries it
(``imekf/compiled/``); the first command on the machine takes it as its cache
(:data:`imekf.precompiled.SEED`), so the user's first ``imekf simulate`` loads the
drive's loop instead of compiling it. Only the physics and the formatter run here: the
build needs Numba, NumPy and SciPy, not the plotting and file libraries.

The steps (:data:`STEPS`) run in two processes at once on a machine with two cores or
more (:data:`PROCESSES`, balanced by their compile times; one process otherwise). The
part of the closed loop every family of estimators shares (plant, inverter,
controller) is compiled with the first family's loop and loaded from the cache by the
others: the first process starts with the paper's EKF's run, which compiles it; the
second with the formatter and the record loop, which share none of it, so that by its
drive run most of that part is in the cache. Numba's cache is safe for processes
writing it at once (each file is written to a temporary file and moved into place).

The loops are compiled for the types these runs give them, so the estimators of
:data:`RUNS` in any scenario (either inverter) are served. The UKF's loop and ``tune``'s
SIMD batch of filters compile on their first use, announced (the batch in a background
process, :func:`imekf.cli.first_run.batch_in_background`): compiling them too would
take ``pip install .`` past 90 s on a 2-core machine (docs/performance.md, "First
run"). A step that fails is reported and leaves the cache without its loops; the
build goes on.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

RUNS: tuple[tuple[str, str | None], ...] = (
    ("load-step", None), ("load-step", "mras"), ("paper-startup", None),
    ("load-step", "ekf-rs-rr"), ("load-step", "ekf-sat"))
"""(scenario, estimator or None for the scenario's own) of the drive runs compiled: those
of ``imekf simulate load-step``, ``--estimator mras`` and ``imekf reproduce``, and the
loops of the EKFs with extra states and of the saturation-aware EKF (``compare``)."""

RECORD_LOOP = "tune's record loop"
"""The step that compiles the EKF record loop as ``imekf tune --log`` runs it."""

STEPS: tuple[str, ...] = ("CSV formatter", "load-step, ekf", "load-step, mras",
                          "paper-startup, ekf", "load-step, ekf-rs-rr", "load-step, ekf-sat",
                          RECORD_LOOP)
"""Every step of the warm-up, by the label it reports."""

PROCESSES: tuple[tuple[str, ...], ...] = (
    ("load-step, ekf", "load-step, mras", "paper-startup, ekf", "load-step, ekf-sat"),
    ("CSV formatter", RECORD_LOOP, "load-step, ekf-rs-rr"))
"""The steps of each process, in order, on two cores or more: each about 40 s of CPU on
the reference machine (docs/performance.md, "First run"). The first process's first
step compiles the part of the closed loop the families share."""


def steps() -> dict[str, Callable[[], None]]:
    """Each step of :data:`STEPS` by its label: a function that compiles it (or loads it
    from the cache), as the command's own first run does
    (:func:`~imekf.cli.first_run.compile_first`: a few samples, the warm marker written).
    """
    from imekf.io._csv_format import PRECOMPILED

    def formatter() -> None:
        for function, signature in PRECOMPILED:
            function.compile(signature)

    found: dict[str, Callable[[], None]] = {"CSV formatter": formatter,
                                            RECORD_LOOP: record_loop}
    found.update(drive_step(name, estimator) for name, estimator in RUNS)
    return {label: found[label] for label in STEPS}


def drive_step(scenario: str, estimator: str | None = None
               ) -> tuple[str, Callable[[], None]]:
    """(label, step) compiling (or loading) the closed loop of the shipped ``scenario``
    with ``estimator`` (its own when None) as the command's first run does: a few samples
    through :func:`~imekf.cli.first_run.compile_first`, quietly, the warm marker written."""
    from imekf.cli.first_run import (
        WARM_UP_ROWS,
        compile_first,
        drive_dispatchers,
        drive_loop_kind,
    )
    from imekf.scenarios.scenario import run_scenario
    from imekf.scenarios.scenario_file import load_scenario

    loaded = load_scenario(scenario)
    if estimator is not None:
        loaded = loaded.with_drive(estimator={"name": estimator})
    short = loaded.shortened(WARM_UP_ROWS * loaded.drive.sample_period)
    kind, part = drive_loop_kind(loaded.drive.estimator.name)

    def drive() -> None:
        compile_first(kind, kind, lambda: run_scenario(short, raise_on_divergence=False),
                      drive_dispatchers(), quiet=True, signature_part=part)
    return f"{scenario}, {loaded.drive.estimator.name}", drive


def record_loop() -> None:
    """The EKF record loop (:func:`imekf.estimators.ekf.run_ekf`) for the types
    ``imekf tune --log`` gives it (:class:`imekf.tune.log_source.LogSource`: the
    candidates of a generation while the batch of filters is not compiled, the
    validation), on a few samples."""
    import numpy as np

    from imekf.cli.first_run import WARM_UP_ROWS
    from imekf.estimators.ekf import EkfConfig, run_ekf
    from imekf.motor.motor_file import load_motor

    angle = np.arange(WARM_UP_ROWS) * 0.03
    voltage = 100.0 * np.column_stack((np.cos(angle), np.sin(angle)))
    current = np.roll(voltage, 1, axis=0) / 50.0
    run_ekf(load_motor("motulator-2.2kw"), voltage, current,
            EkfConfig().at_sample_period(1e-4, "the warm-up"))


def run_steps(labels, stream=sys.stderr) -> list[str]:
    """Run the steps ``labels`` of :func:`steps` in order, each reported on ``stream``
    with its time or why it failed; the failures, each with its reason."""
    every = steps()
    failures = []
    for label in labels:
        start = time.perf_counter()
        try:
            every[label]()
        except Exception as exc:  # noqa: BLE001 -- reported, the build goes on
            failures.append(f"{label}: {type(exc).__name__}: {exc}")
            print(f"imekf warm-up: {failures[-1]}", file=stream, flush=True)
        else:
            print(f"imekf warm-up: {label} in {time.perf_counter() - start:.1f} s",
                  file=stream, flush=True)
    return failures


def warm_up(folder: Path, stream=sys.stderr, processes: int | None = None) -> list[str]:
    """Compile what :data:`STEPS` need, with imekf's cache under ``folder``
    (``IMEKF_CACHE_DIR``), in the processes of :data:`PROCESSES` at once (this one and
    the others started by it); keep only the present ``compiled-<digest>`` folder there.

    Parameters
    ----------
    folder : Path
        The cache's base folder (made if missing).
    stream : text stream
        Where each step's line goes: its time, or why it failed (the other processes
        write theirs on this process's stderr).
    processes : int, optional
        1 runs every step here, one after the other; default: :data:`PROCESSES` when
        the machine has two cores or more, else 1.

    Returns
    -------
    list of str
        The steps that failed, each with the reason.
    """
    folder.mkdir(parents=True, exist_ok=True)
    os.environ["IMEKF_CACHE_DIR"] = str(folder)
    os.environ.pop("NUMBA_CACHE_DIR", None)
    if processes is None:
        processes = 2 if (os.cpu_count() or 1) >= 2 else 1
    columns = PROCESSES if processes > 1 else (tuple(STEPS),)
    others = [(column, subprocess.Popen(
        [sys.executable, "-m", __spec__.name if __spec__ else "imekf.cli.warm_up",
         "--steps", ",".join(str(STEPS.index(label)) for label in column)]))
        for column in columns[1:]]
    started = time.perf_counter()
    failures = run_steps(columns[0], stream)
    for column, process in others:
        if process.wait() != 0:
            failures.append(f"{', '.join(column)}: the process that ran them failed "
                            f"(exit {process.returncode})")
    import resource

    cpu = [resource.getrusage(who) for who in (resource.RUSAGE_SELF,
                                               resource.RUSAGE_CHILDREN)]
    print(f"imekf warm-up: done in {time.perf_counter() - started:.1f} s, CPU "
          + " and ".join(f"{u.ru_utime + u.ru_stime:.1f} s" for u in cpu[:len(columns)]),
          file=stream, flush=True)
    from imekf.precompiled import compiled_folder

    present = compiled_folder()
    for other in folder.iterdir():
        if other != present:
            shutil.rmtree(other, ignore_errors=True)
    return failures


def _main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] == "--steps":  # one of PROCESSES, in IMEKF_CACHE_DIR
        return 1 if run_steps([STEPS[int(i)] for i in argv[1].split(",")]) else 0
    if len(argv) != 1:
        sys.exit(f"usage: python -m {__spec__.name} FOLDER")
    return 1 if warm_up(Path(argv[0]).resolve()) else 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
