"""Compile the first commands' loops ahead of time, into a cache folder that ships.

    python -m imekf.cli.warm_up FOLDER

Run by the project's build (``setup.py``) when ``pip install .`` builds the wheel: the
drive runs of the README's first commands (:data:`RUNS`: ``imekf simulate load-step``,
with ``--estimator mras``, ``imekf reproduce``) and the CSV formatter are compiled as
those commands compile them on a first run, with imekf's compiled-code cache
(:func:`imekf.precompiled.compiled_folder`) under ``FOLDER``. The wheel carries it
(``imekf/compiled/``); the first command on the machine takes it as its cache
(:data:`imekf.precompiled.SEED`), so the user's first ``imekf simulate`` loads the
drive's loop instead of compiling it. Only the physics and the formatter run here: the
build needs Numba, NumPy and SciPy, not the plotting and file libraries.

The loops are compiled for the types these runs give them, so the paper's EKF and
MRAS in any scenario (either inverter) are served. Other estimators, ``compare``'s
grid and ``tune``'s batch filter compile on their first use, announced: compiling
them too would take ``pip install .`` past 90 s on a 2-core machine
(docs/performance.md, "First run"). A step that fails is reported and leaves the
cache without its loops; the build goes on.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from pathlib import Path

RUNS: tuple[tuple[str, str | None], ...] = (
    ("load-step", None), ("load-step", "mras"), ("paper-startup", None))
"""(scenario, estimator or None for the scenario's own) of the drive runs compiled: those
of ``imekf simulate load-step``, ``--estimator mras`` and ``imekf reproduce``."""


def warm_up(folder: Path, stream=sys.stderr) -> list[str]:
    """Compile what :data:`RUNS` and the CSV formatter need, with imekf's cache under
    ``folder`` (``IMEKF_CACHE_DIR``), as the commands' own first runs do
    (:func:`~imekf.cli.first_run.compile_first`: a few samples of each run, the warm
    marker written); keep only the present ``compiled-<digest>`` folder there.

    Parameters
    ----------
    folder : Path
        The cache's base folder (made if missing).
    stream : text stream
        Where each step's line goes: its time, or why it failed.

    Returns
    -------
    list of str
        The steps that failed, each with the reason.
    """
    folder.mkdir(parents=True, exist_ok=True)
    os.environ["IMEKF_CACHE_DIR"] = str(folder)
    os.environ.pop("NUMBA_CACHE_DIR", None)
    from imekf.cli.first_run import (
        WARM_UP_ROWS,
        compile_first,
        drive_dispatchers,
        drive_loop_kind,
    )
    from imekf.io._csv_format import PRECOMPILED
    from imekf.precompiled import compiled_folder
    from imekf.scenarios.scenario import run_scenario
    from imekf.scenarios.scenario_file import load_scenario

    def formatter() -> None:
        for function, signature in PRECOMPILED:
            function.compile(signature)

    steps = [("CSV formatter", formatter)]
    for name, estimator in RUNS:
        scenario = load_scenario(name)
        if estimator is not None:
            scenario = scenario.with_drive(estimator={"name": estimator})
        short = scenario.shortened(WARM_UP_ROWS * scenario.drive.sample_period)
        kind, part = drive_loop_kind(scenario.drive.estimator.name)

        def drive(short=short, kind=kind, part=part) -> None:
            compile_first(kind, kind, lambda: run_scenario(short, raise_on_divergence=False),
                          drive_dispatchers(), quiet=True, signature_part=part)
        steps.append((f"{name}, {scenario.drive.estimator.name}", drive))
    failures = []
    for label, step in steps:
        start = time.perf_counter()
        try:
            step()
        except Exception as exc:  # noqa: BLE001 -- reported, the build goes on
            failures.append(f"{label}: {type(exc).__name__}: {exc}")
            print(f"imekf warm-up: {failures[-1]}", file=stream, flush=True)
        else:
            print(f"imekf warm-up: {label} in {time.perf_counter() - start:.1f} s",
                  file=stream, flush=True)
    present = compiled_folder()
    for other in folder.iterdir():
        if other != present:
            shutil.rmtree(other, ignore_errors=True)
    return failures


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(f"usage: python -m {__spec__.name} FOLDER")
    sys.exit(1 if warm_up(Path(sys.argv[1]).resolve()) else 0)
