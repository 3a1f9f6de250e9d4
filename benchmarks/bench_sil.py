"""Software in the loop: the exported C against the Numba kernel, both closing the loop.

    python benchmarks/bench_sil.py [--scenarios NAME ...] [--out bench-sil] [--repeats 5]
    python benchmarks/bench_sil.py --cost-only [--repeats 5]

For every shipped scenario (``src/imekf/scenarios/library``), the paper's EKF
(``drive.estimator = "ekf"``, sensorless) in three drives, each run with the kernel in
the loop (``imekf simulate SCENARIO --estimator ekf``) and with the exported C in the
loop, float64 (``ekf-c``) and float32 (``ekf-c32``):

- ``averaged, ideal sensing``: the inverter averaged where the scenario's is switched,
  no current-sensor noise and no ADC quantisation (``current_noise = 0``,
  ``adc_bits`` unset): the loop is then a smooth map, and a last-bit difference
  between the C and the kernel stays a last-bit difference;
- ``averaged``: the inverter averaged where it is switched, the scenario's sensing
  (0.02 A noise, 12-bit ADC): the noise and the quantiser let the loop amplify a
  last-bit difference;
  (``averaged-errors`` where the scenario compensates the dead time, which needs an
  inverter model with one);
- ``switched``: the scenarios whose inverter is switched, as shipped.

In each drive the same run of the kernel with its model's rotor resistance one unit in
the last place larger is given beside the C's (``kernel, R_r + 1 ulp``): what the loop
does to a last-bit difference of the kernel's own.

Each row: the largest |speed estimate difference| from the kernel's run (rpm), the
largest difference of the estimated flux magnitude in % of the kernel run's largest, and
the first time the speed difference exceeds 1e-9 rpm. Then the per-step cost of the
estimator call from compiled code, on one record (the kernel run's of ``load-step``,
averaged): an ``njit`` loop calling :func:`imekf.estimators.c_in_loop.c_in_loop_step`
(the C through ctypes, state copied into the workspace) against one calling
:func:`imekf.estimators.registry.loop_estimator_step` with the paper's EKF (the loop's
own step), the best of ``--repeats`` (the machine may be shared), ns per step; and each
drive run's wall time per period.

Prints the table and writes ``sil.csv`` and ``sil.json`` into ``--out``. Not part of the
test suite.
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import subprocess
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from imekf.estimators.c_in_loop import C_IN_LOOP
from imekf.estimators.registry import PaperEkfInLoop, loop_estimator_step, make_workspace
from imekf.estimators.speed_noise import S_ACCELERATION
from imekf.export import sil
from imekf.precompiled import njit
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import library_names, load_scenario
from imekf.simulation.drive import simulate_drive

AGREEMENT = 1e-9
"""rpm: the first time the speed difference exceeds this is reported."""


def _drives(scenario):
    """(label, scenario) of the drives a scenario is run in."""
    base = scenario.with_drive(estimator={"name": "ekf"}, sensing={"sensorless": True})
    averaged = base
    if base.drive.inverter.model == "switched":  # averaged-errors keeps a compensation
        averaged = base.with_drive(inverter={"model": "averaged-errors"
                                             if base.drive.inverter.dead_time_compensation
                                             else "averaged"})
    drives = [("averaged, ideal sensing",
               averaged.with_drive(sensing={"current_noise": 0.0, "adc_bits": None})),
              ("averaged", averaged)]
    if base.drive.inverter.model == "switched":
        drives.append(("switched", base))
    return drives


def _nudged(motor):
    """The motor with its rotor resistance one unit in the last place larger."""
    return replace(motor, rotor_resistance=float(np.nextafter(motor.rotor_resistance, np.inf)))


def _plant_start(scenario):
    """The plant's initial state of :func:`~imekf.scenarios.scenario.run_scenario`."""
    if not scenario.plant_initial_speed_rpm:
        return None
    start = np.zeros(5)
    start[4] = scenario.plant_motor.electrical_from_rpm(scenario.plant_initial_speed_rpm)
    return start


def _timed(run):
    start = time.perf_counter()
    result = run()
    return result, time.perf_counter() - start


def _difference(reference, result) -> dict:
    n = min(len(reference.time), len(result.time))
    speed = np.abs(reference.estimated_speed_rpm[:n] - result.estimated_speed_rpm[:n])
    flux = np.abs(reference.estimated_flux_magnitude[:n] - result.estimated_flux_magnitude[:n])
    above = np.nonzero(speed > AGREEMENT)[0]
    T = reference.config.sample_period
    return {"max_speed_diff_rpm": float(speed.max()),
            "max_flux_diff_percent": float(100.0 * flux.max()
                                           / reference.estimated_flux_magnitude[:n].max()),
            "first_above_1e-9_rpm_s": float(above[0] * T) if len(above) else None,
            "rows_compared": int(n),
            "stopped": bool(result.diverged or result.tripped)}


