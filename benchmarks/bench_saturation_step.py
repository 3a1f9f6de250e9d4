"""Compute per step of ``ekf-sat`` and ``ekf-lm`` against the paper's ``ekf`` (and
``ekf-load``, another general-recursion filter), all through the same compiled
``run_record`` on one record.

A record of the saturated motor (the saturation scenario's drive, sensored, logged
currents and commanded voltages), each estimator over it 5 times; the best time per
step and the ratio to ``ekf``. Ratios, not absolute times, are what carry over to
another machine.

Run: python benchmarks/bench_saturation_step.py
"""

from __future__ import annotations

import time

import numpy as np

from imekf.estimators.ekf import EkfConfig
from imekf.estimators.filter_model import ZOH, filter_constants
from imekf.estimators.registry import REGISTRY, EstimatorSettings, make_workspace, run_record
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario

REPEATS = 5


def main() -> None:
    scenario = load_scenario("saturation").with_drive(sensing={"sensorless": False})
    result = run_scenario(scenario)
    voltage = np.ascontiguousarray(result.applied_voltage)
    current = np.ascontiguousarray(result.sampled_current)
    n = len(voltage)
    motor = scenario.motor
    params = motor.pack()
    T = scenario.drive.sample_period
    config = EkfConfig(sample_period=T)
    constants = filter_constants(params, T)
    times = {}
    for name in ("ekf", "ekf-load", "ekf-sat", "ekf-lm"):
        code = REGISTRY[name].code
        best = np.inf
        for _ in range(REPEATS + 1):  # the first compiles (or loads the cache)
            ws = make_workspace(name, config, EstimatorSettings(), motor,
                                np.array([0.0, 0.0, 0.0, 0.0, 0.0]))
            states, diag, innov = np.empty((n, 6)), np.empty((n, 5)), np.empty((n, 2))
            start = time.perf_counter()
            status, _ = run_record(code, ws, voltage, current, params, constants, T, ZOH, 0, n,
                                   states, diag, innov)
            best = min(best, time.perf_counter() - start)
            assert status == 0, name
        times[name] = best / n
    for name, t in times.items():
        print(f"{name:8s} {1e9 * t:7.0f} ns/step  {t / times['ekf']:.2f} x ekf")


if __name__ == "__main__":
    main()
