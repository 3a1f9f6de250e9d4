"""Per-step cost of the speed and flux EKF: the compiled kernel, filterpy, plain NumPy, batches.

    python benchmarks/bench_ekf.py [--samples 200000] [--reference-samples 3000]
                                   [--batch-samples 1000] [--batch-sizes 1000 10000]
                                   [--repeats 5] [--clock wall|cpu] [--json out.json]
                                   [--reuse-tolerance 1.0] [--no-batch]

One run, one data set: a loaded steady state of the self-consistent 2.2 kW motor
from the project's plant (tests/sim_data.py: rated load on a sinusoidal supply,
12-bit ADC, 0.02 A noise), sampled at 10 kHz. Measured, each as the best of
``--repeats`` runs (the machine may be shared, so the minimum is the figure):

(a) the compiled kernel (``ekf_kernel.run_sequence``, the loop of
    :func:`imekf.estimators.ekf.run_ekf`), Euler and ZOH models, over
    ``--samples`` samples, writing states, covariance diagonals and innovations
    into arrays allocated once (as (b) and (c) write into theirs); and
    ``run_ekf`` itself, which allocates its result arrays on every call (the
    first touch of fresh memory is slow on this VM, see docs/performance.md);
(b) filterpy's ``ExtendedKalmanFilter`` driven with the same f and Jacobian
    (the project's filter models, called from ``predict_x``) and the same
    Q, R, P0 and x0, over the first ``--reference-samples`` samples (the
    measurement goes in as a (2, 1) column: a 1-D vector silently corrupts x);
(c) a plain NumPy EKF written below (general 5 x 5 products, Joseph form,
    Cholesky check) on the same models, same samples as (b);
(d) the compiled pieces of one step alone, each in its own compiled loop, and
    the step without its health check (what the check costs inside the step);
(f) the ZOH model with its coefficients reused, ``EkfConfig.zoh_reuse_tolerance`` =
    ``--reuse-tolerance`` (an approximation, ``filter_model.reused_zoh_model``):
    ``run_sequence`` timed with it, alternately with the exact ZOH (a), against the
    same filterpy run; how often it computes the coefficients and how far its
    estimates move from the exact filter's, on the benchmark's record and, against
    the plant's true speed and flux, on the closed-loop logs of three shipped
    scenarios (a ramp at no load, a loaded ramp into field weakening, low speed
    and standstill under load) run through ``run_ekf`` with each scenario's EKF
    settings;
(e) :func:`imekf.estimators.batch.run_ekf_batch` with N filters on one shared
    record of ``--batch-samples`` samples, 1 and 2 Numba threads: the
    per-filter path (every filter through ``run_rows``, ``lanes=False``)
    and the lane path (groups of ``batch_lanes.LANES`` filters in SIMD lanes,
    what ``run_ekf_batch`` uses for N >= LANES).

It checks that (b), (c) and a batch member give the kernel's estimates (prints
the largest difference) and prints the ratios (``--no-batch`` leaves out (e)).
``--clock cpu`` times the single-threaded parts (a, b, c, d, f) by the calling
thread's CPU time instead of the wall clock: on a machine shared with other jobs
that leaves out the time the thread waits for a core (the batches always use the
wall clock). Not part of the test suite.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from sim_data import loaded_steady_state_log  # noqa: E402

from imekf.estimators import ekf_kernel as kernel  # noqa: E402
from imekf.estimators.batch import run_ekf_batch  # noqa: E402
from imekf.estimators.batch_lanes import LANES  # noqa: E402
from imekf.estimators.ekf import (  # noqa: E402
    MEASURED_ZOH_REUSE_TOLERANCE,
    EkfConfig,
    run_ekf,
)
from imekf.estimators.filter_model import (  # noqa: E402
    euler_predict,
    filter_constants,
    model,
    predict,
    zoh_predict,
)
from imekf.motor.motor_file import load_motor  # noqa: E402

MODELS = {"euler": euler_predict, "zoh": zoh_predict}
H = np.hstack([np.eye(2), np.zeros((2, 3))])


CLOCK = {"wall": time.perf_counter, "cpu": time.thread_time}
_clock = time.perf_counter


def best_of(repeats: int, fn, clock=None) -> float:
    """Smallest time of ``repeats`` calls of fn(), s (the ``--clock`` unless given)."""
    clock = clock or _clock
    best = math.inf
    for _ in range(repeats):
        start = clock()
        fn()
        best = min(best, clock() - start)
    return best


def estimates(result) -> np.ndarray:
    return np.column_stack([result.stator_current, result.rotor_flux, result.electrical_speed])


_OUTPUTS: dict = {}


def kernel_run(params, voltage, current, config: EkfConfig) -> None:
    """The compiled kernel (run_sequence) over the record, writing what run_ekf
    returns (states, covariance diagonals, innovations) into arrays allocated
    once, as the references write into theirs."""
    n = len(current)
    if _OUTPUTS.get("rows") != n:
        _OUTPUTS.update(rows=n, arrays=(np.empty((n, 5)), np.empty((n, 5)), np.empty((n, 2))))
    kernel.run_sequence(np.array(config.initial_state), config.initial_covariance_matrix,
                        voltage, current, config.process_noise, config.measurement_covariance,
                        params, config.resolved_sample_period, config.discretization_code, 0, n,
                        *_OUTPUTS["arrays"], config.zoh_reuse_tolerance)


def best_alternating(repeats: int, runs: dict) -> dict:
    """The smallest time (s) of each of ``runs`` (name: fn), the runs timed in turn in
    each of ``repeats`` rounds (so that a change of the machine's load hits all)."""
    best = dict.fromkeys(runs, math.inf)
    for _ in range(repeats):
        for name, fn in runs.items():
            start = _clock()
            fn()
            best[name] = min(best[name], _clock() - start)
    return best


def filterpy_run(params, voltage, current, config: EkfConfig) -> np.ndarray:
    """filterpy's EKF with the project's model as f (predict_x) and its Jacobian as F."""
    from filterpy.kalman import ExtendedKalmanFilter

    model = MODELS[config.discretization]
    T = config.resolved_sample_period
    ekf = ExtendedKalmanFilter(dim_x=5, dim_z=2)
    ekf.x = np.array(config.initial_state).reshape(5, 1)
    ekf.P = config.initial_covariance_matrix
    ekf.Q = config.process_noise
    ekf.R = config.measurement_covariance

    def predict_x(u):
        x_pred, F = np.empty(5), np.empty((5, 5))
        model(ekf.x.ravel(), u[0], u[1], params, T, x_pred, F)
        ekf.F = F  # predict() then forms P = F P F^T + Q
        ekf.x = x_pred.reshape(5, 1)

    ekf.predict_x = predict_x

    def hx(x):
        return H @ x

    def h_jacobian(x):
        return H

    out = np.empty((len(current), 5))
    ekf.update(current[0].reshape(2, 1), h_jacobian, hx)
    out[0] = ekf.x.ravel()
    for k in range(1, len(current)):
        ekf.predict(u=voltage[k - 1])
        ekf.update(current[k].reshape(2, 1), h_jacobian, hx)
        out[k] = ekf.x.ravel()
    return out


def numpy_run(params, voltage, current, config: EkfConfig) -> np.ndarray:
    """A plain NumPy EKF: general products, Joseph form, Cholesky health check."""
    model = MODELS[config.discretization]
    T = config.resolved_sample_period
    Q, R = config.process_noise, config.measurement_covariance
    eye = np.eye(5)
    x = np.array(config.initial_state)
    P = config.initial_covariance_matrix
    x_pred, F = np.empty(5), np.empty((5, 5))
    out = np.empty((len(current), 5))
    for k in range(len(current)):
        if k > 0:
            model(x, voltage[k - 1, 0], voltage[k - 1, 1], params, T, x_pred, F)
            x = x_pred.copy()
            P = F @ P @ F.T + Q
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        x = x + K @ (current[k] - H @ x)
        IKH = eye - K @ H
        P = IKH @ P @ IKH.T + K @ R @ K.T
        P = 0.5 * (P + P.T)
        np.linalg.cholesky(P)
        out[k] = x
    return out


# --- the pieces of one step, each alone in a compiled loop ------------------------------
# (compiled as the kernel is; the covariance prediction and the correction are chained,
# each call on the result of the previous one, as in the filter)

_PIECE = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}


