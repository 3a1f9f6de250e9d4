"""The first run's compile step, said once and kept out of the run's progress.

imekf's loops are compiled by Numba on first use and cached on disk
(``cache=True``; ``NUMBA_CACHE_DIR`` or the package's ``__pycache__``). The
first run after an install or an upgrade therefore waits for the compiler.
:func:`compile_first` tells the user before that wait, how long it takes about
and that it happens once, and runs a few samples of the real work to compile
(or load from the cache) every loop the run needs, so that the progress shown
afterwards measures the run alone.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable

COMPILE_SECONDS = {"estimate": 11, "drive": 50, "precompiled": 14}
"""About how long the first compile takes, s, by what is compiled: ``estimate``
(the EKF record loop, or another estimator's) and ``drive`` (the closed loop of
``reproduce``, ``simulate``, ``compare``). Measured on the project's reference
machine (2 shared cores, 2.6 GHz): 8 to 11 s (10.6 s since the record loop holds the
ZOH reuse, :attr:`EkfConfig.zoh_reuse_tolerance`), and 49 s on a quiet machine for the
drive since the loop holds nine estimators and the saturated plant (20 to 29 s
before; docs/performance.md); ``precompiled``: the library of ``imekf estimate``
built ahead of time (:data:`ESTIMATE_LIBRARY`). Only said to the user, never used
for anything else."""

WARM_UP_ROWS = 16
"""Samples of the real data run to compile (or load) the loops before the run."""


def needs_compiling(dispatcher) -> bool:
    """True when a Numba-compiled function has neither a compiled version in memory
    nor a valid one in its on-disk cache (so its first call will compile).

    Parameters
    ----------
    dispatcher : numba.core.registry.CPUDispatcher
        A function decorated with ``@njit(cache=True)``.

    Notes
    -----
    Reads the cache's index through Numba's (private) cache object; the index is
    empty when missing or when the source file changed since it was written.
    Under ``NUMBA_DISABLE_JIT=1`` (plain Python functions) nothing compiles.
    If Numba's internals differ from what is expected, False (no notice).
    """
    if getattr(dispatcher, "overloads", None):
        return False
    try:
        return not dispatcher._cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 -- a private API: no notice rather than a failure
        return False


def compile_first(what: str, dispatchers: Iterable[object], warm_up: Callable[[], object],
                  stream=None, quiet: bool = False) -> float | None:
    """Run ``warm_up`` (a few samples of the real work), announcing the compile if one
    of ``dispatchers`` needs it.

    Parameters
    ----------
    what : {"estimate", "drive"}
        Key of :data:`COMPILE_SECONDS`.
    dispatchers : iterable
        The compiled functions the run calls.
    warm_up : callable
        Runs the work on a few samples; its result is discarded and its
        exceptions are left to the real run (which raises them again with the
        whole data).
    stream : file, optional
        Where the notice goes (stderr by default).
    quiet : bool, optional
        Say nothing (``--no-progress``); the warm-up still runs.

    Returns
    -------
    float or None
        Seconds spent compiling when it compiled, else None.
    """
    stream = sys.stderr if stream is None else stream
    compiling = any(needs_compiling(d) for d in dispatchers)
    if compiling and not quiet:
        stream.write(f"note: first run: compiling imekf's {what} loops, about "
                     f"{COMPILE_SECONDS[what]} s; this happens once (the compiled code is "
                     "cached for the next runs)\n")
        stream.flush()
    start = time.perf_counter()
    try:
        warm_up()
    except Exception:  # noqa: BLE001 -- the real run reports it with the whole data
        pass
    took = time.perf_counter() - start
    if compiling and not quiet:
        stream.write(f"note: compiled in {took:.1f} s\n")
        stream.flush()
    return took if compiling else None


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
            stream.write(f"note: the precompiled code could not be built ({outcome[8:]}); "
                         "the just-in-time compiled code is used instead, and the build is "
                         "not tried again for this version (delete "
                         f"{precompiled.failure_path(library)} to try again)\n")
        stream.flush()
    return outcome in ("loaded", "built")
