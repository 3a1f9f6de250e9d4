"""Innovation diagnostics (NIS, log-likelihood) of the EKF: what they say about a tuning.

Two kinds of data:

1. *consistent*: 4000 samples made by the filter's own ZOH model with process
   noise drawn from Q and measurement noise from R (EkfConfig defaults), a
   300 V, 50 Hz rotating voltage. The mean NIS must be near 2 (chi-square with
   2 degrees of freedom); with R 10 times too large or too small it is not.
2. *plant*: the motulator 2.2 kW motor at rated load from the project's plant
   (RK4), 12-bit current quantisation and 0.02 A noise, 1 s after a 1.5 s
   start; the Euler and ZOH models with the default Q and R, and with R set to
   the variance of the current channel's actual error.

    python benchmarks/accuracy_innovations.py

Prints, per case, the mean NIS over the second half of the record, the share of
samples above 5.991 (the 95 % point of chi-square(2)) and the summed
log-likelihood.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from sim_data import loaded_steady_state_log  # noqa: E402

from imekf.estimators.ekf import EkfConfig, run_ekf  # noqa: E402
from imekf.estimators.filter_model import ZOH, predict  # noqa: E402
from imekf.motor.motor_file import load_motor  # noqa: E402

T = 100e-6
CHI2_95 = 5.991


def consistent_data(motor, config, n=4000, seed=7):
    """As tests/estimators/test_reference.py: the filter's own model, noise from Q, R."""
    Q, R = config.process_noise, config.measurement_covariance
    rng = np.random.default_rng(seed)
    t = np.arange(n) * T
    voltage = 300.0 * np.column_stack([np.cos(2 * np.pi * 50 * t), np.sin(2 * np.pi * 50 * t)])
    w = rng.multivariate_normal(np.zeros(5), Q, size=n)
    x = np.array([0.0, 0.0, 0.0, 0.0, 300.0])
    states = np.empty((n, 5))
    x_next, F = np.empty(5), np.empty((5, 5))
    for k in range(n):
        if k > 0:
            predict(ZOH, x, *voltage[k - 1], motor.pack(), T, x_next, F)
            x = x_next + w[k]
        states[k] = x
    current = states[:, :2] + rng.multivariate_normal(np.zeros(2), R, size=n)
    start = config.with_changes(initial_state=tuple(states[0]),
                                initial_covariance=tuple(np.diag(Q)))
    return voltage, current, start


def row(label, result):
    half = slice(len(result.nis) // 2, None)
    nis = result.nis[half]
    print(f"{label:<58} {np.mean(nis):9.3f} {np.mean(nis > CHI2_95):8.3f} "
          f"{result.total_log_likelihood:14.6g}")


def main() -> None:
    motor = load_motor("motulator-2.2kw")
    config = EkfConfig(sample_period=T)
    print(f"{'case':<58} {'mean NIS':>9} {'> 5.991':>8} {'log-likelihood':>14}")
    voltage, current, start = consistent_data(motor, config)
    for factor in (1.0, 10.0, 0.1):
        label = "consistent data, R as generated" if factor == 1.0 else \
            f"consistent data, filter R x {factor:g}"
        row(label, run_ekf(motor, voltage, current,
                           start.with_changes(measurement_noise=factor * start.measurement_noise)))
    voltage, current, truth = loaded_steady_state_log(motor, motor.rated_torque, duration=1.0)
    channel_error = current - truth[:, :2]
    r_actual = float(np.mean(channel_error**2))
    print(f"(plant data: current channel error variance {r_actual:.3g} A^2 = "
          f"({math.sqrt(r_actual):.4f} A)^2; default R = {config.measurement_noise:.3g} A^2)")
    for discretization in ("zoh", "euler"):
        for r_label, r in (("default R", config.measurement_noise), ("R = actual", r_actual)):
            c = config.with_changes(discretization=discretization, measurement_noise=r)
            row(f"plant, rated load, {discretization}, {r_label}",
                run_ekf(motor, voltage, current, c))


if __name__ == "__main__":
    main()
