"""The constant-Lm EKF against the saturation-aware one, at and above rated flux.

The shipped ``saturation`` scenario (motulator-2.2kw-saturated, 1000 rpm, half-rated
load step) at several flux references (x the rated no-load rotor flux, 0.948 Wb), each
run with ``ekf`` (constant L_m = 0.221 H, the curve's value at rated flux) and
``ekf-sat`` (the curve), two ways:

- sensored: the controller uses the plant's true flux and speed, the estimator runs
  beside it on the same currents and voltages; both estimators see the identical
  trajectory, so the numbers are the estimators' own bias;
- sensorless: the estimator closes the loop (what ``imekf compare`` measures).

Steady window: the scenario's last 0.8 s. Prints a Markdown table.

Run: python benchmarks/saturation_bias.py
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from imekf.metrics.compare import cell_metrics
from imekf.metrics.drive import windows
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario

MARGINS = (0.95, 1.0, 1.05, 1.1, 1.15)


def main() -> None:
    base = load_scenario("saturation")
    curve = base.motor.saturation
    print("| flux ref (x rated) | L_M there (H) | loop | estimator | steady RMS (rpm) "
          "| steady mean (rpm) | flux angle RMS (deg) | flux magnitude error (%) "
          "| true - ref (rpm) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for margin in MARGINS:
        for sensorless in (False, True):
            for estimator in ("ekf", "ekf-sat"):
                drive = base.drive.with_changes(sensing={"sensorless": sensorless},
                                                controller={"flux_margin": margin}, estimator={
                                                    "name": estimator})
                scenario = replace(base, drive=drive)
                result = run_scenario(scenario)
                row = cell_metrics(scenario, estimator, result)
                _, steady = windows(result, scenario.steady_window)
                mean = float(np.mean(result.speed_error_rpm[steady]))
                psi = result.config.controller.flux_reference
                print(f"| {margin:.2f} | {curve.inductance(psi):.3f} | "
                      f"{'sensorless' if sensorless else 'sensored'} | {estimator} | "
                      f"{row['speed_error_rms_rpm_steady']:.2f} | {mean:+.2f} | "
                      f"{row['flux_angle_error_deg']:.2f} | "
                      f"{row['flux_magnitude_error_percent']:.2f} | "
                      f"{row['speed_tracking_error_rpm']:+.1f} |", flush=True)


if __name__ == "__main__":
    main()
