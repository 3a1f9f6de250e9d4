"""The first run's compile step, said once and kept out of the run's progress.

imekf's loops are compiled by Numba on first use and cached on disk, in the cache folder
of the present version of the code (:func:`imekf.precompiled.compiled_folder`). The
first run after an install, an upgrade or an edit of the compiled code therefore waits
for the compiler.

- :func:`compile_first` tells the user before that wait, how long it takes about and
  that it happens once, and runs a few samples of the real work to compile (or load
  from the cache) every loop the run needs, so that the progress shown afterwards
  measures the run alone. A warm-up that ran to its end leaves a marker in the cache
  folder (:func:`warm_marker`): the next run of that version says nothing.
- :func:`watch_compiles` (the ``imekf`` command turns it on for every command) catches
  every other compile through Numba's event API (``numba.core.event``): a compile
  still running after :data:`NOTICE_AFTER` seconds is said on stderr, with what is
  compiled and about how long it takes (:func:`expected_seconds`), and its end with the
  time it took. The progress lines leave the time spent compiling
  (:func:`imekf.precompiled.compile_seconds`) out of the run's elapsed time and pace
  (:mod:`imekf.cli.progress`).
- :func:`batch_in_background` compiles ``imekf tune --log``'s batch of filters in a
  background process (``python -m imekf.cli.first_run batch``) while the command scores
  its candidates one by one with the record loop compiled at install.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

COMPILE_SECONDS = {"estimate": 20, "precompiled": 25, "batch": 50, "identify": 1,
                   "drive-shared": 12, "drive-ekf": 5, "drive-variants": 17, "drive-flux": 4,
                   "drive-sat": 9, "drive-ukf": 17, "drive-c": 5, "drive": 60}
"""About how long the first compile takes on an idle core, s, by what is compiled, as
measured on the project's reference machine (2 cores, 2.6 GHz; wall time of the first
run in a fresh venv and HOME, the other core idle: ``benchmarks/bench_first_run.py`` and
``benchmarks/compile_families.py``; docs/performance.md, "First run"):

- ``estimate``: the EKF record loop, or another estimator's (22 s in ``tune``'s first
  run, which scores with the log-likelihood too);
- ``precompiled``: the library of ``imekf estimate`` built ahead of time
  (:func:`estimate_library`), 17 to 26 s;
- ``batch``: the batch of filters of ``imekf tune --log``
  (:func:`imekf.estimators.batch.run_ekf_batch`): its lanes path, 51 s (``tune`` scores
  whole groups of lanes, so the per-filter path is not compiled for it; its first run
  compiles them in a background process, :func:`batch_in_background`);
- ``identify``: the model fit of ``imekf identify --test running``, 0.8 s;
- the closed loop (``reproduce``, ``simulate``, ``compare``, ``sweep``), one per family
  of estimators (:func:`imekf.estimators.registry.loop_estimator`): the part every
  family shares (plant, inverter, controller, the loop itself; compiled with the first
  family, then loaded from the cache), ``drive-shared``, 11 to 12 s; then each family's
  estimators: the paper's EKF (``drive-ekf``) 5 s, the EKFs with extra states 17.5 s,
  the current model and MRAS 4 s, the saturation-aware EKF 9.5 s, the UKF 17.4 s;
  ``drive``: the loop of every estimator at once (an estimator of no family).
  A wheel built on the machine (``pip install .``) ships the loops of the paper's EKF,
  MRAS, the EKFs with extra states and the saturation-aware EKF, and ``tune``'s record
  loop, compiled (:mod:`imekf.cli.warm_up`): their first run loads them.