@njit(**_PIECE)
def _loop_model(discretization, states, voltage, constants, T):
    total = 0.0
    for k in range(states.shape[0]):
        x = (states[k, 0], states[k, 1], states[k, 2], states[k, 3], states[k, 4])
        prediction, rows = model(discretization, x, voltage[k, 0], voltage[k, 1], constants, T)
        total += prediction[0] + rows[4] + rows[19]
    return total


@njit(**_PIECE)
def _loop_covariance(n, P0, jacobian, Q):
    p, q = kernel.lower_triangle(P0), kernel.lower_triangle(Q)
    rows = (jacobian[0, 0], jacobian[0, 1], jacobian[0, 2], jacobian[0, 3], jacobian[0, 4],
            jacobian[1, 0], jacobian[1, 1], jacobian[1, 2], jacobian[1, 3], jacobian[1, 4],
            jacobian[2, 0], jacobian[2, 1], jacobian[2, 2], jacobian[2, 3], jacobian[2, 4],
            jacobian[3, 0], jacobian[3, 1], jacobian[3, 2], jacobian[3, 3], jacobian[3, 4])
    for _ in range(n):
        p = kernel.covariance_prediction(p, rows, q)
    return p[0]


@njit(**_PIECE)
def _loop_update(states, current, P0, R):
    x = (states[0, 0], states[0, 1], states[0, 2], states[0, 3], states[0, 4])
    p, r = kernel.lower_triangle(P0), (R[0, 0], R[1, 0], R[1, 1])
    for k in range(states.shape[0]):
        x, p, _, _ = kernel.correction(x, p, current[k, 0], current[k, 1], r)
    return x[4] + p[14]


