"""Test data from the project's plant: a motor on a sinusoidal supply, sampled like a DSP."""

import math

import numpy as np

from imekf.motor.plant import simulate_open_loop, sinusoidal_voltage


def adc(phase_current, rng, noise_std=0.02, bits=12, full_scale=15.0):
    """Noise, then a symmetric ADC of ``bits`` over +-full_scale (A)."""
    lsb = 2 * full_scale / 2**bits
    return np.round((phase_current + rng.normal(0, noise_std, phase_current.shape)) / lsb) * lsb


def measured_alpha_beta(stator_current, rng, **adc_options):
    """Phases a, b through the ADC, c = -a - b, back to alpha-beta."""
    i_a = stator_current[:, 0]
    i_b = -0.5 * stator_current[:, 0] + math.sqrt(3) / 2 * stator_current[:, 1]
    i_a, i_b = adc(i_a, rng, **adc_options), adc(i_b, rng, **adc_options)
    return np.column_stack([i_a, (i_a + 2 * i_b) / math.sqrt(3)])


def loaded_steady_state_log(motor, load_torque, duration, sample_period=1e-4, settle=1.5,
                            seed=1, **adc_options):
    """Run a direct-on-line start under load, then log ``duration`` s of the steady state.

    Returns (voltage (N,2), measured current (N,2), true states (N,5)); row k:
    current at t_k, voltage applied over [t_k, t_k+1).
    """
    n_settle = int(round(settle / sample_period))
    n = int(round(duration / sample_period))
    voltage = sinusoidal_voltage(math.sqrt(2) * motor.rated.phase_voltage, motor.rated.frequency,
                                 n_settle + n, sample_period)
    result = simulate_open_loop(motor, voltage, sample_period, load_torque=load_torque)
    rows = slice(n_settle, n_settle + n)
    states = result.states[rows]
    rng = np.random.default_rng(seed)
    return voltage[rows], measured_alpha_beta(states[:, :2], rng, **adc_options), states
