"""Compile the suite's loops ahead of the tests on the first run of a version of the
compiled code (an empty cache folder: :func:`imekf.precompiled.compiled_folder`).

Nearly all of such a run's time would be Numba compiling, charged to whichever test
first calls a loop. ``tests/conftest.py`` calls, when the session starts:

- with xdist's workers, :func:`compile_all`: :data:`GROUPS` in two processes side by
  side, waited for before the workers start (no two workers compile the same loop);
- in one process, :func:`start`: :data:`UNITS` (the loops the first tests do not need)
  in a second process while the tests run.

Each leaves a marker in the cache folder (:data:`MARKER`) so that later runs do nothing.
``python tests/compile_ahead.py [GROUP]`` runs the units (or group ``GROUP`` of
:data:`GROUPS`) in this process and prints their times.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

MARKER = "tests-compiled-ahead"
"""The warm-up marker (:func:`imekf.cli.first_run.warm_marker`) written when all units
compiled."""


def _records(n: int = 40):
    import numpy as np

    angle = np.arange(n) * 0.03
    voltage = 100.0 * np.column_stack((np.cos(angle), np.sin(angle)))
    return voltage, np.roll(voltage, 1, axis=0) / 50.0


def batch() -> None:
    """The batch of EKFs: the SIMD lanes and the per-filter path, with and without the
    speed traces (tests/estimators/test_batch*.py, tune and sweep)."""
    import numpy as np

    from imekf.estimators.batch import run_ekf_batch
    from imekf.estimators.batch_lanes import LANES
    from imekf.estimators.ekf import EkfConfig
    from imekf.motor.motor_file import load_motor

    motor = load_motor("motulator-2.2kw")
    voltage, current = _records()
    for keep_speed in (False, True):
        run_ekf_batch(motor, voltage, current, EkfConfig(),
                      initial_state=np.zeros((LANES + 1, 5)), keep_speed=keep_speed)


def record_loops() -> None:
    """The EKF's record loop called directly, with and without the ZOH reuse tolerance,
    and the resistance variants' model (tests/estimators)."""
    import numpy as np

    from imekf.estimators import ekf_kernel as kernel
    from imekf.estimators import filter_model as fm
    from imekf.estimators.ekf import EkfConfig
    from imekf.estimators.variants import resistance_predict
    from imekf.motor.motor_file import load_motor

    motor = load_motor("motulator-2.2kw")
    voltage, current = _records()
    n = len(current)
    for discretization in ("zoh", "euler"):
        config = EkfConfig(discretization=discretization)
        T = config.resolved_sample_period
        outputs = (np.empty((n, 5)), np.empty((n, 5)), np.empty((n, 2)))
        x, P = np.array(config.initial_state), config.initial_covariance_matrix.copy()
        kernel.run_rows(x, P, voltage, current, config.process_noise,
                        config.measurement_covariance, fm.filter_constants(motor.pack(), T),
                        T, config.discretization_code, 0, n, *outputs, np.empty(0))
        kernel.run_sequence(x, P, voltage, current, config.process_noise,
                            config.measurement_covariance, motor.pack(), T,
                            config.discretization_code, 0, n, *outputs, 1.0)
    z = np.array([3.0, -2.0, 0.6, 0.5, 250.0, 4.5, 1.0])
    for rotor_slot in (6, -1):
        resistance_predict(z, 200.0, -100.0, motor.pack(), 1e-4, np.zeros(7),
                           np.zeros((7, 7)), np.zeros(14), 5, rotor_slot)


DRIVE_RUNS = (("load-step", "ekf"), ("load-step", "mras"), ("load-step", "ekf-rs-rr"),
              ("saturation", "ekf-sat"), ("load-step", "ukf"))
"""(scenario, estimator) whose closed loops :func:`drive_loops` compiles: one per family
of estimators (:data:`imekf.cli.first_run.DRIVE_LOOP_KEYS`)."""


def drive_loops() -> None:
    """The closed loop of each family of estimators, as a command's first run compiles it
    (``imekf simulate``, ``compare``; tests/cli, tests/reports)."""
    from imekf.cli.warm_up import drive_step

    for name, estimator in DRIVE_RUNS:
        drive_step(name, estimator)[1]()
    c_in_loop()


def c_in_loop() -> None:
    """The closed loop of the exported C (tests/export/test_sil.py), when a C compiler is
    there to build the C."""
    import shutil

    if not any(shutil.which(cc) for cc in ("gcc", "cc")):
        return
    from imekf.export.sil import c_builder
    from imekf.scenarios.scenario import run_scenario
    from imekf.scenarios.scenario_file import load_scenario

    short = load_scenario("load-step").shortened(0.0016)
    run_scenario(short, raise_on_divergence=False, c_estimator=c_builder("ekf-c"))


def estimate_library() -> None:
    """The ahead-of-time library of ``imekf estimate`` (tests/test_precompiled.py,
    tests/cli)."""
    from imekf.cli.first_run import use_estimate_library

    use_estimate_library(quiet=True)


UNITS = (batch, record_loops)
"""What the second process compiles while a serial suite runs, in this order."""

GROUPS = ((drive_loops, estimate_library), (batch, record_loops))
"""What two processes compile side by side before parallel workers start: about equal
halves of the suite's compiling."""


def main(units=UNITS) -> int:
    from imekf.cli.first_run import warm_marker

    for unit in units:
        start = time.perf_counter()
        unit()
        print(f"{unit.__name__}: {time.perf_counter() - start:.1f} s", flush=True)
    if units == UNITS:
        marker = warm_marker(MARKER)
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.touch()
    return 0


def compile_all(say=print) -> float | None:
    """Compile :data:`GROUPS` in two processes and wait (before xdist's workers start,
    so that they do not compile the same loops side by side), saying so with ``say``;
    the seconds it took, or None when nothing was to be done (the JIT off, or compiled
    already)."""
    if _jit_disabled():
        return None
    from imekf.cli.first_run import warm_marker

    marker = warm_marker(MARKER)
    if marker.exists():
        return None
    say("imekf: first run of this version of the compiled code: compiling the suite's "
        "loops in two processes before the tests start (about 90 s on 2 cores; "
        "tests/compile_ahead.py)")
    start = time.perf_counter()
    processes = [subprocess.Popen([sys.executable, str(Path(__file__)), str(group)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  start_new_session=True) for group in range(len(GROUPS))]
    try:
        codes = [process.wait() for process in processes]
    except BaseException:  # Ctrl-C reaches pytest alone (the compiles have a session
        for process in processes:  # of their own): they end with it, not after it
            stop(process)
        raise
    took = time.perf_counter() - start
    say(f"imekf: compiled in {took:.0f} s")
    if all(code == 0 for code in codes):
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.touch()
    return took


def _jit_disabled() -> bool:
    return os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0")


def start() -> subprocess.Popen | None:
    """Start :func:`main` in a second process when the JIT is on and the units are not
    compiled yet for this version of the code; None when nothing is to be done."""
    if _jit_disabled():
        return None
    from imekf.cli.first_run import warm_marker

    if warm_marker(MARKER).exists():
        return None
    return subprocess.Popen([sys.executable, str(Path(__file__))],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def stop(process: subprocess.Popen | None) -> None:
    """End a compiling process if it still runs (the session is over or interrupted)."""
    if process is not None and process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


if __name__ == "__main__":
    sys.exit(main(GROUPS[int(sys.argv[1])] if len(sys.argv) > 1 else UNITS))
