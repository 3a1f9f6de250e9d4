"""Runaway and reference verdicts measured (the numbers of docs/cli-contract.md).

    python benchmarks/measure_verdicts.py

Runs every shipped scenario with every estimator and prints, per run, the
largest true speed, the runaway limit, the final speed error (mean |true speed -
reference| over the last 10 % of the run) and the verdict; then the paper's
"badly wrong model" case (estimator model Rs x5, Rr x0.2 of the real
motulator-2.2kw, half rated load, 1400 rpm) for 1.5 s and 2 s.
"""

from __future__ import annotations

import numpy as np

from imekf.estimators.registry import REGISTRY
from imekf.motor.motor_file import load_motor
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import library_names, load_scenario
from imekf.simulation import DriveConfig, Profile, simulate_drive


def main() -> None:
    print(f"{'scenario':16} {'estimator':18} {'max |n| rpm':>11} {'limit':>6} "
          f"{'final err':>9}  verdict")
    worst_ok = (0.0, "")
    for name in library_names():
        scenario = load_scenario(name)
        for estimator in REGISTRY:
            r = run_scenario(scenario.with_drive(estimator={"name": estimator}),
                             raise_on_divergence=False)
            print(f"{name:16} {estimator:18} {np.abs(r.speed_rpm).max():11.0f} "
                  f"{r.runaway_limit_rpm:6.0f} {r.final_speed_error_rpm:9.1f}  {r.verdict}")
            if r.verdict == "ok" and r.final_speed_error_rpm > worst_ok[0]:
                worst_ok = (r.final_speed_error_rpm, f"{name}/{estimator}")
    print(f"largest final speed error of a run judged ok: {worst_ok[0]:.1f} rpm ({worst_ok[1]})")
    m = load_motor("motulator-2.2kw")
    model = m.with_changes(stator_resistance=5 * m.stator_resistance,
                           rotor_resistance=0.2 * m.rotor_resistance)
    for duration in (1.5, 2.0):
        r = simulate_drive(m, DriveConfig(), Profile.ramp(0.4, 1.0, 0.0, 1400.0),
                           0.5 * m.rated_torque, duration, model_motor=model,
                           raise_on_divergence=False)
        print(f"model Rs x5, Rr x0.2, half rated load, {duration} s: speed "
              f"{r.speed_rpm.min():.0f} to {r.speed_rpm.max():.0f} rpm, verdict {r.verdict}")


if __name__ == "__main__":
    main()