@njit(**_PIECE)
def _loop_health(states, P):
    p = kernel.lower_triangle(P)
    failures = 0
    for k in range(states.shape[0]):
        x = (states[k, 0], states[k, 1], states[k, 2], states[k, 3], states[k, 4])
        # P made to depend on the row (one product and sum; 0 * x is not folded): a
        # constant P would let the compiler take its whole test out of the loop
        p = (p[0] + 0.0 * x[0],) + p[1:]
        failures += kernel.step_status(x, p, True) != kernel.OK
    return failures


@njit(**_PIECE)
def _loop_without_health(x, P, voltage, current, Q, R, constants, T, discretization, states,
                         covariance_diagonal, innovations):
    """run_rows's loop (outputs as kernel_run writes them) without the health check:
    timing only, to see what the check costs inside the step."""
    q, r = kernel.lower_triangle(Q), (R[0, 0], R[1, 0], R[1, 1])
    state = (x[0], x[1], x[2], x[3], x[4])
    p = kernel.lower_triangle(P)
    for k in range(current.shape[0]):
        if k > 0:
            state, p = kernel._prediction(state, p, voltage[k - 1, 0], voltage[k - 1, 1], q,
                                          constants, T, discretization)
        state, p, e, ok = kernel.update(state, p, current[k, 0], current[k, 1], r)
        if not ok:
            break
        for i in range(5):
            states[k, i] = state[i]
        covariance_diagonal[k, 0] = p[0]
        covariance_diagonal[k, 1] = p[2]
        covariance_diagonal[k, 2] = p[5]
        covariance_diagonal[k, 3] = p[9]
        covariance_diagonal[k, 4] = p[14]
        innovations[k, 0] = e[0]
        innovations[k, 1] = e[1]
    return state[4]


