"""The continuous-time induction-motor model: the one place the equations live.

Stationary alpha-beta frame, amplitude-invariant Clarke transform, state

    x = [i_sa, i_sb, psi_ra, psi_rb, omega_r]

stator current (A), rotor flux linkage (Wb) and rotor speed in electrical
rad/s (omega_r = p omega_m). With sigma = 1 - Lm^2/(Ls Lr), tau_r = Lr/Rr,
xi = Rs/(sigma Ls) + Lm^2/(sigma Ls Lr tau_r), eta = Lm/(sigma Ls Lr) and
b = 1/(sigma Ls) (docs/model.md, "The continuous-time motor model"; the
paper's printed signs are wrong in three places, see docs/corrections.md):

    d i_sa/dt   = -xi i_sa + (eta/tau_r) psi_ra + eta omega_r psi_rb + b u_sa
    d i_sb/dt   = -xi i_sb - eta omega_r psi_ra + (eta/tau_r) psi_rb + b u_sb
    d psi_ra/dt = (Lm/tau_r) i_sa - psi_ra/tau_r - omega_r psi_rb
    d psi_rb/dt = (Lm/tau_r) i_sb + omega_r psi_ra - psi_rb/tau_r
    T_e         = (3/2) p (Lm/Lr) (psi_ra i_sb - psi_rb i_sa)
    J d omega_m/dt = T_e - T_L - B omega_m

The plant integrates these; the Euler filter model of the EKF is built from
:func:`electrical_derivatives` itself, so both use the same equations.
"""

from __future__ import annotations

from numba import njit

from imekf.motor.parameters import FRICTION, INERTIA, LM, LR, LS, POLE_PAIRS, RR, RS


@njit(cache=True)
def parameter_tuple(params):
    """The packed parameters (:meth:`MotorParameters.pack`) as a tuple of 8 floats in slot
    order: read once, then held in registers by a compiled loop (the same slot constants
    index it, so every function here takes either)."""
    return (params[RS], params[RR], params[LS], params[LR], params[LM], params[POLE_PAIRS],
            params[INERTIA], params[FRICTION])


@njit(cache=True)
def model_coefficients(params):
    """Coefficients of the electrical equations.

    Parameters
    ----------
    params : ndarray
        Packed motor parameters (:meth:`MotorParameters.pack`).

    Returns
    -------
    xi : float
        Current self-damping, 1/s.
    eta : float
        Flux-to-current coupling, 1/(H s) per (rad/s) (eta = Lm/(sigma Ls Lr)).
    b : float
        Voltage gain of the current equations, 1/H (b = 1/(sigma Ls)).
    inv_tau_r : float
        1/tau_r, 1/s.
    """
    rs = params[RS]
    rr = params[RR]
    ls = params[LS]
    lr = params[LR]
    lm = params[LM]
    sigma = 1.0 - lm * lm / (ls * lr)
    inv_tau_r = rr / lr
    xi = rs / (sigma * ls) + lm * lm * inv_tau_r / (sigma * ls * lr)
    eta = lm / (sigma * ls * lr)
    b = 1.0 / (sigma * ls)
    return xi, eta, b, inv_tau_r


@njit(cache=True)
def electrical_derivatives(i_sa, i_sb, psi_ra, psi_rb, omega_r, u_sa, u_sb, params):
    """Time derivatives of stator current and rotor flux (alpha-beta).

    Parameters
    ----------
    i_sa, i_sb : float
        Stator current, A.
    psi_ra, psi_rb : float
        Rotor flux linkage, Wb.
    omega_r : float
        Rotor speed, electrical rad/s.
    u_sa, u_sb : float
        Stator voltage, V.
    params : ndarray
        Packed motor parameters.

    Returns
    -------
    tuple of float
        (d i_sa/dt, d i_sb/dt) in A/s, (d psi_ra/dt, d psi_rb/dt) in Wb/s.
    """
    xi, eta, b, inv_tau_r = model_coefficients(params)
    return electrical_derivatives_from(i_sa, i_sb, psi_ra, psi_rb, omega_r, u_sa, u_sb,
                                       xi, eta, b, inv_tau_r, params[LM])


