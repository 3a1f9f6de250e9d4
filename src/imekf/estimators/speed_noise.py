"""The speed process noise that follows the commanded acceleration.

The paper's EKF takes the speed for a random walk of density q_w. Its estimate then
follows a ramp of slope a (electrical rad/s^2) with the lag a / omega_bw, where
omega_bw = eta |psi_r| sqrt(q_w / q_i) is the bandwidth of the speed estimate
(:func:`imekf.estimators.ekf.speed_bandwidth`; eta = L_m / (sigma L_s L_r),
:func:`imekf.motor.model.model_coefficients`). Solving lag = a / omega_bw for q_w gives
the density that holds the lag at a budget L (electrical rad/s):

    q_w(a) = q_i (a / (eta |psi_r| L))^2.

A drive knows the acceleration it commands, the slope a* of its speed reference (the
acceleration the speed controller feeds forward), so it can schedule

    q_w(k) = max(q_w0, q_i (|a*(k)| / (eta max(|psi_r_hat|, psi_floor) L))^2)

with q_w0 the constant density (:attr:`EkfConfig.process_noise_speed_density`) and the
flux estimate's magnitude floored at psi_floor (the bandwidth vanishes with the flux, so
without a floor the rule would ask for an unbounded density while the motor is
de-energised). With a* = 0 (constant speed, load steps, speed steps, a log without a
reference) the max picks q_w0 and the filter is today's, bit for bit: the per-step entry
is then set to the very number it held. Both sides scale with T (Q_k = q_c T), so the
rule reads the same per step: Q_k[4, 4] = max(Q0_k[4, 4], Q_k[0, 0] (...)^2).

Only Q changes; the filter's model and Jacobian stay the paper's. The compiled part reads
and writes the ``schedule`` and ``process_noise`` arrays of the estimator's
:class:`~imekf.estimators.registry.Workspace` (slots ``S_*``); the caller (the drive
loop) writes the commanded acceleration into slot :data:`S_ACCELERATION` before each
step, and nothing else writes it, so a record run on a log keeps a* = 0.
"""

from __future__ import annotations

import math

from imekf.precompiled import njit

S_ACCELERATION = 0
"""Slot of the commanded electrical acceleration a* over the coming prediction, rad/s^2."""
S_BASE = 1
"""Slot of the constant speed entry of Q per step, Q0_k[4, 4] = q_w0 T, (rad/s)^2."""
S_ETA = 2
"""Slot of eta = L_m / (sigma L_s L_r) of the filter's motor, 1/(H s)."""
S_LAG = 3
"""Slot of the lag budget L, electrical rad/s; 0: the rule is off (Q is never touched)."""
S_FLUX_FLOOR = 4
"""Slot of psi_floor, Wb."""
N_SCHEDULE = 5
"""Length of the workspace's schedule array."""


@njit(cache=True)
def scheduled_speed_noise(base, current_noise, acceleration, flux, eta, lag, flux_floor):
    """The speed entry of Q for one step: max(base, q_i (|a*| / (eta psi L))^2).

    Parameters
    ----------
    base : float
        q_w0 T, (rad/s)^2 per step (or the density q_w0, (rad/s)^2/s, with
        ``current_noise`` a density too).
    current_noise : float
        q_i T, A^2 per step (or q_i, A^2/s).
    acceleration : float
        Commanded electrical acceleration a*, rad/s^2 (either sign).
    flux : float
        Rotor flux estimate magnitude |psi_r_hat|, Wb.
    eta : float
        L_m / (sigma L_s L_r), 1/(H s).
    lag : float
        Lag budget L, electrical rad/s (> 0).
    flux_floor : float
        psi_floor, Wb (> 0).

    Returns
    -------
    float
        The entry, in the units of ``base``; exactly ``base`` when it is the larger.
    """
    ratio = abs(acceleration) / (eta * max(flux, flux_floor) * lag)
    wanted = current_noise * ratio * ratio
    return wanted if wanted > base else base


@njit(cache=True)
def schedule_speed_noise(schedule, process_noise, state):
    """Set Q[4, 4] of a workspace for the coming step from its schedule (in place).

    Does nothing when the rule is off (``schedule[S_LAG]`` zero); otherwise
    Q[4, 4] = :func:`scheduled_speed_noise` of the workspace's current entry Q[0, 0],
    the acceleration in ``schedule[S_ACCELERATION]`` and the flux estimate in
    ``state[2:4]``.
    """
    lag = schedule[S_LAG]
    if lag > 0.0:
        process_noise[4, 4] = scheduled_speed_noise(
            schedule[S_BASE], process_noise[0, 0], schedule[S_ACCELERATION],
            math.hypot(state[2], state[3]), schedule[S_ETA], lag, schedule[S_FLUX_FLOOR])
