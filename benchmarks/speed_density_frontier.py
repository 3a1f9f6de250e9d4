"""The magnetise-from-zero target against the other scenarios: one Q for all of them?

    python benchmarks/speed_density_frontier.py
    python benchmarks/speed_density_frontier.py --current 4 0.04 --speed 2500 1e4
    python benchmarks/speed_density_frontier.py --measurement 1e-2 --current 0.004 --speed 4e4

For each pair of process-noise densities (current q_i in A^2/s, speed q_w in
(electrical rad/s)^2/s) and each R (A^2 per sample; default only today's) given as
the drive's defaults, runs every shipped scenario
with the paper's EKF (sensorless, a constant Q: ``speed_noise_follows_acceleration``
off; the Q keys a scenario file sets itself stay, except
on `magnetise-from-zero`, which runs with the pair) and prints:
`magnetise-from-zero`'s speed-estimate error RMS / max and flux-angle error max for
t >= 0.2 s (the target: 2.80 / 6.78 rpm and 3 deg), the steady estimate noise of
`load-step` (steady-window RMS, rpm), and every `imekf compare` cell (speed error
RMS, max, steady RMS, flux angle RMS) of the other scenarios that is worse than with
today's defaults by more than 2 % + 0.01.
"""

from __future__ import annotations

import argparse
import itertools
from dataclasses import replace

import numpy as np

from imekf.metrics.compare import cell_metrics
from imekf.scenarios.batch import run_scenarios
from imekf.scenarios.scenario_file import library_names, load_scenario
from imekf.simulation.drive_config import DEFAULT_EKF

Q_KEYS = ("process_noise_current_density", "process_noise_speed_density", "measurement_noise")
CELLS = ("speed_error_rms_rpm", "speed_error_max_rpm", "speed_error_rms_rpm_steady",
         "flux_angle_error_deg")
TARGET = "magnetise-from-zero"


def scenarios_with(q_i: float, q_w: float, r: float) -> list:
    """Every shipped scenario with (q_i, q_w, R) where its file leaves the default."""
    runs = []
    for name in library_names():
        scenario = load_scenario(name)
        ekf = scenario.drive.estimator.ekf
        changes = {}
        for key, value in zip(Q_KEYS, (q_i, q_w, r), strict=True):
            if name == TARGET or getattr(ekf, key) == getattr(DEFAULT_EKF, key):
                changes[key] = value
        changes["speed_noise_follows_acceleration"] = False  # the frontier of a constant Q
        if name == TARGET:  # its own [ekf] table dropped: the defaults only
            changes["process_noise_flux_density"] = DEFAULT_EKF.process_noise_flux_density
        runs.append(replace(scenario,
                            drive=scenario.drive.with_changes(estimator={"ekf": ekf.with_changes(
            **changes)})).with_drive(sensing={"sensorless": True}, estimator={"name": "ekf"}))
    return runs


def measure(q_i: float, q_w: float, r: float) -> tuple[dict, str]:
    return cells_and_target(scenarios_with(q_i, q_w, r))


def cells_and_target(runs: list) -> tuple[dict, str]:
    """Run ``runs`` (sensorless ``ekf``): each scenario's compare cell, and the target's
    speed error RMS / max (rpm, t >= 0.2 s) and flux angle error max (deg) as text."""
    cells, target = {}, ""
    for scenario, result in zip(runs, run_scenarios(runs), strict=True):
        cells[scenario.name] = cell_metrics(scenario, "ekf", result)
        if scenario.name == TARGET:
            after = result.time >= 0.2
            e = result.speed_error_rpm[after]
            angle = np.degrees(np.abs(result.flux_angle_error[after])).max()
            target = f"{np.sqrt(np.mean(e**2)):.2f} / {np.abs(e).max():.2f}, {angle:.2f}"
    return cells, target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--current", type=float, nargs="+", default=[4.0, 0.4, 0.04, 0.004],
                        help="q_i densities, A^2/s (default 4 0.4 0.04 0.004)")
    parser.add_argument("--speed", type=float, nargs="+",
                        default=[300.0, 1000.0, 2500.0, 1e4, 4e4, 4e5],
                        help="q_w densities, (rad/s)^2/s (default 300 1000 2500 1e4 4e4 4e5)")
    parser.add_argument("--measurement", type=float, nargs="+",
                        default=[DEFAULT_EKF.measurement_noise],
                        help="R values, A^2 per sample (default the default, 0.0025)")
    args = parser.parse_args()
    base, _ = measure(DEFAULT_EKF.process_noise_current_density,
                      DEFAULT_EKF.process_noise_speed_density, DEFAULT_EKF.measurement_noise)
    print(f"defaults: q_i = {DEFAULT_EKF.process_noise_current_density:g} A^2/s, "
          f"q_w = {DEFAULT_EKF.process_noise_speed_density:g} (rad/s)^2/s, "
          f"R = {DEFAULT_EKF.measurement_noise:g} A^2")
    print("| R (A^2) | q_i (A^2/s) | q_w ((rad/s)^2/s) | magnetise-from-zero RMS / max "
          "(rpm), angle max (deg) | load-step steady RMS (rpm) | cells worse than the defaults |")
    print("|---|---|---|---|---|---|")
    for r, q_i, q_w in itertools.product(args.measurement, args.current, args.speed):
        cells, target = measure(q_i, q_w, r)
        worse = []
        for name, row in cells.items():
            if name in (TARGET, "paper-startup"):  # the target; the paper's own Q
                continue
            for key in CELLS:
                before, now = base[name][key], row[key]
                if now > 1.02 * before + 0.01:
                    worse.append(f"{name} {key.replace('speed_error_', '')} "
                                 f"{before:.2f}->{now:.2f}")
        listed = "; ".join(worse[:4]) + ("; ..." if len(worse) > 4 else "")
        print(f"| {r:g} | {q_i:g} | {q_w:g} | {target} | "
              f"{cells['load-step']['speed_error_rms_rpm_steady']:.2f} | {len(worse)}"
              f"{': ' + listed if worse else ''} |", flush=True)


if __name__ == "__main__":
    main()
