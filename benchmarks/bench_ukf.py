"""Per-step cost of the UKF's record loop against the EKF kernel's, on the same record.

    python benchmarks/bench_ukf.py [--samples 20000] [--repeats 7] [--out ukf.json]

The record: a loaded steady state of the self-consistent 2.2 kW motor from the
project's plant (tests/sim_data.py: rated load on its rated sinusoidal supply, 12-bit
ADC, 0.02 A noise), sampled at 10 kHz, ``--samples`` rows. On it, in one process, for
the ZOH and the Euler model with :class:`~imekf.estimators.ekf.EkfConfig`'s defaults:

- ``ukf.run_ukf_sequence`` with :class:`~imekf.estimators.ukf.UkfSettings`'s defaults
  (the loop of :func:`~imekf.estimators.ukf.run_ukf`);
- ``ekf_kernel.run_sequence`` (the loop of :func:`~imekf.estimators.ekf.run_ekf`), the
  just-in-time function as the UKF's is, exact ZOH (reuse tolerance 0).

Both write states, covariance diagonals and innovations into arrays allocated once,
both are compiled and run once before timing, and their repeats alternate (UKF, EKF,
UKF, ...) so that a load from other jobs on the machine falls on both; each figure is
the best of ``--repeats`` (the machine may be shared, so the minimum is the figure),
divided by the number of rows. Prints ns per step of each, their ratio and the two
filters' speed estimates at the end (a check that both ran); ``--out`` writes the same
as JSON. Not part of the test suite.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from sim_data import loaded_steady_state_log  # noqa: E402

from imekf.estimators import ekf_kernel as kernel  # noqa: E402
from imekf.estimators import ukf  # noqa: E402
from imekf.estimators.ekf import EkfConfig  # noqa: E402
from imekf.motor.motor_file import load_motor  # noqa: E402

MOTOR = "motulator-2.2kw"
SAMPLE_PERIOD = 1e-4


def ukf_runner(params, voltage, current, config: EkfConfig, settings: ukf.UkfSettings):
    """A function that runs the UKF record loop over the whole record (fresh x0, P0 each
    call, output arrays allocated once), and the array of its states."""
    n = len(current)
    states, diag, innovations = np.empty((n, 5)), np.empty((n, 5)), np.empty((n, 2))
    Q, R = config.process_noise, config.measurement_covariance
    Wm, Wc, spread = settings.weights(ukf.N_STATES)
    buffers = ukf.ukf_buffers()
    x0 = np.array(config.initial_state, dtype=float)
    P0 = config.initial_covariance_matrix

    def run() -> None:
        status, row = ukf.run_ukf_sequence(
            x0.copy(), P0.copy(), voltage, current, Q, R, params, SAMPLE_PERIOD,
            config.discretization_code, 0, n, Wm, Wc, spread, buffers, states, diag,
            innovations)
        if status != ukf.OK:
            raise RuntimeError(f"UKF failed at row {row}: status {status}")

    return run, states


def ekf_runner(params, voltage, current, config: EkfConfig):
    """The same for the EKF kernel's ``run_sequence`` (exact step, no diagnostics)."""
    n = len(current)
    states, diag, innovations = np.empty((n, 5)), np.empty((n, 5)), np.empty((n, 2))
    Q, R = config.process_noise, config.measurement_covariance
    x0 = np.array(config.initial_state, dtype=float)
    P0 = config.initial_covariance_matrix

    def run() -> None:
        status, row = kernel.run_sequence(
            x0.copy(), P0.copy(), voltage, current, Q, R, params, SAMPLE_PERIOD,
            config.discretization_code, 0, n, states, diag, innovations, 0.0)
        if status != kernel.OK:
            raise RuntimeError(f"EKF failed at row {row}: status {status}")

    return run, states


def best_alternating(repeats: int, runs: dict) -> dict:
    """Best wall time, s, of each run over ``repeats`` rounds, the runs alternating."""
    best = {name: math.inf for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=20_000, help="rows of the record")
    parser.add_argument("--repeats", type=int, default=7, help="timed runs of each")
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    args = parser.parse_args(argv)
    if args.samples < 2 or args.repeats < 1:
        parser.error("--samples must be >= 2 and --repeats >= 1")

    motor = load_motor(MOTOR)
    voltage, current, truth = loaded_steady_state_log(
        motor, motor.rated_torque, duration=args.samples * SAMPLE_PERIOD,
        sample_period=SAMPLE_PERIOD)
    voltage, current = np.ascontiguousarray(voltage), np.ascontiguousarray(current)
    params = motor.pack()
    settings = ukf.UkfSettings()
    to_rpm = 60.0 / (2.0 * math.pi * motor.pole_pairs)
    results = {"motor": MOTOR, "samples": args.samples, "repeats": args.repeats,
               "sample_period_s": SAMPLE_PERIOD,
               "ukf_settings": {"alpha": settings.alpha, "beta": settings.beta,
                                "kappa": settings.kappa},
               "python": sys.version.split()[0], "machine": platform.machine(),
               "models": {}}
    for name in ("zoh", "euler"):
        config = EkfConfig(sample_period=SAMPLE_PERIOD, discretization=name)
        run_u, states_u = ukf_runner(params, voltage, current, config, settings)
        run_e, states_e = ekf_runner(params, voltage, current, config)
        run_u()  # compiled (or loaded from the cache) and warmed
        run_e()
        best = best_alternating(args.repeats, {"ukf": run_u, "ekf": run_e})
        ns = {k: 1e9 * v / args.samples for k, v in best.items()}
        entry = {"ukf_ns_per_step": ns["ukf"], "ekf_ns_per_step": ns["ekf"],
                 "ratio_ukf_over_ekf": ns["ukf"] / ns["ekf"],
                 "final_speed_error_rpm": {
                     "ukf": float((states_u[-1, 4] - truth[-1, 4]) * to_rpm),
                     "ekf": float((states_e[-1, 4] - truth[-1, 4]) * to_rpm)}}
        results["models"][name] = entry
        print(f"{name:5s}  UKF {ns['ukf']:8.1f} ns/step   EKF {ns['ekf']:7.1f} ns/step   "
              f"ratio {entry['ratio_ukf_over_ekf']:5.1f}   speed error at the end: "
              f"UKF {entry['final_speed_error_rpm']['ukf']:+.2f} rpm, "
              f"EKF {entry['final_speed_error_rpm']['ekf']:+.2f} rpm")
    if args.out is not None:
        args.out.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    return results


if __name__ == "__main__":
    main()