def components(motor, voltage, current, result, repeats: int) -> dict:
    """ns per call of each piece of a step."""
    config = result.config
    T = config.resolved_sample_period
    params = motor.pack()
    constants = filter_constants(params, T)
    states = np.ascontiguousarray(estimates(result))
    n = len(states)
    x_end, P0 = np.array(config.initial_state), config.initial_covariance_matrix.copy()
    outputs = (np.empty((n, 5)), np.empty((n, 5)), np.empty((n, 2)))
    x_start, P_start = np.array(config.initial_state), config.initial_covariance_matrix
    kernel.run_sequence(x_end, P0, voltage, current, config.process_noise,  # P0: final P
                        config.measurement_covariance, params, T, config.discretization_code,
                        0, n, np.empty((n, 5)), np.empty((n, 5)), np.empty((n, 2)), 0.0)
    x_pred, F = np.empty(5), np.empty((5, 5))
    predict(config.discretization_code, x_end, voltage[-1, 0], voltage[-1, 1], params, T,
            x_pred, F)
    Q, R = config.process_noise, config.measurement_covariance
    code = config.discretization_code
    runs = {
        f"{config.discretization} model (prediction + Jacobian)":
            lambda: _loop_model(code, states, voltage, constants, T),
        "covariance prediction F P F^T + Q": lambda: _loop_covariance(n, P0, F, Q),
        "measurement update (gain, state, Joseph)": lambda: _loop_update(states, current, P0, R),
        "health check (finite x, P positive definite)": lambda: _loop_health(states, P0),
        "step without the health check": lambda: _loop_without_health(
            x_start, P_start, voltage, current, Q, R, constants, T, code, *outputs),
    }
    for fn in runs.values():
        fn()  # compile or load
    return {name: best_of(repeats, fn) / n * 1e9 for name, fn in runs.items()}


def computed_steps(speed: np.ndarray, tolerance: float) -> int:
    """How many times ``run_rows`` computes the ZOH coefficients over a record whose
    speed estimates are ``speed``: the grid point of the speed before each step
    (``filter_model.zoh_reuse_anchor``), the two last ones kept."""
    anchors = 2.0 * tolerance * np.floor(speed[:-1] / (2.0 * tolerance) + 0.5)
    changes = np.flatnonzero(np.diff(anchors)) + 1
    current, other, count = anchors[0], anchors[0], 1
    for now in anchors[changes]:
        if now == other:
            current, other = other, current
        else:
            current, other, count = now, current, count + 1
    return count


def moved(reused, exact, skip: int = 0) -> dict:
    """Largest differences of two results' estimates (from row ``skip``)."""
    return {"speed_rad_s": float(np.abs(reused.electrical_speed[skip:]
                                        - exact.electrical_speed[skip:]).max()),
            "flux_wb": float(np.abs(reused.rotor_flux[skip:] - exact.rotor_flux[skip:]).max()),
            "current_a": float(np.abs(reused.stator_current[skip:]
                                      - exact.stator_current[skip:]).max())}


def rms_errors(result, speed, flux, skip: int) -> tuple[float, float]:
    """RMS error of the speed (electrical rad/s) and flux (Wb, vector) estimates against
    the true ones, from row ``skip``."""
    return (float(np.sqrt(np.mean((result.electrical_speed[skip:] - speed[skip:]) ** 2))),
            float(np.sqrt(np.mean(np.sum((result.rotor_flux[skip:] - flux[skip:]) ** 2,
                                         axis=1)))))


