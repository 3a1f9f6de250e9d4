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

Magnetic saturation (docs/model.md, "Magnetic saturation"): on a motor with a
saturation curve (inverse-Gamma circuit, L_r = L_m) the magnetizing inductance is
L_M(|psi_r|) = L_M0 / (1 + (beta |psi_r|)^S) (:func:`magnetizing_inductance_at`), and
the same equations hold with L_m = L_r = L_M(|psi_r|), L_s = L_ls + L_M(|psi_r|)
(:func:`saturated_parameters`, :func:`saturated_state_derivatives`). That is exact,
not an approximation: the states (i_s, psi_r) are a constant linear map of the flux
states (psi_s = L_ls i_s + psi_r, L_ls constant), so no dL/dt terms arise.
"""

from __future__ import annotations

import math

from imekf.motor.parameters import (
    FRICTION,
    INERTIA,
    LM,
    LR,
    LS,
    N_PACKED,
    POLE_PAIRS,
    RR,
    RS,
    SAT_COEFFICIENT,
    SAT_EXPONENT,
    SAT_INDUCTANCE,
)
from imekf.precompiled import njit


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

    Parameters
    ----------
    i_sa, i_sb, psi_ra, psi_rb, omega_r : float
        The state: stator current (A), rotor flux (Wb), speed (electrical rad/s).
    u_sa, u_sb : float
        Stator voltage, V.
    load_torque : float
        Load torque, N m.
    speed_locked : bool
        If true the speed is held (d omega_r/dt = 0), as on a dynamometer.
    params : ndarray or tuple
        The packed motor parameters, or a tuple of their entries (a tuple lets the
        compiler hoist the coefficient divisions out of a loop).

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
def is_saturable(params):
    """Does the packed motor carry a saturation curve (slot SAT_COEFFICIENT above 0)?"""
    return params[SAT_COEFFICIENT] > 0.0


@njit(cache=True)
def magnetizing_inductance_at(flux, params):
    """Magnetizing inductance at the rotor flux magnitude ``flux`` (Wb), H.

    L_M(psi) = L_M0 / (1 + (beta psi)^S) from the curve slots of the packed
    parameters (:class:`~imekf.motor.parameters.SaturationCurve`); without a curve,
    the constant ``params[LM]``.
    """
    if params[SAT_COEFFICIENT] > 0.0:
        return curve_inductance(flux, params[SAT_INDUCTANCE], params[SAT_COEFFICIENT],
                                params[SAT_EXPONENT])
    return params[LM]


@njit(cache=True)
def curve_inductance(flux, unsaturated, coefficient, exponent):
    """The saturation curve L_M0 / (1 + (beta |psi|)^S) at the flux ``flux`` (Wb), H, from
    its three numbers (L_M0 in H, beta in 1/Wb, S) as they are being fitted
    (:mod:`imekf.identify`); :func:`magnetizing_inductance_at` for a motor's curve."""
    return unsaturated / (1.0 + (coefficient * abs(flux)) ** exponent)


@njit(cache=True)
def magnetizing_inductance_slope(flux, params):
    """d L_M / d psi at the rotor flux magnitude ``flux`` (Wb), H/Wb (0 without a curve).

    d/dpsi [L_M0 / (1 + (beta psi)^S)] = -L_M0 S beta (beta psi)^(S-1) / (1 + (beta psi)^S)^2.
    """
    if params[SAT_COEFFICIENT] > 0.0 and flux != 0.0:
        beta = params[SAT_COEFFICIENT]
        s = params[SAT_EXPONENT]
        x = beta * abs(flux)
        power = x ** s
        slope = -params[SAT_INDUCTANCE] * s * beta * power / x / ((1.0 + power) ** 2)
        return slope if flux > 0.0 else -slope
    return 0.0


@njit(cache=True)
def saturated_parameters(flux, params, out):
    """The packed parameters with the inductances of the saturation curve at ``flux``.

    Writes into ``out`` (length >= N_PACKED) a copy of ``params`` with
    L_m = L_r = L_M(flux) and L_s = L_ls + L_M(flux), L_ls = params[LS] - params[LM]
    (the stator leakage of the inverse-Gamma circuit is L_sigma, constant); every
    function of this module then evaluates the saturated machine at that flux.
    Without a curve the copy is exact.
    """
    for i in range(N_PACKED):
        out[i] = params[i]
    if params[SAT_COEFFICIENT] > 0.0:
        lm = magnetizing_inductance_at(flux, params)
        out[LS] = params[LS] - params[LM] + lm
        out[LR] = lm
        out[LM] = lm


@njit(cache=True)
def saturated_coefficients(flux, params):
    """:func:`model_coefficients` of the saturated machine at the rotor flux ``flux`` (Wb).

    For the inverse-Gamma circuit with L_m = L_r = L and L_s = L_sigma + L
    (L_sigma = params[LS] - params[LM]): sigma L_s = L_sigma, so
    xi = (R_s + R_r) / L_sigma, eta = b = 1 / L_sigma and 1/tau_r = R_r / L;
    only 1/tau_r follows the flux. Returns (xi, eta, b, 1/tau_r, L) (1/s, 1/H, 1/H,
    1/s, H). Without a curve: :func:`model_coefficients` and params[LM].
    """
    if params[SAT_COEFFICIENT] > 0.0:
        lm = magnetizing_inductance_at(flux, params)
        l_sigma = params[LS] - params[LM]
        inv_l = 1.0 / l_sigma
        return (params[RS] + params[RR]) * inv_l, inv_l, inv_l, params[RR] / lm, lm
    xi, eta, b, inv_tau_r = model_coefficients(params)
    return xi, eta, b, inv_tau_r, params[LM]


@njit(cache=True)
def saturated_state_derivatives(i_sa, i_sb, psi_ra, psi_rb, omega_r, u_sa, u_sb, load_torque,
                                speed_locked, params):
    """:func:`state_derivatives` of a motor with a saturation curve (packed array).

    The equations of the module docstring with L_m = L_r = L_M(|psi_r|) and
    L_s = L_sigma + L_M(|psi_r|), evaluated at the state itself; the torque is
    (3/2) p psi_r x i_s (L_m / L_r = 1 at any saturation).
    """
    xi, eta, b, inv_tau_r, lm = saturated_coefficients(math.hypot(psi_ra, psi_rb), params)
    d0, d1, d2, d3 = electrical_derivatives_from(i_sa, i_sb, psi_ra, psi_rb, omega_r, u_sa,
                                                 u_sb, xi, eta, b, inv_tau_r, lm)
    if speed_locked:
        d4 = 0.0
    else:
        torque = electromagnetic_torque(i_sa, i_sb, psi_ra, psi_rb, params)
        d4 = speed_derivative(torque, load_torque, omega_r, params)
    return d0, d1, d2, d3, d4
