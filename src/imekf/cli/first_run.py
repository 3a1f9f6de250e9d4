"""The first run's compile step, said once and kept out of the run's progress.

imekf's loops are compiled by Numba on first use and cached on disk, in the cache folder
of the present version of the code (:func:`imekf.precompiled.compiled_folder`). The
first run after an install, an upgrade or an edit of the compiled code therefore waits
for the compiler. :func:`compile_first` tells the user before that wait, how long it
takes about and that it happens once, and runs a few samples of the real work to
compile (or load from the cache) every loop the run needs, so that the progress shown
afterwards measures the run alone. A warm-up that ran to its end leaves a marker in the
cache folder (:func:`warm_marker`): the next run of that version says nothing.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path

COMPILE_SECONDS = {"estimate": 11, "drive-ekf": 20, "drive": 50, "precompiled": 17}
"""About how long the first compile takes, s, by what is compiled, as measured on the
project's reference machine (2 shared cores, 2.6 GHz; docs/performance.md):

- ``estimate``: the EKF record loop, or another estimator's, 8 to 11 s;
- ``drive-ekf``: the closed loop (``reproduce``, ``simulate``, ``compare``) of the
  paper's EKF, which holds that estimator alone
  (:func:`imekf.estimators.registry.loop_estimator`), 17 to 19 s;
- ``drive``: the closed loop of every other estimator (all nine in one loop, and the
  saturated plant), 49 s on a quiet machine;
- ``precompiled``: the library of ``imekf estimate`` built ahead of time
  (:func:`estimate_library`), 12 to 17 s (17.2 s in a fresh venv).

