"""The motor as a plant: fixed-step RK4 integration of :mod:`imekf.motor.model`.

Voltages are held constant over each sample period (zero-order hold, as an
inverter's averaged output or a DSP's commanded voltage); inside each period
the model is integrated by classical fourth-order Runge-Kutta with equal
sub-steps. Forward Euler is not used for the plant: it is unstable on the flux
equations at ordinary sample periods (docs/model.md, "Numerical notes").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imekf.errors import ParameterError
from imekf.motor.model import (
    electromagnetic_torque,
    is_saturable,
    parameter_tuple,
    saturated_state_derivatives,
    state_derivatives,
)
from imekf.motor.parameters import MotorParameters
from imekf.precompiled import njit

N_STATES = 5
DEFAULT_MAX_SUBSTEP = 20e-6
"""Longest RK4 sub-step, s. At 20 microseconds the per-step error of RK4 on the
shipped motors is far below the 1e-6 relative level (tests check 4th-order
convergence); the fastest mode (|lambda| ~ 1/(sigma tau_s) + omega) times the
step stays below 0.05."""


@njit(cache=True)
def rk4_advance(x, u_sa, u_sb, load_torque, speed_locked, params, duration, n_substeps):
    """Advance the plant state in place over ``duration`` with constant voltage.

    Parameters
    ----------
    x : ndarray, shape (5,)
        State [i_sa, i_sb, psi_ra, psi_rb, omega_r] (A, Wb, electrical rad/s); updated.
    u_sa, u_sb : float
        Stator voltage held over the interval, V.
    load_torque : float
        Load torque held over the interval, N m.
    speed_locked : bool
        Hold the speed constant (locked or driven rotor).
    params : ndarray
        Packed motor parameters.
    duration : float
        Interval length, s.
    n_substeps : int
        Number of equal RK4 steps.

    Notes
    -----
    The stages are scalar locals and the parameters a tuple read once, so the
    loop allocates nothing and the coefficient divisions of the model are
    computed once per call rather than once per stage. A motor with a saturation
    curve (:func:`imekf.motor.model.is_saturable`) is integrated by
    :func:`rk4_advance_saturated` instead; without one this function is unchanged.
    """
    if is_saturable(params):
        rk4_advance_saturated(x, u_sa, u_sb, load_torque, speed_locked, params, duration,
                              n_substeps)
        return
    _rk4_substeps(state_derivatives, parameter_tuple(params), x, u_sa, u_sb, load_torque,
                  speed_locked, duration / n_substeps, n_substeps)


@njit(cache=True)
def rk4_advance_saturated(x, u_sa, u_sb, load_torque, speed_locked, params, duration,
                          n_substeps):
    """:func:`rk4_advance` for a motor with a saturation curve (same arguments).

    The same classical RK4 on :func:`imekf.motor.model.saturated_state_derivatives`:
    the magnetizing inductance L_M(|psi_r|) is evaluated at every stage's own state.
    """
    _rk4_substeps(saturated_state_derivatives, params, x, u_sa, u_sb, load_torque,
                  speed_locked, duration / n_substeps, n_substeps)


@njit(cache=True, inline="always")
def _rk4_substeps(f, p, x, u_sa, u_sb, load_torque, speed_locked, h, n_substeps):
    """``n_substeps`` classical RK4 steps of ``h`` (s) of ``x`` in place, the derivatives
    ``f(i_sa, i_sb, psi_ra, psi_rb, omega_r, u_sa, u_sb, load_torque, speed_locked, p)``
    (the model's, with its parameters ``p`` as ``f`` takes them); on scalar locals."""
    a0, a1, a2, a3, a4 = x[0], x[1], x[2], x[3], x[4]
    for _ in range(n_substeps):
        k1 = f(a0, a1, a2, a3, a4, u_sa, u_sb, load_torque, speed_locked, p)
        k2 = f(a0 + 0.5 * h * k1[0], a1 + 0.5 * h * k1[1], a2 + 0.5 * h * k1[2],
               a3 + 0.5 * h * k1[3], a4 + 0.5 * h * k1[4], u_sa, u_sb, load_torque,
               speed_locked, p)
        k3 = f(a0 + 0.5 * h * k2[0], a1 + 0.5 * h * k2[1], a2 + 0.5 * h * k2[2],
               a3 + 0.5 * h * k2[3], a4 + 0.5 * h * k2[4], u_sa, u_sb, load_torque,
               speed_locked, p)
        k4 = f(a0 + h * k3[0], a1 + h * k3[1], a2 + h * k3[2], a3 + h * k3[3],
               a4 + h * k3[4], u_sa, u_sb, load_torque, speed_locked, p)
        w = h / 6.0
        a0 += w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        a1 += w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        a2 += w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        a3 += w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        a4 += w * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
    x[0] = a0
    x[1] = a1
    x[2] = a2
    x[3] = a3
    x[4] = a4


@njit(cache=True)
def _run_open_loop(initial_state, stator_voltage, load_torque, speed_locked, params,
                   sample_period, n_substeps):
    n = stator_voltage.shape[0]
    states = np.empty((n + 1, N_STATES))
    torque = np.empty(n + 1)
    x = initial_state.copy()
    states[0] = x
    torque[0] = electromagnetic_torque(x[0], x[1], x[2], x[3], params)
    for k in range(n):
        rk4_advance(x, stator_voltage[k, 0], stator_voltage[k, 1], load_torque[k],
                    speed_locked, params, sample_period, n_substeps)
        states[k + 1] = x
        torque[k + 1] = electromagnetic_torque(x[0], x[1], x[2], x[3], params)
    return states, torque


@dataclass(frozen=True)
class PlantResult:
    """Trajectory of the plant at the sample instants t_0 .. t_N (N + 1 rows).

    Attributes
    ----------
    time : ndarray, shape (N + 1,)
        Sample instants, s.
    stator_current : ndarray, shape (N + 1, 2)
        Stator current alpha, beta, A (amplitude invariant).
    rotor_flux : ndarray, shape (N + 1, 2)
        Rotor flux linkage alpha, beta, Wb.
    electrical_speed : ndarray, shape (N + 1,)
        Rotor speed omega_r, electrical rad/s.
    speed_rpm : ndarray, shape (N + 1,)
        Rotor mechanical speed, rpm.
    torque : ndarray, shape (N + 1,)
        Electromagnetic torque, N m.
    stator_voltage : ndarray, shape (N, 2)
        The voltage applied over [t_k, t_k+1), V.
    load_torque : ndarray, shape (N,)
        Load torque over [t_k, t_k+1), N m.
    """

    time: np.ndarray
    stator_current: np.ndarray
    rotor_flux: np.ndarray
    electrical_speed: np.ndarray
    speed_rpm: np.ndarray
    torque: np.ndarray
    stator_voltage: np.ndarray
    load_torque: np.ndarray

    @property
    def states(self) -> np.ndarray:
        """The full state, shape (N + 1, 5): [i_sa, i_sb, psi_ra, psi_rb, omega_r]."""
        return np.column_stack([self.stator_current, self.rotor_flux, self.electrical_speed])


def substeps_for(sample_period: float, max_substep: float = DEFAULT_MAX_SUBSTEP) -> int:
    """Number of RK4 sub-steps so that none is longer than ``max_substep`` (s)."""
    return max(1, math.ceil(sample_period / max_substep - 1e-9))


def simulate_open_loop(
    motor: MotorParameters,
    stator_voltage: np.ndarray,
    sample_period: float,
    load_torque: float | np.ndarray = 0.0,
    initial_state: np.ndarray | None = None,
    locked_speed: float | None = None,
    n_substeps: int | None = None,
) -> PlantResult:
    """Run the motor open loop from voltage samples held over each period.

    Parameters
    ----------
    motor : MotorParameters
        The motor.
    stator_voltage : array_like, shape (N, 2)
        Alpha-beta stator voltage, V; row k is applied over [t_k, t_k+1).
    sample_period : float
        T, s.
    load_torque : float or array_like, shape (N,)
        Load torque, N m, constant or per period.
    initial_state : array_like, shape (5,), optional
        [i_sa, i_sb, psi_ra, psi_rb, omega_r] at t_0 (A, Wb, electrical rad/s);
        zero (de-energised, standing) by default. With ``locked_speed`` its
        speed entry is replaced.
    locked_speed : float, optional
        If given, the rotor is held at this electrical speed (rad/s) instead of
        following the mechanical equation.
    n_substeps : int, optional
        RK4 sub-steps per period; by default enough for steps of at most
        :data:`DEFAULT_MAX_SUBSTEP`.

    Returns
    -------
    PlantResult
    """
    voltage = np.ascontiguousarray(stator_voltage, dtype=np.float64)
    if voltage.ndim != 2 or voltage.shape[1] != 2:
        raise ParameterError(f"stator_voltage must have shape (N, 2), got {voltage.shape}")
    if not (math.isfinite(sample_period) and sample_period > 0):
        raise ParameterError(f"sample_period must be positive, got {sample_period!r}")
    n = voltage.shape[0]
    load = np.broadcast_to(np.asarray(load_torque, dtype=np.float64), (n,)).copy()
    x0 = np.zeros(N_STATES) if initial_state is None else np.array(initial_state, dtype=float)
    if x0.shape != (N_STATES,):
        raise ParameterError(f"initial_state must have 5 entries, got shape {x0.shape}")
    if locked_speed is not None:
        x0[4] = locked_speed
    steps = substeps_for(sample_period) if n_substeps is None else int(n_substeps)
    if steps < 1:
        raise ParameterError(f"n_substeps must be at least 1, got {n_substeps!r}")
    states, torque = _run_open_loop(
        x0, voltage, load, locked_speed is not None, motor.pack(), sample_period, steps
    )
    return PlantResult(
        time=np.arange(n + 1) * sample_period,
        stator_current=states[:, 0:2],
        rotor_flux=states[:, 2:4],
        electrical_speed=states[:, 4],
        speed_rpm=motor.rpm_from_electrical(states[:, 4]),
        torque=torque,
        stator_voltage=voltage,
        load_torque=load,
    )


def sinusoidal_voltage(
    amplitude: float, frequency: float, n_samples: int, sample_period: float
) -> np.ndarray:
    """A balanced supply in alpha-beta, shape (n_samples, 2), V.

    The value held over [t_k, t_k+1) is the sinusoid at the middle of that
    period, so the staircase has no half-period phase lag; its fundamental is
    within (omega T)^2 / 24 of ``amplitude`` (4e-6 at 50 Hz, 100 us).

    Parameters
    ----------
    amplitude : float
        Peak phase voltage (= alpha-beta magnitude), V.
    frequency : float
        Supply frequency, Hz (negative reverses the sequence).
    n_samples : int
        Number of periods.
    sample_period : float
        T, s.
    """
    phase = 2.0 * math.pi * frequency * (np.arange(n_samples) + 0.5) * sample_period
    return amplitude * np.column_stack([np.cos(phase), np.sin(phase)])
