"""Reversal through zero speed under load, sensorless with the drive's defaults.

    python benchmarks/reversal_loaded.py

The self-consistent 2.2 kW motor, +1000 -> -1000 rpm with an active (constant-sign)
load of 25 to 100 % of rated torque, the reversal ramp in 1 s (as the shipped
`reversal`) and in 4 s (the shipped `reversal-loaded`, 100 %). Prints, per run,
whether it diverged, the speed-estimate error RMS / max and the flux-angle error max
from the start of the reversal (t >= 1.8 s), the same within 0.1 s of the instant the
true stator frequency crosses zero, and the speed there.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario
from imekf.simulation.profiles import Profile


def zero_frequency_instant(result, start: float, end: float) -> float | None:
    """First time in [start, end] where the true rotor-flux angle turns back (s)."""
    window = (result.time >= start) & (result.time <= end)
    omega_s = np.gradient(np.unwrap(result.flux_angle[window]), result.time[window])
    turns = np.nonzero(np.diff(np.sign(omega_s)) != 0)[0]
    return float(result.time[window][turns[0]]) if len(turns) else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--estimator", default="ekf")
    args = parser.parse_args()
    base = load_scenario("reversal-loaded")
    rated = base.motor.rated_torque
    print("| reversal | load (% rated) | diverged | speed err RMS / max (rpm) | flux angle "
          "max (deg) | at zero stator frequency: speed (rpm), err max (rpm), angle max (deg) |")
    print("|---|---|---|---|---|---|")
    for ramp in (1.0, 4.0):
        for share in (0.25, 0.5, 0.75, 1.0):
            end = 1.8 + ramp
            scenario = replace(
                base, duration=end + 1.2,
                speed_reference=Profile((0.0, 0.4, 0.9, 1.8, end),
                                        (0.0, 0.0, 1000.0, 1000.0, -1000.0)),
                load_torque=Profile((0.0, 0.9, 1.0), (0.0, 0.0, share * rated)),
            ).with_drive(sensing={"sensorless": True}, estimator={"name": args.estimator})
            r = run_scenario(scenario, raise_on_divergence=False)
            after = r.time >= 1.8
            e = r.speed_error_rpm[after]
            angle = np.degrees(np.abs(r.flux_angle_error[after]))
            t0 = zero_frequency_instant(r, 1.8, end)
            if t0 is None:
                at_zero = "not crossed"
            else:
                near = np.abs(r.time - t0) < 0.1
                at_zero = (f"{r.speed_rpm[np.searchsorted(r.time, t0)]:.1f}, "
                           f"{np.abs(r.speed_error_rpm[near]).max():.2f}, "
                           f"{np.degrees(np.abs(r.flux_angle_error[near])).max():.2f}")
            print(f"| {ramp:g} s | {100 * share:.0f} | {r.diverged} | "
                  f"{np.sqrt(np.mean(e**2)):.2f} / {np.abs(e).max():.2f} | {angle.max():.2f} | "
                  f"{at_zero} |", flush=True)


if __name__ == "__main__":
    main()