Only said to the user, never used for anything else."""

COMPILED_WHAT = {"estimate": "estimate loops", "drive-ekf": "closed loop of the paper's EKF",
                 "drive": "closed loop"}
"""What the notice says is compiled, by :data:`COMPILE_SECONDS` key."""

WARM_UP_ROWS = 16
"""Samples of the real data run to compile (or load) the loops before the run."""


def warm_marker(key: str) -> Path:
    """The file that says the warm-up of ``key`` (what a run compiles, e.g.
    ``drive-PaperEkfInLoop``) ran to its end with this version of the code."""
    from imekf.precompiled import compiled_folder

    return compiled_folder() / "warm" / key


def _jit_disabled() -> bool:
    return os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0")


def needs_compiling(key: str, dispatchers: Iterable[object] = (),
                    signature_part: str | None = None) -> bool:
    """True when a run's first call will compile: the JIT is on, none of ``dispatchers``
    holds a compiled version in memory and no earlier warm-up of ``key`` ran to its end
    with this version of the code (:func:`warm_marker`).

    Parameters
    ----------
    key : str
        What the run compiles (a file name).
    dispatchers : iterable
        The Numba functions the run calls (their ``signatures``: the versions compiled or
        loaded in this process).
    signature_part : str, optional
        Only versions whose argument types' text contains this count (a loop compiled
        once per type of one argument: ``"PaperEkfInLoop"``).
    """
    if _jit_disabled():
        return False
    for dispatcher in dispatchers:
        signatures = getattr(dispatcher, "signatures", None) or ()
        if any(signature_part is None or signature_part in str(s) for s in signatures):
            return False
    return not warm_marker(key).exists()


def compile_first(what: str, key: str, warm_up: Callable[[], object],
                  dispatchers: Iterable[object] = (), stream=None, quiet: bool = False,
                  signature_part: str | None = None) -> float | None:
    """Run ``warm_up`` (a few samples of the real work), announcing the compile if it
    needs one (:func:`needs_compiling`); mark ``key`` warm when it ran to its end.

    Parameters
    ----------
    what : {"estimate", "drive-ekf", "drive"}
        Key of :data:`COMPILE_SECONDS`: what the notice says.
    key : str
        What is compiled, as :func:`needs_compiling`.
    warm_up : callable
        Runs the work on a few samples; its result is discarded and its
        exceptions are left to the real run (which raises them again with the
        whole data).
    dispatchers : iterable, optional
        The compiled functions the run calls, as :func:`needs_compiling`.
    stream : file, optional
        Where the notice goes (stderr by default).
    quiet : bool, optional
        Say nothing (for a caller of the library; the ``imekf`` command always says a
        compile, ``--no-progress`` or not); the warm-up still runs.
    signature_part : str, optional
        As :func:`needs_compiling`.

    Returns
    -------
    float or None
        Seconds spent compiling when it compiled, else None.
    """
    stream = sys.stderr if stream is None else stream
    dispatchers = list(dispatchers)
    compiling = needs_compiling(key, dispatchers, signature_part)
    if compiling and not quiet:
        stream.write(f"note: first run: compiling imekf's {COMPILED_WHAT[what]}, about "
                     f"{COMPILE_SECONDS[what]} s; this happens once (the compiled code is "
                     "cached for the next runs)\n")
        stream.flush()
    start = time.perf_counter()
    try:
        warm_up()
    except Exception:  # noqa: BLE001 -- the real run reports it with the whole data
        pass
    else:
        if not _jit_disabled():
            _mark(warm_marker(key))
    took = time.perf_counter() - start
    if compiling and not quiet:
        stream.write(f"note: compiled in {took:.1f} s\n")
        stream.flush()
    return took if compiling else None


def _mark(marker: Path) -> None:
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.touch()
    except OSError:  # a read-only cache: the notice comes again, nothing else changes
        pass


def estimate_dispatchers(estimator: str) -> list[object]:
    """The compiled record loops ``imekf estimate --estimator NAME`` calls, and the CSV
    formatter it writes with."""
    from imekf.io._csv_format import DISPATCHERS

    if estimator == "ekf":
        from imekf.estimators.ekf_kernel import run_sequence

        return [run_sequence, *DISPATCHERS]
    from imekf.estimators.registry import run_record

    return [run_record, *DISPATCHERS]


def drive_dispatchers() -> list[object]:
    """The compiled closed loop of a drive run."""
    from imekf.simulation.drive_loop import run_drive

    return [run_drive]


def drive_loop_kind(estimator: str) -> tuple[str, str]:
    """(:data:`COMPILE_SECONDS` key, signature part) of the closed loop of ``estimator``:
    the paper's EKF has a loop of its own
    (:func:`imekf.estimators.registry.loop_estimator`)."""
    from imekf.estimators.registry import REGISTRY, loop_estimator

    tag = type(loop_estimator(REGISTRY[estimator].code)).__name__
    return ("drive-ekf" if tag == "PaperEkfInLoop" else "drive"), tag


def estimate_library():
    """The paper's EKF record loop and the CSV formatter, compiled ahead of time for
    ``imekf estimate`` (:mod:`imekf.precompiled`): the run then loads no just-in-time
    code for them."""
    from imekf.estimators.ekf_kernel import RUN_SEQUENCE_SIGNATURE, run_sequence
    from imekf.io._csv_format import PRECOMPILED
    from imekf.precompiled import Export, Library

    exports = [Export(run_sequence, RUN_SEQUENCE_SIGNATURE)]
    exports += [Export(function, signature) for function, signature in PRECOMPILED]
    return Library("estimate", tuple(exports))


def use_estimate_library(stream=None, quiet: bool = False) -> bool:
    """Load the library of :func:`estimate_library`, building it on the first run (said
    once, as :func:`compile_first`); True when loaded. A build that fails is said once
    and the just-in-time code is used (the failure is remembered for these sources)."""
    from imekf import precompiled

    stream = sys.stderr if stream is None else stream
    started: list[float] = []

    def on_build() -> None:
        started.append(time.perf_counter())
        if not quiet:
            stream.write(f"note: first run: building imekf's precompiled estimate code, "
                         f"about {COMPILE_SECONDS['precompiled']} s; this happens once "
                         f"(kept in {precompiled.folder()})\n")
            stream.flush()

    library = estimate_library()
    outcome = precompiled.use(library, on_build=on_build)
    if started and not quiet:
        if outcome == "built":
            stream.write(f"note: built in {time.perf_counter() - started[0]:.1f} s\n")
        else:
            reason = outcome.removeprefix("failed: ")
            stream.write(f"note: the precompiled code could not be built ({reason}); "
                         "the just-in-time compiled code is used instead, and the build is "
                         "not tried again for this version (delete "
                         f"{precompiled.failure_path(library)} to try again)\n")
        stream.flush()
    return outcome in ("loaded", "built")