def _rows(names) -> list[dict]:
    rows = []
    builders = {name: sil.c_builder(name) for name in C_IN_LOOP}
    for name in names:
        for label, scenario in _drives(load_scenario(name)):
            kernel, kernel_wall = _timed(lambda s=scenario: run_scenario(
                s, raise_on_divergence=False))
            periods = max(1, len(kernel.time))
            runs = {f"{n} ({builders[n].precision})": _timed(
                lambda s=scenario, b=builders[n]: run_scenario(s, raise_on_divergence=False,
                                                               c_estimator=b))
                for n in C_IN_LOOP}
            # what the loop does to a last-bit difference of the kernel's own
            runs["kernel, R_r + 1 ulp"] = _timed(
                lambda s=scenario: simulate_drive(
                    s.plant_motor, s.drive, s.speed_reference, s.load_torque, s.duration,
                    model_motor=_nudged(s.model), plant_initial_state=_plant_start(s),
                    raise_on_divergence=False))
            for against, (result, wall) in runs.items():
                rows.append({"scenario": name, "drive": label, "run": against,
                             **_difference(kernel, result),
                             "loop_us_per_period": 1e6 * wall / periods,
                             "kernel_loop_us_per_period": 1e6 * kernel_wall / periods,
                             "kernel_stopped": bool(kernel.diverged or kernel.tripped)})
                print(_line(rows[-1]), flush=True)
    return rows


@njit(cache=False)
def _steps(estimator, ws, voltage, current, acceleration, params, constants, T,
           discretization):
    """The estimator over a record from compiled code, as the drive loop calls it."""
    status = 0
    for k in range(1, current.shape[0]):
        ws.schedule[S_ACCELERATION] = acceleration
        status |= loop_estimator_step(estimator, ws, voltage[k - 1, 0], voltage[k - 1, 1],
                                      current[k, 0], current[k, 1], 0.0, params, constants, T,
                                      discretization)
    return status


def step_cost(repeats: int = 5) -> dict:
    """ns per estimator step from compiled code: the C (both precisions) and the kernel."""
    from imekf.estimators.filter_model import filter_constants

    scenario = load_scenario("load-step")
    result = run_scenario(scenario, raise_on_divergence=False)
    voltage = np.ascontiguousarray(result.estimator_voltage)
    current = np.ascontiguousarray(result.sampled_current)
    motor = scenario.model
    drive = scenario.drive.resolve(motor)
    ekf = drive.estimator.ekf
    params = motor.pack()
    T = drive.sample_period
    constants = filter_constants(params, T)

    def fresh():
        return make_workspace("ekf", ekf, drive.estimator.settings, motor, ekf.initial_state)

    figures = {}
    for name in (*C_IN_LOOP, "kernel"):
        best = float("inf")
        for _ in range(repeats + 1):  # the first run compiles
            ws = fresh()
            estimator = (PaperEkfInLoop(0) if name == "kernel"
                         else sil.c_builder(name)(motor, ekf).in_loop(0, ws))
            start = time.perf_counter()
            _steps(estimator, ws, voltage, current, 0.0, params, constants, T,
                   ekf.discretization_code)
            best = min(best, time.perf_counter() - start)
        figures[name] = 1e9 * best / (len(current) - 1)
    return {"record": "load-step, averaged inverter, kernel run's estimator voltage and "
                      "ADC currents", "steps": len(current) - 1, "ns_per_step": figures}


def _line(row: dict) -> str:
    first = row["first_above_1e-9_rpm_s"]
    return (f"{row['scenario']:20} {row['drive']:24} {row['run']:24} "
            f"{row['max_speed_diff_rpm']:10.3g} rpm {row['max_flux_diff_percent']:10.3g} %  "
            f"{'never' if first is None else f'{first:.4f} s':>9}  "
            f"{row['loop_us_per_period']:6.2f} / {row['kernel_loop_us_per_period']:6.2f} us")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", help="default: every shipped one")
    parser.add_argument("--out", default="bench-sil", help="folder of sil.csv and sil.json")
    parser.add_argument("--repeats", type=int, default=5,
                        help="timed runs of the step cost, the best taken (default 5)")
    parser.add_argument("--cost-only", action="store_true",
                        help="only the per-step cost of the estimator call")
    args = parser.parse_args()
    if args.cost_only:
        cost = step_cost(args.repeats)
        print(json.dumps(cost, indent=2))
        return
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"{'scenario':20} {'drive':24} {'run (against kernel)':24} {'max |d speed|':>14} "
          f"{'max |d flux|':>12}  {'> 1e-9 rpm':>9}  loop us/period (this run / kernel's)")
    rows = _rows(args.scenarios or library_names())
    cost = step_cost(args.repeats)
    ns = cost["ns_per_step"]
    print(f"\nestimator step from compiled code ({cost['steps']} steps, best of "
          f"{args.repeats}): "
          + ", ".join(f"{k} {v:.0f} ns" for k, v in ns.items())
          + f"; C float64 / kernel {ns['ekf-c'] / ns['kernel']:.2f}")
    compiler = subprocess.run([sil.compiler(), "--version"], capture_output=True,
                              text=True).stdout.splitlines()[0]
    report = {"rows": rows, "step_cost": cost, "machine": platform.processor() or
              platform.machine(), "compiler": compiler, "flags": list(sil.SIL_FLAGS)}
    (out / "sil.json").write_text(json.dumps(report, indent=2))
    with open(out / "sil.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"\nwritten: {out / 'sil.csv'}, {out / 'sil.json'}")


if __name__ == "__main__":
    main()