def reuse_accuracy(motor, voltage, current, truth, tolerance: float) -> dict:
    """(f) on the benchmark's record: how often the coefficients are computed, how far
    the estimates move from the exact filter's (all rows; after the first 0.1 s, where
    the filter has converged from zero) and both filters' errors against the plant's
    true states (second half of the record)."""
    exact = run_ekf(motor, voltage, current, EkfConfig(discretization="zoh"))
    reused = run_ekf(motor, voltage, current,
                     EkfConfig(discretization="zoh", zoh_reuse_tolerance=tolerance))
    n = len(current)
    settled = int(round(0.1 / exact.config.resolved_sample_period))
    return {"tolerance_rad_s": tolerance,
            "computed_fraction": computed_steps(reused.electrical_speed, tolerance) / n,
            "max_moved": moved(reused, exact), "max_moved_after_0.1_s": moved(reused, exact,
                                                                            settled),
            "rms_error_exact_speed_rad_s_flux_wb": rms_errors(exact, truth[:, 4],
                                                              truth[:, 2:4], n // 2),
            "rms_error_reuse_speed_rad_s_flux_wb": rms_errors(reused, truth[:, 4],
                                                              truth[:, 2:4], n // 2)}


REUSE_SCENARIOS = ("paper-startup", "field-weakening", "low-speed")
"""Shipped scenarios whose closed-loop logs (f) runs the reuse on: a ramp to 1500 rpm at
no load, a ramp to twice rated speed with a load (field weakening), 30 rpm and standstill
under half load."""


def reuse_on_scenarios(tolerance: float) -> list[dict]:
    """(f) on closed-loop logs: each scenario run in closed loop with its own settings
    (the exact filter in the loop), its applied voltage and sampled current then run
    through run_ekf with the scenario's EKF settings, exact and reused; errors against
    the plant's true speed and flux after the first 0.1 s (the filter starts from zero)."""
    from imekf.scenarios.scenario import run_scenario
    from imekf.scenarios.scenario_file import load_scenario

    rows = []
    for name in REUSE_SCENARIOS:
        scenario = load_scenario(name)
        drive = run_scenario(scenario)
        config = drive.config.estimator.ekf
        exact = run_ekf(scenario.motor, drive.applied_voltage, drive.sampled_current, config)
        reused = run_ekf(scenario.motor, drive.applied_voltage, drive.sampled_current,
                         config.with_changes(zoh_reuse_tolerance=tolerance))
        skip = int(round(0.1 / config.resolved_sample_period))
        n = len(drive.time)
        rows.append({
            "scenario": name, "rows": n, "tolerance_rad_s": tolerance,
            "speed_range_rad_s": [float(drive.electrical_speed.min()),
                                  float(drive.electrical_speed.max())],
            "computed_fraction": computed_steps(reused.electrical_speed, tolerance) / n,
            "max_moved_after_0.1_s": moved(reused, exact, skip),
            "rms_error_exact_speed_rad_s_flux_wb": rms_errors(
                exact, drive.electrical_speed, drive.rotor_flux, skip),
            "rms_error_reuse_speed_rad_s_flux_wb": rms_errors(
                reused, drive.electrical_speed, drive.rotor_flux, skip),
        })
    return rows


def machine() -> dict:
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": model, "nproc": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__,
            "numba_threads": numba.config.NUMBA_NUM_THREADS,
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", "")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=200_000)
    parser.add_argument("--reference-samples", type=int, default=3000)
    parser.add_argument("--batch-samples", type=int, default=1000)
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[1000, 10_000])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--clock", choices=sorted(CLOCK), default="wall",
                        help="time the single-threaded parts by the wall clock (default) "
                             "or the thread's CPU time")
    parser.add_argument("--reuse-tolerance", type=float, default=MEASURED_ZOH_REUSE_TOLERANCE,
                        help="EkfConfig.zoh_reuse_tolerance of (f), electrical rad/s")
    parser.add_argument("--no-batch", action="store_true", help="leave out the batches (e)")
    parser.add_argument("--json", help="write the figures as JSON to this path")
    args = parser.parse_args()
    global _clock
    _clock = CLOCK[args.clock]

    start = time.perf_counter()
    motor = load_motor("motulator-2.2kw")
    T = EkfConfig().resolved_sample_period
    voltage, current, truth = loaded_steady_state_log(motor, motor.rated_torque,
                                                      duration=args.samples * T, settle=0.5)
    params = motor.pack()
    report = {"machine": machine(), "clock": args.clock, "samples": len(current), "kernel": {},
              "filterpy": {}, "numpy": {}, "components": {}, "batch": []}
    print(f"data: {len(current)} samples of the loaded 2.2 kW motor at 10 kHz "
          f"({time.perf_counter() - start:.1f} s to simulate)")
    m = report["machine"]
    print(f"clock: {args.clock}; machine: {m['cpu']}, {m['nproc']} CPUs, numba {m['numba']}, "
          f"numpy {m['numpy']}, python {m['python']}")

    n_ref = min(args.reference_samples, len(current))
    reuse_config = EkfConfig(discretization="zoh", zoh_reuse_tolerance=args.reuse_tolerance)
    for name in ("euler", "zoh"):
        config = EkfConfig(discretization=name)
        run_ekf(motor, voltage[:10], current[:10], config)  # compile or load
        runs = {name: lambda c=config: kernel_run(params, voltage, current, c)}
        if name == "zoh":
            run_ekf(motor, voltage[:10], current[:10], reuse_config)
            runs["reuse"] = lambda: kernel_run(params, voltage, current, reuse_config)
        best = best_alternating(args.repeats, runs)
        kernel_ns = best[name] / len(current) * 1e9
        whole_ns = best_of(args.repeats, lambda c=config: run_ekf(motor, voltage, current, c)
                           ) / len(current) * 1e9
        result = run_ekf(motor, voltage, current, config)
        ours = estimates(result)[:n_ref]
        scale = np.abs(ours).max(axis=0)
        fp_seconds = best_of(min(args.repeats, 3),
                             lambda c=config: filterpy_run(params, voltage[:n_ref],
                                                           current[:n_ref], c))
        fp = filterpy_run(params, voltage[:n_ref], current[:n_ref], config)
        np_seconds = best_of(min(args.repeats, 3),
                             lambda c=config: numpy_run(params, voltage[:n_ref],
                                                        current[:n_ref], c))
        npy = numpy_run(params, voltage[:n_ref], current[:n_ref], config)
        report["kernel"][name] = {"ns_per_step": kernel_ns, "run_ekf_ns_per_step": whole_ns}
        report["filterpy"][name] = {
            "ns_per_step": fp_seconds / n_ref * 1e9,
            "ratio_to_kernel": fp_seconds / n_ref * 1e9 / kernel_ns,
            "max_scaled_difference": float((np.abs(fp - ours) / scale).max()),
            "max_speed_difference_rad_s": float(np.abs(fp[:, 4] - ours[:, 4]).max()),
        }
        report["numpy"][name] = {
            "ns_per_step": np_seconds / n_ref * 1e9,
            "ratio_to_kernel": np_seconds / n_ref * 1e9 / kernel_ns,
            "max_scaled_difference": float((np.abs(npy - ours) / scale).max()),
            "max_speed_difference_rad_s": float(np.abs(npy[:, 4] - ours[:, 4]).max()),
        }
        report["components"][name] = components(motor, voltage, current, result, args.repeats)
        if name == "zoh":
            reuse = {"ns_per_step": best["reuse"] / len(current) * 1e9}
            reuse["ratio_filterpy_to_it"] = report["filterpy"]["zoh"]["ns_per_step"] / reuse[
                "ns_per_step"]
            reuse.update(reuse_accuracy(motor, voltage, current, truth, args.reuse_tolerance))
            report["zoh_reuse"] = reuse
    report["zoh_reuse_scenarios"] = reuse_on_scenarios(args.reuse_tolerance)

    max_threads = numba.config.NUMBA_NUM_THREADS
    threads = sorted({1, min(2, max_threads)})
    record_v = voltage[:args.batch_samples]
    record_i = current[:args.batch_samples]
    for name in () if args.no_batch else ("euler", "zoh"):
        config = EkfConfig(discretization=name)
        single = run_ekf(motor, record_v, record_i, config)
        for path in ("filters", "lanes"):
            lanes = path == "lanes"
            run_ekf_batch(motor, record_v, record_i, config, initial_state=np.zeros((16, 5)),
                          lanes=lanes)
            for n_filters in args.batch_sizes:
                x0 = np.zeros((n_filters, 5))
                for t in threads:
                    def timed(c=config, x0=x0, t=t, lanes=lanes):
                        return run_ekf_batch(motor, record_v, record_i, c, initial_state=x0,
                                             threads=t, lanes=lanes)

                    seconds = best_of(max(1, min(args.repeats, 2)), timed,
                                      clock=time.perf_counter)
                    batch = run_ekf_batch(motor, record_v, record_i, config,
                                          initial_state=x0[:16], keep_speed=True)
                    report["batch"].append({
                        "discretization": name, "path": path, "filters": n_filters,
                        "threads": t, "samples": len(record_i),
                        "ns_per_filter_step": seconds / (n_filters * len(record_i)) * 1e9,
                        "member_max_speed_difference_rad_s": float(
                            np.abs(batch.speed - single.electrical_speed).max()),
                    })

    print()
    print(f"{'':44s}{'euler':>12s}{'zoh':>12s}")
    row = "{:44s}{:>12s}{:>12s}"
    k, f, p = report["kernel"], report["filterpy"], report["numpy"]
    print(row.format("kernel, run_sequence (ns/step)", *(f"{k[d]['ns_per_step']:.0f}"
                                                          for d in ("euler", "zoh"))))
    print(row.format("  run_ekf, new result arrays (ns/step)",
                     *(f"{k[d]['run_ekf_ns_per_step']:.0f}" for d in ("euler", "zoh"))))
    print(row.format("filterpy ExtendedKalmanFilter (ns/step)",
                     *(f"{f[d]['ns_per_step']:.0f}" for d in ("euler", "zoh"))))
    print(row.format("  ratio filterpy / kernel", *(f"{f[d]['ratio_to_kernel']:.0f}x"
                                                    for d in ("euler", "zoh"))))
    print(row.format("  max scaled difference of estimates",
                     *(f"{f[d]['max_scaled_difference']:.1e}" for d in ("euler", "zoh"))))
    print(row.format("plain NumPy (ns/step)", *(f"{p[d]['ns_per_step']:.0f}"
                                                for d in ("euler", "zoh"))))
    print(row.format("  ratio NumPy / kernel", *(f"{p[d]['ratio_to_kernel']:.0f}x"
                                                 for d in ("euler", "zoh"))))
    print(row.format("  max scaled difference of estimates",
                     *(f"{p[d]['max_scaled_difference']:.1e}" for d in ("euler", "zoh"))))
    print("pieces of a step, alone (ns/call):")
    for piece in report["components"]["euler"]:
        values = [report["components"][d].get(piece.replace("euler", d), math.nan)
                  for d in ("euler", "zoh")]
        label = piece.replace("euler model", "model")
        print(row.format("  " + label[:42], *(f"{v:.0f}" for v in values)))
    z = report["zoh_reuse"]
    print(f"ZOH, coefficients reused within {z['tolerance_rad_s']:g} rad/s "
          f"(EkfConfig.zoh_reuse_tolerance, an approximation):")
    print(f"  {z['ns_per_step']:.0f} ns/step, {z['ratio_filterpy_to_it']:.0f}x filterpy "
          f"(exact ZOH {k['zoh']['ns_per_step']:.0f} ns, timed in turn with it); coefficients "
          f"computed at {100 * z['computed_fraction']:.2f} % of the steps")
    for label, key in (("all rows", "max_moved"), ("after 0.1 s", "max_moved_after_0.1_s")):
        m = z[key]
        print(f"  estimates moved by up to {m['speed_rad_s']:.1e} rad/s, "
              f"{m['flux_wb']:.1e} Wb, {m['current_a']:.1e} A ({label})")
    (es, ef), (rs, rf) = (z["rms_error_exact_speed_rad_s_flux_wb"],
                          z["rms_error_reuse_speed_rad_s_flux_wb"])
    print(f"  rms error against the true states (second half): speed {es:.6f} rad/s exact, "
          f"{rs:.6f} reused; flux {ef:.6e} Wb exact, {rf:.6e} reused")
    for z in report["zoh_reuse_scenarios"]:
        (es, ef), (rs, rf) = (z["rms_error_exact_speed_rad_s_flux_wb"],
                              z["rms_error_reuse_speed_rad_s_flux_wb"])
        m = z["max_moved_after_0.1_s"]
        low, high = z["speed_range_rad_s"]
        print(f"  {z['scenario']} ({z['rows']} rows, speed {low:.0f} to {high:.0f} rad/s): "
              f"computed at {100 * z['computed_fraction']:.2f} %; moved up to "
              f"{m['speed_rad_s']:.1e} rad/s, {m['flux_wb']:.1e} Wb; rms error speed "
              f"{es:.6f} -> {rs:.6f} rad/s, flux {ef:.6e} -> {rf:.6e} Wb")
    if report["batch"]:
        print(f"batch, one shared record of {len(record_i)} samples (ns per filter-step):")
    for path, label in (("filters", "per filter"), ("lanes", f"lanes of {LANES}")):
        for n_filters in args.batch_sizes if report["batch"] else ():
            for t in threads:
                cells = [next(b for b in report["batch"] if b["discretization"] == d
                              and b["path"] == path and b["filters"] == n_filters
                              and b["threads"] == t)
                         for d in ("euler", "zoh")]
                print(row.format(f"  {label}, N = {n_filters}, {t} thread{'s' if t > 1 else ''}",
                                 *(f"{c['ns_per_filter_step']:.0f}" for c in cells)))
    if report["batch"]:
        worst = max(b["member_max_speed_difference_rad_s"] for b in report["batch"])
        print(f"  batch members (16, both paths) vs run_ekf, max speed difference: "
              f"{worst:.1e} rad/s")
    report["wall_s"] = time.perf_counter() - start
    print(f"total {report['wall_s']:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
