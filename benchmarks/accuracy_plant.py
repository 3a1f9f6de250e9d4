"""The plant against its references: equivalent circuit, energy balance, RK4 order.

    python benchmarks/accuracy_plant.py

Prints the measured relative errors that the tests in tests/motor/ bound.
"""

from __future__ import annotations

import math

import numpy as np

from imekf.motor.motor_file import load_motor
from imekf.motor.plant import simulate_open_loop, sinusoidal_voltage
from imekf.motor.steady_state import operating_point_at_speed


def locked_speed(name: str, speed_rpm: float, duration: float, T: float = 50e-6) -> None:
    motor = load_motor(name)
    n = int(round(duration / T))
    voltage = sinusoidal_voltage(math.sqrt(2) * motor.rated.phase_voltage, 50.0, n, T)
    result = simulate_open_loop(motor, voltage, T,
                                locked_speed=motor.electrical_from_rpm(speed_rpm))
    cycle = slice(-int(round(0.02 / T)), None)
    amplitude = np.hypot(*result.stator_current[cycle].T).mean()
    torque = result.torque[cycle].mean()
    expected = operating_point_at_speed(motor, speed_rpm)
    print(f"{name:16} locked at {speed_rpm:6.0f} rpm: current {amplitude / math.sqrt(2):.4f} A "
          f"vs circuit {expected.stator_current_rms:.4f} A "
          f"({100 * (amplitude / math.sqrt(2) / expected.stator_current_rms - 1):+.4f} %), "
          f"torque {torque:.4f} vs {expected.torque:.4f} N m "
          f"({100 * (torque / expected.torque - 1):+.4f} %)")


def energy_balance(load: float) -> None:
    motor = load_motor("motulator-2.2kw").with_changes(friction=0.01)
    T, n = 10e-6, 30000
    voltage = sinusoidal_voltage(math.sqrt(2) * motor.rated.phase_voltage, 50.0, n, T)
    r = simulate_open_loop(motor, voltage, T, load_torque=load)
    i_s, psi_r = r.stator_current, r.rotor_flux
    lm, lr, ls = motor.magnetizing_inductance, motor.rotor_inductance, motor.stator_inductance
    i_r = (psi_r - lm * i_s) / lr
    magnetic = 0.75 * (np.sum(i_s * (ls * i_s + lm * i_r), 1) + np.sum(i_r * psi_r, 1))
    w_m = r.electrical_speed / motor.pole_pairs
    copper = 1.5 * (motor.stator_resistance * np.sum(i_s**2, 1)
                    + motor.rotor_resistance * np.sum(i_r**2, 1))
    loss = copper + motor.friction * w_m**2 + load * w_m
    energy_in = 1.5 * float(np.sum(voltage * 0.5 * (i_s[1:] + i_s[:-1])) * T)
    out = float(np.sum(0.5 * (loss[1:] + loss[:-1])) * T) + magnetic[-1] - magnetic[0] \
        + 0.5 * motor.inertia * (w_m[-1] ** 2 - w_m[0] ** 2)
    print(f"energy balance, 0.3 s start at {load:4.1f} N m load: in {energy_in:.3f} J, "
          f"out + stored {out:.3f} J ({100 * (out / energy_in - 1):+.5f} %)")


def rk4_order() -> None:
    motor = load_motor("paper-2.2kw")
    T, n = 2e-3, 100
    voltage = sinusoidal_voltage(300.0, 50.0, n, T)
    x0 = np.array([0.0, 0.0, 0.2, 0.0, 150.0])
    runs = {k: simulate_open_loop(motor, voltage, T, initial_state=x0, n_substeps=k).states
            for k in (2, 4, 8, 256)}
    errors = [np.abs(runs[k] - runs[256]).max() for k in (2, 4, 8)]
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    print(f"RK4 observed order when the sub-step halves: {orders[0]:.3f}, {orders[1]:.3f}")


def free_start() -> None:
    motor = load_motor("motulator-2.2kw")
    T, n = 100e-6, 12000
    voltage = sinusoidal_voltage(math.sqrt(2) * motor.rated.phase_voltage, 50.0, n, T)
    r = simulate_open_loop(motor, voltage, T)
    print(f"free start, no load: {r.speed_rpm[-1]:.4f} rpm after {n * T:.1f} s "
          f"(synchronous 1500 rpm)")


if __name__ == "__main__":
    locked_speed("motulator-2.2kw", 1438.0, 1.5)
    locked_speed("motulator-2.2kw", 900.0, 1.5)
    locked_speed("paper-2.2kw", 1470.0, 12.0)
    energy_balance(0.0)
    energy_balance(8.0)
    rk4_order()
    free_start()
