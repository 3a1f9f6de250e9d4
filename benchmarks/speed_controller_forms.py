"""2DOF PI vs IP speed controller: a speed step on the self-consistent 2.2 kW motor.

The motor is magnetised, ramped to 1000 rpm and given a +100 rpm reference step at
1.5 s (no load); the step is small enough that no torque or current limit binds, so
the loop shows its design. Prints the 10-90 % rise time and overshoot of the true
speed and the peak of the electromagnetic torque after the step, sensored and
sensorless (the paper's EKF).

    python benchmarks/speed_controller_forms.py
"""

from __future__ import annotations

import numpy as np

STEP_TIME = 1.5  # s
BEFORE, AFTER = 1000.0, 1100.0  # rpm


def measure(result):
    t = result.time
    after = t >= STEP_TIME
    speed = result.speed_rpm[after]
    time = t[after] - STEP_TIME
    low = BEFORE + 0.1 * (AFTER - BEFORE)
    high = BEFORE + 0.9 * (AFTER - BEFORE)
    rise = time[np.argmax(speed >= high)] - time[np.argmax(speed >= low)]
    overshoot = (np.max(speed) - AFTER) / (AFTER - BEFORE) * 100.0
    torque_peak = np.max(result.torque[after])
    return rise, overshoot, torque_peak


def main() -> None:
    from imekf.control.config import ControllerConfig
    from imekf.motor.motor_file import load_motor
    from imekf.simulation.drive import DriveConfig, simulate_drive
    from imekf.simulation.drive_config import SensingConfig
    from imekf.simulation.profiles import Profile

    motor = load_motor("motulator-2.2kw")
    profile = Profile((0.0, 0.4, 1.0, STEP_TIME, STEP_TIME + 1e-9),
                      (0.0, 0.0, BEFORE, BEFORE, AFTER))
    print("| controller | feedback | rise 10-90 % (ms) | overshoot (%) | torque peak (N m) |")
    print("|---|---|---|---|---|")
    for form in ("ip", "2dof"):
        for sensorless in (False, True):
            config = DriveConfig(sensing=SensingConfig(sensorless=sensorless),
                                 controller=ControllerConfig(speed_controller=form))
            result = simulate_drive(motor, config, profile, 0.0, 2.5)
            rise, overshoot, peak = measure(result)
            print(f"| {form} | {'EKF' if sensorless else 'sensored'} | {rise * 1e3:.1f} | "
                  f"{overshoot:.1f} | {peak:.2f} |")


if __name__ == "__main__":
    main()