Only said to the user (scaled by the machine's load, :func:`expected_seconds`), never
used for anything else."""

COMPILED_WHAT = {"estimate": "estimate loops", "precompiled": "precompiled estimate code",
                 "batch": "batch of filters", "identify": "identification fits",
                 "drive-ekf": "closed loop of the paper's EKF",
                 "drive-variants": "closed loop of the EKFs with extra states",
                 "drive-flux": "closed loop of the current model and the MRAS",
                 "drive-sat": "closed loop of the saturation-aware EKF",
                 "drive-ukf": "closed loop of the UKF",
                 "drive-c": "closed loop of the exported C (software in the loop)",
                 "drive": "closed loop"}
"""What the notice says is compiled, by :data:`COMPILE_SECONDS` key."""

NOTICE_AFTER = 1.0
"""A compile that :func:`watch_compiles` sees running this long is said, s (waits over
2 s are all said: the notice comes before the wait has lasted 2 s)."""

_FUNCTION_KIND = {"run_drive": "drive", "run_drive_logged": "drive",
                  "run_sequence": "estimate", "run_record": "estimate",
                  "_run_batch": "batch", "run_lanes": "batch", "_simulate": "identify"}
"""The :data:`COMPILE_SECONDS` key of a compiled function, by its name (a closed loop is
``drive-ekf`` when its estimator is the paper's EKF)."""


def expected_seconds(what: str, load: float | None = None, cores: int | None = None
                     ) -> tuple[float, float]:
    """(on an idle core, at the machine's present load) seconds a compile of ``what``
    takes about: :data:`COMPILE_SECONDS`, scaled by the load average over the cores (a
    compile runs on one core; with more runnable processes than cores it gets a share).

    Parameters
    ----------
    what : str
        A :data:`COMPILE_SECONDS` key.
    load : float, optional
        Runnable processes (default: the one-minute load average, 0 where unknown).
    cores : int, optional
        Cores (default: ``os.cpu_count()``).
    """
    idle = float(COMPILE_SECONDS[what])
    if what.startswith("drive") and not _drive_loop_compiled():
        idle += COMPILE_SECONDS["drive-shared"]
    if load is None:
        try:
            load = os.getloadavg()[0]
        except OSError:
            load = 0.0
    cores = cores or os.cpu_count() or 1
    return idle, idle * max(1.0, load / cores)


def _drive_loop_compiled() -> bool:
    """Whether the loop of some family ran here with this version of the code (its warm
    marker, :func:`warm_marker`): the part the families share is then in the cache."""
    try:
        return any((warm_marker("drive").parent).glob("drive-*"))
    except OSError:
        return False


def _about(what: str) -> str:
    idle, now = expected_seconds(what)
    if now > 1.3 * idle:
        return f"about {idle:.0f} s on an idle core, {now:.0f} s at this machine's load"
    return f"about {idle:.0f} s"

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
        stream.write(f"note: first run: compiling imekf's {COMPILED_WHAT[what]}, "
                     f"{_about(what)}; this happens once (the compiled code is cached "
                     "for the next runs)\n")
        stream.flush()
    start = time.perf_counter()
    with _said_here():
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


DRIVE_LOOP_KEYS = {"PaperEkfInLoop": "drive-ekf", "VariantEkfInLoop": "drive-variants",
                   "FluxModelInLoop": "drive-flux", "SaturationEkfInLoop": "drive-sat",
                   "UnscentedInLoop": "drive-ukf", "CInLoop": "drive-c"}
"""The :data:`COMPILE_SECONDS` key of the closed loop of each estimator family, by the type
that names the family (:data:`imekf.estimators.registry.LOOP_FAMILIES`); ``drive`` for
the loop of every estimator."""


def drive_loop_kind(estimator: str, c_in_loop: bool = False) -> tuple[str, str]:
    """(:data:`COMPILE_SECONDS` key, signature part) of the closed loop of ``estimator``:
    each family of estimators has a loop of its own
    (:func:`imekf.estimators.registry.loop_estimator`); ``c_in_loop``: the exported C's
    (:class:`imekf.estimators.c_in_loop.CInLoop`)."""
    from imekf.estimators.c_in_loop import CInLoop
    from imekf.estimators.registry import REGISTRY, loop_estimator

    if c_in_loop:
        return DRIVE_LOOP_KEYS[CInLoop.__name__], CInLoop.__name__
    tag = type(loop_estimator(REGISTRY[estimator].code)).__name__
    return DRIVE_LOOP_KEYS.get(tag, "drive"), tag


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
                         f"{_about('precompiled')}; this happens once "
                         f"(kept in {precompiled.folder()})\n")
            stream.flush()

    library = estimate_library()
    with _said_here():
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


class _CompileWatch:
    """The observer of :func:`watch_compiles` (:func:`imekf.precompiled.observe_compiles`):
    a timer per outermost compile that says it once it has lasted :data:`NOTICE_AFTER`,
    and its end if it was said."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.on = False
        self.stream = None  # None: sys.stderr at the time of writing
        self.timer: threading.Timer | None = None
        self.said = False
        self.said_by_caller = 0
        self.kind = ""

    def begin(self, data: dict) -> None:
        with self.lock:
            self.said = False
            self.kind = _compiled_kind(data)
            if self.on and not self.said_by_caller:
                self.timer = threading.Timer(NOTICE_AFTER, self._say, (self.kind,))
                self.timer.daemon = True
                self.timer.start()

    def _write(self, text: str) -> None:
        stream = sys.stderr if self.stream is None else self.stream
        try:
            stream.write(text)
            stream.flush()
        except (OSError, ValueError):  # a closed stream: the compile goes on regardless
            pass

    def _say(self, what: str) -> None:
        with self.lock:
            if self.timer is None:
                return
            self.said = True
            how_long = _about(what) if what in COMPILE_SECONDS else "time not known"
            self._write(f"note: compiling imekf's {COMPILED_WHAT.get(what, what)} (first use "
                        f"of this version), {how_long}; this happens once (the compiled "
                        "code is cached for the next runs)\n")

    def end(self, seconds: float) -> None:
        with self.lock:
            if self.timer is not None:
                self.timer.cancel()
                self.timer = None
            if self.said:
                self._write(f"note: compiled in {seconds:.1f} s\n")
            self.said = False
            if self.on and self.kind.startswith("drive") and not _jit_disabled():
                _mark(warm_marker(self.kind))  # its shared part is in the cache now


_WATCH = _CompileWatch()


@contextlib.contextmanager
def _said_here() -> Iterator[None]:
    """The compiles within are said by the caller: :func:`watch_compiles` stays silent."""
    with _WATCH.lock:
        _WATCH.said_by_caller += 1
    try:
        yield
    finally:
        with _WATCH.lock:
            _WATCH.said_by_caller -= 1


def _compiled_kind(data: dict) -> str:
    """The :data:`COMPILE_SECONDS` key of the function a compile event is for (its name
    if it has none)."""
    dispatcher = data.get("dispatcher")
    name = getattr(getattr(dispatcher, "py_func", None), "__name__", "code")
    kind = _FUNCTION_KIND.get(name, name)
    if kind == "drive":
        arguments = str(data.get("args", ""))
        return next((key for tag, key in DRIVE_LOOP_KEYS.items() if tag in arguments),
                    kind)
    return kind


def watch_compiles(stream=None) -> None:
    """Say every compile that lasts :data:`NOTICE_AFTER` or more, with what is compiled,
    about how long it takes, and its end.

    Parameters
    ----------
    stream : file, optional
        Where the notices go (by default ``sys.stderr`` as it is when one is written).
    """
    from imekf.precompiled import observe_compiles

    _WATCH.on, _WATCH.stream = True, stream
    observe_compiles(_WATCH)


BACKGROUND = "IMEKF_COMPILE_IN_BACKGROUND"
"""``0`` in the environment: ``imekf tune --log`` compiles the batch of filters in its own
process on its first generation, announced, instead of :func:`batch_in_background`."""


def batch_in_background(stream=None, quiet: bool = False) -> Callable[[], bool]:
    """For ``imekf tune --log``: whether each generation can run as one batch of filters
    in SIMD lanes (:func:`imekf.estimators.batch_lanes.run_lanes`), as a function asked
    before each generation.

    Compiled (loaded in this process, or its warm marker written): always. Not compiled
    yet: a background process compiles it into the cache (:func:`compile_batch`, said
    once on ``stream``; one process at a time, started with the lowest priority) and the
    function answers True once its marker is written, so that the generations before
    run each candidate alone through the record loop (shipped compiled by the install),
    with nothing to wait for. Under ``NUMBA_DISABLE_JIT`` or with :data:`BACKGROUND`
    ``0``: always (the first generation then compiles it here).
    """
    from imekf.estimators.batch_lanes import run_lanes

    if (_jit_disabled() or os.environ.get(BACKGROUND, "1").strip() == "0"
            or not needs_compiling("batch", [run_lanes])):
        return lambda: True
    marker = warm_marker("batch")
    started = _start_background(marker.with_name("batch.compiling"))
    if not quiet:
        stream = sys.stderr if stream is None else stream
        idle, _ = expected_seconds("batch")
        stream.write("note: first run: imekf's batch of filters is compiled in a background "
                     f"process{'' if started else ' (started by an earlier run)'}, about "
                     f"{idle:.0f} s on an idle core, once; until it is ready each candidate "
                     "runs alone (nothing to wait for, about 3 times slower)\n")
        stream.flush()
    return marker.exists


def _start_background(lock: Path) -> bool:
    """Start ``python -m imekf.cli.first_run batch`` detached, unless the process named in
    ``lock`` still runs; True when started."""
    import subprocess

    try:
        pid = int(lock.read_text(encoding="utf-8").split()[0])
        os.kill(pid, 0)
        return False  # still compiling
    except (OSError, ValueError, IndexError):
        pass
    try:
        process = subprocess.Popen(
            [sys.executable, "-m", "imekf.cli.first_run", "batch"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True)
    except OSError:  # no process: the first generation that uses the lanes compiles them
        return False
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
        lock.write_text(f"{process.pid}\n", encoding="utf-8")
    except OSError:
        pass
    return True


def compile_batch() -> None:
    """Compile (or load) the batch of filters in SIMD lanes for the types ``imekf tune
    --log`` gives it (:meth:`imekf.tune.log_source.LogSource.score`), on a few samples,
    and write its warm marker (:func:`warm_marker` ``("batch")``)."""
    import numpy as np

    from imekf.estimators.batch import run_ekf_batch
    from imekf.estimators.batch_lanes import LANES
    from imekf.estimators.ekf import EkfConfig
    from imekf.motor.motor_file import load_motor

    angle = np.arange(WARM_UP_ROWS) * 0.03
    voltage = 100.0 * np.column_stack((np.cos(angle), np.sin(angle)))
    current = np.roll(voltage, 1, axis=0) / 50.0
    config = EkfConfig(sample_period=1e-4)
    run_ekf_batch(load_motor("motulator-2.2kw"), voltage, current, config,
                  process_noise=np.tile(np.diag(config.process_noise), (LANES, 1)),
                  measurement_noise=np.tile(np.diag(config.measurement_covariance), (LANES, 1)),
                  initial_covariance=np.tile(config.initial_covariance, (LANES, 1)),
                  keep_speed=True)
    _mark(warm_marker("batch"))


if __name__ == "__main__":  # the background process of batch_in_background
    if sys.argv[1:] != ["batch"]:
        sys.exit(f"usage: python -m {__spec__.name} batch")
    with contextlib.suppress(OSError):
        os.nice(19)
    try:
        compile_batch()
    finally:
        with contextlib.suppress(OSError):
            warm_marker("batch").with_name("batch.compiling").unlink()
