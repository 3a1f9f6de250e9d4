"""The plant's integrator: energy conservation, free start, order of convergence."""

import math

import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.motor.plant import simulate_open_loop, sinusoidal_voltage


def _energy_terms(motor, result):
    """Power flows of the amplitude-invariant model (3/2 factors), per sample."""
    i_s = result.stator_current
    psi_r = result.rotor_flux
    lm, lr, ls = motor.magnetizing_inductance, motor.rotor_inductance, motor.stator_inductance
    i_r = (psi_r - lm * i_s) / lr
    psi_s = ls * i_s + lm * i_r
    magnetic = 0.75 * (np.sum(i_s * psi_s, axis=1) + np.sum(i_r * psi_r, axis=1))
    omega_m = result.electrical_speed / motor.pole_pairs
    kinetic = 0.5 * motor.inertia * omega_m**2
    copper = 1.5 * (motor.stator_resistance * np.sum(i_s**2, axis=1)
                    + motor.rotor_resistance * np.sum(i_r**2, axis=1))
    return magnetic, kinetic, copper, omega_m


@pytest.mark.parametrize("load", [0.0, 8.0])
def test_power_balance(loaded_motor, load):
    """Input energy = copper losses + friction + load work + stored magnetic and kinetic."""
    motor = loaded_motor.with_changes(friction=0.01)
    T = 10e-6
    n = 30000  # 0.3 s of a direct-on-line start
    voltage = sinusoidal_voltage(math.sqrt(2) * motor.rated.phase_voltage, 50.0, n, T)
    result = simulate_open_loop(motor, voltage, T, load_torque=load)
    magnetic, kinetic, copper, omega_m = _energy_terms(motor, result)
    trapezoid = lambda y: float(np.sum(0.5 * (y[1:] + y[:-1])) * T)  # noqa: E731
    # voltage is constant over each period: integrate u_k * i(t) with the trapezoid on i
    i_mid = 0.5 * (result.stator_current[1:] + result.stator_current[:-1])
    energy_in = 1.5 * float(np.sum(voltage * i_mid) * T)
    dissipated = trapezoid(copper + motor.friction * omega_m**2 + load * omega_m)
    stored = (magnetic[-1] - magnetic[0]) + (kinetic[-1] - kinetic[0])
    assert energy_in > 100.0
    assert dissipated + stored == pytest.approx(energy_in, rel=1e-3)


def test_free_start_reaches_synchronous_speed(loaded_motor):
    T = 100e-6
    n = 12000
    voltage = sinusoidal_voltage(math.sqrt(2) * loaded_motor.rated.phase_voltage, 50.0, n, T)
    result = simulate_open_loop(loaded_motor, voltage, T)
    assert result.speed_rpm[0] == 0.0
    assert result.speed_rpm[-1] == pytest.approx(1500.0, abs=0.5)
    assert abs(result.torque[-1000:]).max() < 0.05


def test_load_torque_array_and_initial_state(loaded_motor):
    T = 100e-6
    n = 100
    x0 = np.array([1.0, 0.0, 0.5, 0.0, 100.0])
    result = simulate_open_loop(loaded_motor, np.zeros((n, 2)), T,
                                load_torque=np.linspace(0, 5, n), initial_state=x0)
    np.testing.assert_array_equal(result.states[0], x0)
    assert result.time[-1] == pytest.approx(n * T)
    assert result.load_torque.shape == (n,)
    # no voltage: the currents and flux decay, the speed falls under load
    assert result.electrical_speed[-1] < 100.0
    assert np.hypot(*result.rotor_flux[-1]) < 0.5


def test_rk4_converges_at_fourth_order(paper_motor):
    """Halving the sub-step divides the error by about 16."""
    T = 2e-3  # deliberately coarse periods so the truncation error is far above rounding
    n = 100
    voltage = sinusoidal_voltage(300.0, 50.0, n, T)
    x0 = np.array([0.0, 0.0, 0.2, 0.0, 150.0])
    runs = {k: simulate_open_loop(paper_motor, voltage, T, initial_state=x0, n_substeps=k)
            for k in (2, 4, 8, 256)}
    reference = runs[256].states
    errors = [np.abs(runs[k].states - reference).max() for k in (2, 4, 8)]
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(3.7 < q < 4.3 for q in orders), orders


def test_bad_shapes(loaded_motor):
    with pytest.raises(ParameterError, match="stator_voltage"):
        simulate_open_loop(loaded_motor, np.zeros(10), 1e-4)
    with pytest.raises(ParameterError, match="sample_period"):
        simulate_open_loop(loaded_motor, np.zeros((10, 2)), -1.0)
    with pytest.raises(ParameterError, match="initial_state"):
        simulate_open_loop(loaded_motor, np.zeros((10, 2)), 1e-4, initial_state=[1, 2])
