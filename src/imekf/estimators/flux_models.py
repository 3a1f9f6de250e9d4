"""Rotor-flux MRAS speed estimator (Schauder) and the sensored current model.

Both work on the same state layout as the EKFs in their first five entries,
``x = [i_sa, i_sb, psi_ra, psi_rb, omega_r, ...]`` (measured current, the
rotor flux used for orientation, the speed), so the controller reads any
estimator the same way.

``current-model`` (:data:`CURRENT_MODEL`)
    The rotor equation of :mod:`imekf.motor.model` driven by the measured
    current and the *true* (encoder) speed: d psi/dt = (Lm/tau_r) i
    - psi/tau_r + j omega_r psi, discretized exactly (zero-order hold on the
    current over the period, trapezoidal average of the two samples). The
    reference line of a comparison: indirect field orientation with a sensor.

``mras`` (:data:`MRAS`)
    The classic model-reference adaptive system of Schauder ("Adaptive speed
    identification for vector control of induction motors without rotational
    transducers", IEEE IAS Annual Meeting 1989, the paper's reference [3]):

    - reference model, the stator voltage equation (independent of speed):
      psi_v = (Lr/Lm) (lambda - sigma Ls i), lambda = integral of (u - Rs i);
    - adjustable model, the current model above with the estimated speed;
    - the pure integrator is replaced by a first-order low-pass at ``cutoff``
      (rad/s) to stop drift, and the same high-pass is applied to the
      adjustable model's flux and to the current, so both sides carry the
      same filter and compare like with like (Schauder's own remedy);
    - speed adaptation: omega^ = kp e + ki integral(e), with
      e = (psi_i x psi_v) / (|psi_i| |psi_v|) (the sine of the angle between
      the two flux estimates).

    Orientation uses the adjustable model's (unfiltered) flux. Below a few
    times ``cutoff`` in stator frequency the reference model loses the flux
    and the scheme fails: this is the weakness the paper argues against.

State slots beyond the first five (``x`` has :data:`N_FLUX_MODEL_STATE` entries):
5 speed integrator, 6-7 lambda (V s), 8-9 high-passed adjustable flux (Wb),
10-11 high-passed current (A), 12-13 previous measured current (A).
"""

from __future__ import annotations

import cmath
import math

from imekf.estimators.status import NOT_FINITE, OK
from imekf.motor.parameters import LM, LR, LS, RR, RS
from imekf.precompiled import njit

CURRENT_MODEL = 4
MRAS = 5
N_FLUX_MODEL_STATE = 14


@njit(cache=True)
def current_model_advance(psi, i_mean, omega_r, params, T):
    """Exact step of the rotor equation over T with constant current and speed.

    Parameters
    ----------
    psi : complex
        Rotor flux at the start, Wb.
    i_mean : complex
        Stator current over the period, A.
    omega_r : float
        Rotor speed, electrical rad/s.
    params : ndarray
        Packed motor parameters.
    T : float
        s.
    """
    inv_tau_r = params[RR] / params[LR]
    a = complex(-inv_tau_r, omega_r)
    e = cmath.exp(a * T)
    return e * psi + (e - 1.0) / a * (params[LM] * inv_tau_r) * i_mean


@njit(cache=True)
def flux_model_step(kind, x, u_sa, u_sb, z_sa, z_sb, true_speed, params, T, gains):
    """One period of the current model or the MRAS, x updated in place.

    Parameters
    ----------
    kind : int
        :data:`CURRENT_MODEL` or :data:`MRAS`.
    x : ndarray, shape (N_FLUX_MODEL_STATE,)
        State (see the module docstring); on the first call (all zero) the
        previous current is taken as the present one.
    u_sa, u_sb : float
        Voltage applied over the period just ended, V.
    z_sa, z_sb : float
        Stator current sampled at its end, A.
    true_speed : float
        Encoder speed, electrical rad/s (current model only).
    params : ndarray
        Packed motor parameters (nominal).
    T : float
        s.
    gains : ndarray, shape (3,)
        MRAS kp (rad/s), ki (rad/s^2) and low-pass cutoff (rad/s).

    Returns
    -------
    int
        :data:`OK` or :data:`NOT_FINITE`.
    """
    i_now = complex(z_sa, z_sb)
    i_prev = complex(x[12], x[13])
    i_mean = 0.5 * (i_now + i_prev)
    psi_prev = complex(x[2], x[3])
    speed = true_speed if kind == CURRENT_MODEL else x[4]
    psi = current_model_advance(psi_prev, i_mean, speed, params, T)
    x[0] = z_sa
    x[1] = z_sb
    x[2] = psi.real
    x[3] = psi.imag
    if kind == CURRENT_MODEL:
        x[4] = true_speed
    else:
        kp = gains[0]
        ki = gains[1]
        cutoff = gains[2]
        alpha = math.exp(-cutoff * T)
        gain = (1.0 - alpha) / (cutoff * T)  # discrete 1/(s + c) over one period
        # reference model: lambda = LPF(integral of u - Rs i) = HPF(stator flux)
        emf = complex(u_sa, u_sb) - params[RS] * i_mean
        lam = alpha * complex(x[6], x[7]) + gain * T * emf
        i_hp = alpha * complex(x[10], x[11]) + gain * (i_now - i_prev)
        psi_hp = alpha * complex(x[8], x[9]) + gain * (psi - psi_prev)
        lm = params[LM]
        lr = params[LR]
        sigma_ls = params[LS] - lm * lm / lr
        psi_v = lr / lm * (lam - sigma_ls * i_hp)
        cross = psi_hp.real * psi_v.imag - psi_hp.imag * psi_v.real
        norm = abs(psi_hp) * abs(psi_v)
        error = cross / norm if norm > 1e-9 else 0.0
        x[5] += ki * T * error
        x[4] = x[5] + kp * error
        x[6] = lam.real
        x[7] = lam.imag
        x[8] = psi_hp.real
        x[9] = psi_hp.imag
        x[10] = i_hp.real
        x[11] = i_hp.imag
    x[12] = z_sa
    x[13] = z_sb
    for k in range(N_FLUX_MODEL_STATE):
        if not math.isfinite(x[k]):
            return NOT_FINITE
    return OK
