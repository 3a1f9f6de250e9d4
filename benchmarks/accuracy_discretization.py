"""Speed and flux bias of the EKF's Euler (paper) vs zero-order-hold filter models.

Data come from the project's plant (RK4 of the continuous model, sub-steps of
20 us or less: independent of either filter model) fed by a sinusoidal supply at
rated voltage and frequency, in steady state, with 12-bit current quantisation and
0.02 A noise. Both filters use the same default Q, R, P0 and start from zero.

    python benchmarks/accuracy_discretization.py [--json out.json]

Prints a table: per motor, operating point and sample period, the mean speed error
(rpm and % of rated speed), the mean flux magnitude error (%) and the maximum flux
angle error (electrical degrees) over the last 0.5 s of a 1.5 s record; then the
speed bias at T = 100 us against the speed process noise (q_w is the standard
deviation per step, rad/s).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from sim_data import measured_alpha_beta  # noqa: E402

from imekf.estimators.ekf import DEFAULT_SAMPLE_PERIOD, EkfConfig, run_ekf  # noqa: E402
from imekf.motor.motor_file import load_motor  # noqa: E402
from imekf.motor.plant import simulate_open_loop, sinusoidal_voltage  # noqa: E402

CASES = [
    # motor, description, load torque (N m) or None, locked speed rpm or None, settle s
    ("motulator-2.2kw", "rated load", "rated", None, 1.5),
    ("motulator-2.2kw", "half load", "half", None, 1.5),
    ("paper-2.2kw", "no load, 1499 rpm", None, 1499.0, 8.0),
]
PERIODS = (50e-6, 100e-6, 200e-6)


def log_for(motor, load, locked_rpm, settle, T, duration=1.5, seed=3):
    n_settle, n = int(round(settle / T)), int(round(duration / T))
    voltage = sinusoidal_voltage(math.sqrt(2) * motor.rated.phase_voltage,
                                 motor.rated.frequency, n_settle + n, T)
    torque = {"rated": motor.rated_torque, "half": 0.5 * motor.rated_torque, None: 0.0}[load]
    locked = None if locked_rpm is None else motor.electrical_from_rpm(locked_rpm)
    plant = simulate_open_loop(motor, voltage, T, load_torque=torque, locked_speed=locked)
    rows = slice(n_settle, n_settle + n)
    states = plant.states[rows]
    current = measured_alpha_beta(states[:, :2], np.random.default_rng(seed))
    return voltage[rows], current, states


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="also write the rows as JSON")
    args = parser.parse_args()
    rows = []
    header = (f"{'motor':16} {'case':18} {'T us':>5} {'model':6} {'true rpm':>9} "
              f"{'speed err rpm':>13} {'% rated':>8} {'flux err %':>10} {'angle deg':>9}")
    print(header)
    print("-" * len(header))
    for name, label, load, locked, settle in CASES:
        motor = load_motor(name)
        for T in PERIODS:
            voltage, current, truth = log_for(motor, load, locked, settle, T)
            tail = slice(int(round(1.0 / T)), None)
            for model in ("euler", "zoh"):
                config = EkfConfig(sample_period=T, discretization=model)
                est = run_ekf(motor, voltage, current, config)
                err_w = est.electrical_speed[tail] - truth[tail, 4]
                err_rpm = float(np.mean(motor.rpm_from_electrical(err_w)))
                psi_true = np.hypot(truth[tail, 2], truth[tail, 3])
                flux_err = float(np.mean(est.flux_magnitude[tail] / psi_true - 1) * 100)
                ang = np.angle(np.exp(1j * (est.flux_angle[tail]
                                            - np.arctan2(truth[tail, 3], truth[tail, 2]))))
                row = dict(motor=name, case=label, sample_period_us=T * 1e6, model=model,
                           true_rpm=float(motor.rpm_from_electrical(truth[tail, 4].mean())),
                           speed_error_rpm=err_rpm,
                           speed_error_percent_rated=100 * err_rpm / motor.rated.speed,
                           flux_error_percent=flux_err,
                           angle_error_max_deg=float(np.degrees(np.abs(ang).max())))
                rows.append(row)
                print(f"{name:16} {label:18} {T * 1e6:5.0f} {model:6} {row['true_rpm']:9.1f} "
                      f"{err_rpm:13.3f} {row['speed_error_percent_rated']:8.3f} "
                      f"{flux_err:10.3f} {row['angle_error_max_deg']:9.3f}")
    print("\nspeed bias (rpm) against the speed process noise, T = 100 us")
    sweep = (0.05, 0.1, 0.2, 0.5, 1.0)
    print(f"{'motor':16} {'case':18} {'model':6} " + " ".join(f"q_w={q:<5g}" for q in sweep))
    for name, label, load, locked, settle in CASES[::2]:
        motor = load_motor(name)
        voltage, current, truth = log_for(motor, load, locked, settle, 100e-6)
        tail = slice(10000, None)
        for model in ("euler", "zoh"):
            cells = []
            for q in sweep:
                config = EkfConfig(discretization=model,
                                   process_noise_speed_density=q**2 / DEFAULT_SAMPLE_PERIOD)
                est = run_ekf(motor, voltage, current, config)
                err = float(np.mean(motor.rpm_from_electrical(
                    est.electrical_speed[tail] - truth[tail, 4])))
                rows.append(dict(motor=name, case=label, sample_period_us=100.0, model=model,
                                 process_noise_speed_per_step=q**2, speed_error_rpm=err))
                cells.append(f"{err:9.2f}")
            print(f"{name:16} {label:18} {model:6} " + " ".join(cells))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
