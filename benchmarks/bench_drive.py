"""Wall time of the compiled closed-loop drive, and the paper's experiment metrics.

    python benchmarks/bench_drive.py [--repeat 5]

Prints the wall time of one simulated second at 10 kHz (after compilation)
for the averaged and the switched inverter, sensorless, on the paper's motor
and on the motulator machine; then the metrics of the paper's start-up
(sensorless, averaged inverter, 12-bit ADC, 0.02 A noise, no load, a 1 s
ramp to 1500 rpm after 0.4 s of magnetising) for two speed process noises.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from imekf.io.motor_file import load_motor
from imekf.simulation.drive import DEFAULT_EKF, DriveConfig, simulate_drive
from imekf.simulation.profiles import Profile


def wall_time(motor, config, repeat: int) -> float:
    """Best wall time of one simulated second, s."""
    reference = Profile.ramp(0.4, 0.9, 0.0, 1000.0)
    simulate_drive(motor, config, reference, 0.0, 0.01)  # compile (or load the cache)
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        simulate_drive(motor, config, reference, 0.0, 1.0)
        best = min(best, time.perf_counter() - start)
    return best


def paper_metrics(motor, config) -> dict[str, float]:
    r = simulate_drive(motor, config, Profile.ramp(0.4, 1.4, 0.0, 1500.0), 0.0, 2.2)
    steady = r.time >= 1.7
    flux = r.flux_magnitude[steady]
    error = r.speed_error_rpm
    voltage = np.hypot(*r.voltage_reference[steady].T)
    return {
        "flux ripple %": 100 * (flux.max() - flux.min()) / flux.mean(),
        "flux error %": 100 * np.mean(np.abs(r.estimated_flux_magnitude[steady] - flux) / flux),
        "speed error RMS rpm": float(np.sqrt(np.mean(error[steady] ** 2))),
        "speed error mean rpm": float(error[steady].mean()),
        "start-up max speed error rpm": float(np.abs(error[r.time < 1.7]).max()),
        "tracking RMS rpm": float(np.sqrt(np.mean((r.speed_rpm[steady] - 1500.0) ** 2))),
        "flux angle error RMS deg": float(np.degrees(np.sqrt(np.mean(
            r.flux_angle_error[steady] ** 2)))),
        "voltage mean V": float(voltage.mean()),
        "voltage limit V": r.config.voltage_limit,
        "samples at the voltage limit %": 100 * float(
            np.mean(voltage > r.config.voltage_limit * (1 - 1e-9))),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    for name in ("paper-2.2kw", "motulator-2.2kw"):
        motor = load_motor(name)
        for inverter in ("averaged", "switched"):
            seconds = wall_time(motor, DriveConfig(inverter=inverter), args.repeat)
            print(f"{name:16s} {inverter:9s} {1e3 * seconds:7.1f} ms per simulated second")
    paper = load_motor("paper-2.2kw")
    for q in (0.25, 0.5):
        config = DriveConfig(ekf=DEFAULT_EKF.with_changes(process_noise_speed=q))
        print(f"\npaper's experiment, speed process noise {q} (rad/s)^2 per step")
        for key, value in paper_metrics(paper, config).items():
            print(f"  {key:32s} {value:9.3f}")


if __name__ == "__main__":
    main()