@njit(cache=True, inline="always")
def electrical_derivatives_from(i_sa, i_sb, psi_ra, psi_rb, omega_r, u_sa, u_sb, xi, eta, b,
                                inv_tau_r, lm):
    """:func:`electrical_derivatives` from the coefficients of :func:`model_coefficients`
    and Lm (H): the equations themselves, for loops that compute the coefficients once."""
    d_i_sa = -xi * i_sa + eta * inv_tau_r * psi_ra + eta * omega_r * psi_rb + b * u_sa
    d_i_sb = -xi * i_sb - eta * omega_r * psi_ra + eta * inv_tau_r * psi_rb + b * u_sb
    d_psi_ra = lm * inv_tau_r * i_sa - inv_tau_r * psi_ra - omega_r * psi_rb
    d_psi_rb = lm * inv_tau_r * i_sb + omega_r * psi_ra - inv_tau_r * psi_rb
    return d_i_sa, d_i_sb, d_psi_ra, d_psi_rb


@njit(cache=True)
def electromagnetic_torque(i_sa, i_sb, psi_ra, psi_rb, params):
    """Electromagnetic torque T_e = (3/2) p (Lm/Lr) (psi_ra i_sb - psi_rb i_sa), N m."""
    return 1.5 * params[POLE_PAIRS] * params[LM] / params[LR] * (psi_ra * i_sb - psi_rb * i_sa)


@njit(cache=True)
def speed_derivative(torque, load_torque, omega_r, params):
    """d omega_r/dt in electrical rad/s^2 from J d omega_m/dt = T_e - T_L - B omega_m.

    Parameters
    ----------
    torque : float
        Electromagnetic torque T_e, N m.
    load_torque : float
        Load torque T_L, N m (positive opposes positive rotation).
    omega_r : float
        Rotor speed, electrical rad/s.
    params : ndarray
        Packed motor parameters.
    """
    p = params[POLE_PAIRS]
    omega_m = omega_r / p
    return p * (torque - load_torque - params[FRICTION] * omega_m) / params[INERTIA]


@njit(cache=True)
def state_derivatives(i_sa, i_sb, psi_ra, psi_rb, omega_r, u_sa, u_sb, load_torque,
                      speed_locked, params):
    """Derivative of the full plant state, as a tuple (no arrays: for hot loops).

    Same quantities as :func:`state_derivative`; ``params`` may be the packed
    array or a tuple of its entries (a tuple lets the compiler hoist the
    coefficient divisions out of a loop).

    Returns
    -------
    tuple of 5 float
        d i_sa/dt, d i_sb/dt (A/s), d psi_ra/dt, d psi_rb/dt (Wb/s),
        d omega_r/dt (electrical rad/s^2).
    """
    d0, d1, d2, d3 = electrical_derivatives(i_sa, i_sb, psi_ra, psi_rb, omega_r, u_sa, u_sb,
                                            params)
    if speed_locked:
        d4 = 0.0
    else:
        torque = electromagnetic_torque(i_sa, i_sb, psi_ra, psi_rb, params)
        d4 = speed_derivative(torque, load_torque, omega_r, params)
    return d0, d1, d2, d3, d4


@njit(cache=True)
def state_derivative(x, u_sa, u_sb, load_torque, speed_locked, params, dx):
    """Derivative of the full plant state x = [i_sa, i_sb, psi_ra, psi_rb, omega_r].

    Parameters
    ----------
    x : ndarray, shape (5,)
        State (A, A, Wb, Wb, electrical rad/s).
    u_sa, u_sb : float
        Stator voltage, V.
    load_torque : float
        Load torque, N m.
    speed_locked : bool
        If true the speed is held (d omega_r/dt = 0), as on a dynamometer.
    params : ndarray
        Packed motor parameters.
    dx : ndarray, shape (5,)
        Output, written in place.
    """
    d = state_derivatives(x[0], x[1], x[2], x[3], x[4], u_sa, u_sb, load_torque,
                          speed_locked, params)
    for j in range(5):
        dx[j] = d[j]
