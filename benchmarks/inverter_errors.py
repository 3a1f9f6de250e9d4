"""The inverter as it is (smooth-sign dead time, threshold voltage, on-state resistance)
and the drive's model of it, for docs/drive.md ("The inverter").

    python benchmarks/inverter_errors.py

A sensored start of the self-consistent 2.2 kW motor to 600 rpm (no load, 0.8 s), the
inverter's truth 2 us dead time, i_c = 0.21 A, u_th = 1 V, r_on = 0.1 ohm unless a row
says otherwise. Per row: the voltage error |applied - commanded| (the command computed at
t_k-1 is applied over [t_k, t_k+1)) over the last 50 ms, mean and largest, V; the speed at
the end, rpm.
"""

from __future__ import annotations

import numpy as np

from imekf.inverter.config import REAL_INVERTER, REAL_INVERTER_MODEL, InverterConfig
from imekf.motor.motor_file import load_motor
from imekf.simulation.drive import DriveConfig, simulate_drive
from imekf.simulation.drive_config import SensingConfig
from imekf.simulation.profiles import Profile

TRUTH, MODEL = REAL_INVERTER, REAL_INVERTER_MODEL
ROWS = {
    "switched, uncompensated": {"model": "switched", **TRUTH},
    "averaged-errors, uncompensated": {"model": "averaged-errors", **TRUTH},
    "switched, compensated, model = truth": {"model": "switched",
                                             "dead_time_compensation": True, **TRUTH, **MODEL},
    "averaged-errors, compensated, model = truth": {"model": "averaged-errors",
                                                    "dead_time_compensation": True, **TRUTH,
                                                    **MODEL},
    "switched, compensated, default model": {"model": "switched",
                                             "dead_time_compensation": True, **TRUTH},
    "switched hard sign 1 us, no drops, default model (2 us)": {
        "model": "switched", "dead_time": 1e-6, "dead_time_compensation": True},
}


def main() -> None:
    motor = load_motor("motulator-2.2kw")
    profile = Profile((0.0, 0.4, 0.7), (0.0, 0.0, 600.0))
    print("| inverter | mean error (V) | largest (V) | speed at 0.8 s (rpm) |")
    print("|---|---|---|---|")
    for label, inverter in ROWS.items():
        config = DriveConfig(inverter=InverterConfig(**inverter),
                             sensing=SensingConfig(sensorless=False))
        result = simulate_drive(motor, config, profile, 0.0, 0.8)
        error = np.hypot(*(result.applied_voltage[1:] - result.voltage_reference[:-1]).T)
        late = error[result.time[1:] > 0.75]
        print(f"| {label} | {np.mean(late):.2f} | {np.max(late):.2f} | "
              f"{result.speed_rpm[-1]:.2f} |")


if __name__ == "__main__":
    main()
