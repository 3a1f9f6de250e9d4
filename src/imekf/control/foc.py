"""Rotor-flux-oriented vector control (FOC) with a speed loop, as compiled pieces.

The d axis of the rotating frame lies along the rotor flux linkage, at the
angle theta = atan2(psi_rb, psi_ra) from the alpha axis; the q axis leads it by
90 degrees. In that frame (amplitude-invariant transforms, SI units) the
stator voltage equation of the model in :mod:`imekf.motor.model` reads

    u_d = R_sigma i_d + sigma L_s di_d/dt - omega_s sigma L_s i_q - (L_m R_r / L_r^2) psi_r
    u_q = R_sigma i_q + sigma L_s di_q/dt + omega_s sigma L_s i_d + omega_r (L_m / L_r) psi_r

with R_sigma = R_s + R_r (L_m / L_r)^2 the resistance a fast current change
sees, omega_s the synchronous (flux) speed, omega_r the rotor speed (both
electrical rad/s), and

    T_e = (3/2) p (L_m / L_r) psi_r i_q,     tau_r d psi_r/dt + psi_r = L_m i_d,
    omega_s = omega_r + R_r L_m i_q / (L_r psi_r).

The pieces, each a plain function over floats and float64 arrays, compiled
with numba and usable alone (also with ``NUMBA_DISABLE_JIT=1``):

* :func:`current_controller_gains`: internal-model design from a bandwidth.
* :func:`speed_controller_gains`, :func:`speed_reference_gain`: the speed PI from
  J, in IP or 2DOF form.
* :func:`flux_reference`, :func:`magnetizing_current`: the flux ramp and the
  forcing term i_d* = (psi* + tau_r dpsi*/dt) / L_m.
* :func:`synchronous_speed`, :func:`torque_per_current`: from the motor model.
* :func:`current_references`: torque to i_q*, current limit with i_d priority.
* :func:`breakdown_current`, :func:`q_current_limit`, :func:`available_torque`:
  the limits that follow the flux (breakdown slip, current vector, torque).
* :func:`field_weakening_step`: i_d* lowered by voltage feedback above base speed.
* :func:`speed_controller_step`, :func:`current_controller_step`: the PIs
  (:func:`imekf.control.pi.pi_step`) with anti-windup.
* :func:`foc_step`: all of it for one sample: measured current, flux and speed
  in, limited alpha-beta voltage reference out.

Constant settings are one :class:`ControllerSettings` (a NamedTuple, which compiled
code takes as one argument) made by :func:`controller_settings`; the controller's memory
is a float64 array made by :func:`make_controller_state` (slots ``C_*``);
:func:`foc_step` writes its signals into an array of ``N_OUTPUTS`` slots (``O_*``).

The motor equations themselves are not written here: torque, flux and
synchronous speed come from :mod:`imekf.motor.model`, the voltage limit from
:mod:`imekf.inverter.svm`, the transforms from :mod:`imekf.frames`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from imekf.control.config import SPEED_CONTROLLERS, ControllerConfig, LimitsConfig
from imekf.control.pi import pi_step
from imekf.errors import ParameterError
from imekf.frames import inverse_park, limit_vector, park
from imekf.inverter.config import InverterConfig
from imekf.inverter.svm import hexagon_radius, limit_voltage, limit_voltage_hexagon
from imekf.motor.model import (
    electrical_derivatives,
    electromagnetic_torque,
    is_saturable,
    model_coefficients,
    saturated_coefficients,
)
from imekf.motor.parameters import INERTIA, LM, LR, LS, POLE_PAIRS
from imekf.precompiled import njit
from imekf.validation import check_number


class ControllerSettings(NamedTuple):
    """The controller's constants, made by :func:`controller_settings` (one argument of the
    compiled :func:`foc_step`; the sample period is the drive's and is passed to it).

    Attributes
    ----------
    kp_current : float
        Current PI proportional gain, V/A.
    ki_current : float
        Current PI integral gain, V/(A s).
    kp_speed : float
        Speed PI proportional gain, N m s/rad (mechanical rad).
    ki_speed : float
        Speed PI integral gain, N m/rad (mechanical rad).
    kt_speed : float
        Speed PI reference gain, N m s/rad: 0 for the IP form, alpha_s J for the 2DOF PI
        (:func:`speed_controller_gains`).
    torque_limit : float
        |T*| limit, N m.
    current_limit : float
        |i_dq*| limit, A (peak, amplitude-invariant).
    flux_reference : float
        psi_ref, Wb.
    flux_ramp_time : float
        s.
    magnetizing_time : float
        s.
    dc_link_voltage : float
        u_dc the controller uses for its voltage limit, V.
    voltage_limit : float
        Radius of the SVM linear range, V.
    delay_compensation : float
        Periods of angle advance of the output voltage.
    torque_limited : bool
        Apply ``torque_limit`` (False: only the current and breakdown limits bound T*).
    breakdown_factor : float
        Fraction of the breakdown slip the q current may reach
        (:func:`breakdown_current`); 0 switches the breakdown limit off.
    acceleration_feedforward : bool
        Feed the reference's slope forward (:func:`speed_controller_step`).
    field_weakening_gain : float
        k_fw of :func:`field_weakening_step`, A/(V s); 0 switches field weakening off.
    overmodulation : bool
        Limit the voltage to the SVM hexagon (what the DC link allows in each
        direction) instead of the linear-range circle.
    voltage_utilisation : float
        k_u: field weakening holds the wanted voltage at k_u x ``voltage_limit``.
    injection_amplitude : float
        Peak of the sinusoid added to i_d* after magnetising, A (0: none): the
        low-frequency flux ripple that makes R_r observable sensorless
        (:func:`flux_injection`).
    injection_frequency : float
        Its frequency, Hz.
    magnetizing_boost : bool
        Force the flux while magnetising (:func:`flux_forcing_current`).
    """

    kp_current: float
    ki_current: float
    kp_speed: float
    ki_speed: float
    kt_speed: float
    torque_limit: float
    current_limit: float
    flux_reference: float
    flux_ramp_time: float
    magnetizing_time: float
    dc_link_voltage: float
    voltage_limit: float
    delay_compensation: float
    torque_limited: bool
    breakdown_factor: float
    acceleration_feedforward: bool
    field_weakening_gain: float
    voltage_utilisation: float
    overmodulation: bool
    injection_amplitude: float = 0.0
    injection_frequency: float = 0.0
    magnetizing_boost: bool = False


# Slots of the controller state (make_controller_state).
C_INTEGRAL_D = 0  # d current PI integrator, V
C_INTEGRAL_Q = 1  # q current PI integrator, V
C_INTEGRAL_SPEED = 2  # speed PI integrator, N m
C_ANGLE = 3  # last usable flux angle, rad
C_FIELD_WEAKENING = 4  # reduction of i_d* by field weakening (<= 0), A
N_CONTROLLER_STATES = 5

# Slots of the per-sample outputs (foc_step).
O_U_ALPHA = 0  # voltage reference, limited, V
O_U_BETA = 1
O_I_D_REF = 2  # current references, A
O_I_Q_REF = 3
O_I_D = 4  # measured current in the controller's d-q frame, A
O_I_Q = 5
O_FLUX_REF = 6  # psi*, Wb
O_TORQUE_REF = 7  # T*, N m
O_SPEED_REF = 8  # the speed reference actually used (zero while magnetising), rad/s el.
O_SYNCHRONOUS_SPEED = 9  # omega_s, electrical rad/s
O_ANGLE = 10  # flux angle used for the Park transform, rad
N_OUTPUTS = 11

DELAY_PERIODS = 1.5
"""Periods between the sample instant t_k and the middle of the period
[t_k+1, t_k+2) over which the voltage computed at t_k is applied (one period
of computation on the DSP plus half a period of zero-order hold). The output
voltage is rotated ahead by omega_s T times this."""

FLUX_ANGLE_FLOOR = 1e-3
"""Fraction of psi_ref below which the flux angle is not trusted: the
controller keeps the last usable angle (at standstill before magnetising, the
flux and so its angle are zero or noise)."""

FIELD_WEAKENING_FLOOR = 0.2
"""Field weakening lowers i_d* to no less than this fraction of the flux demand."""

FLUX_FORCING_TIME = 0.01
"""s: the time constant in which :func:`flux_forcing_current` asks the flux to close its
gap to psi*, short against the magnetising times (0.2 to 0.4 s) so that the current
limit, not this constant, sets how fast the flux builds."""
FLUX_DIVISOR_FLOOR = 0.1
"""Fraction of psi_ref used as the smallest flux in the divisions of
T* / ((3/2) p (L_m/L_r) psi_r) and the slip (only matters while magnetising)."""


@njit(cache=True)
def current_controller_gains(params, bandwidth):
    """Gains of the d and q current PIs by internal-model design.

    With the decoupling and back-EMF terms fed forward, each axis is the plant
    1 / (sigma L_s s + R_sigma). Cancelling its pole with the PI zero and asking
    for the first-order closed loop alpha_c / (s + alpha_c) gives

        kp = alpha_c sigma L_s,   ki = alpha_c R_sigma,
        R_sigma = R_s + R_r (L_m / L_r)^2.

    sigma L_s and R_sigma are taken from :func:`imekf.motor.model.model_coefficients`
    (b = 1/(sigma L_s), xi = R_sigma / (sigma L_s)).

    Parameters
    ----------
    params : ndarray
        Packed motor parameters (:meth:`MotorParameters.pack`), the
        controller's model of the motor.
    bandwidth : float
        alpha_c, closed-loop current bandwidth, rad/s.

    Returns
    -------
    kp : float
        Proportional gain, V/A.
    ki : float
        Integral gain, V/(A s).
    """
    xi, _, b, _ = model_coefficients(params)
    transient_inductance = 1.0 / b  # sigma L_s, H
    r_sigma = xi / b  # R_s + R_r (L_m/L_r)^2, ohm
    return bandwidth * transient_inductance, bandwidth * r_sigma


@njit(cache=True)
def speed_controller_gains(params, bandwidth):
    """Gains of the speed PI, for a critically damped loop at alpha_s.

    Plant J d omega_m/dt = T_e - T_L (the torque loop taken as ideal). The
    controller is a PI with its proportional part on the measured speed only
    (two-degree-of-freedom, "IP" form, see :func:`speed_controller_step`):

        T* = ki integral(omega_m* - omega_m) dt - kp omega_m,

    so the closed loop is J s^2 + kp s + ki = J (s + alpha_s)^2 with

        kp = 2 alpha_s J,   ki = alpha_s^2 J,

    and the speed follows its reference as alpha_s^2 / (s + alpha_s)^2: no
    overshoot, 10-90 % rise 3.36 / alpha_s, within 2 % after 5.83 / alpha_s.
    A step of load T_L makes a dip of T_L / (e J alpha_s) at t = 1 / alpha_s.

    Parameters
    ----------
    params : ndarray
        Packed motor parameters (inertia J used).
    bandwidth : float
        alpha_s, rad/s.

    Returns
    -------
    kp : float
        N m s/rad (per mechanical rad/s).
    ki : float
        N m/rad (per mechanical rad).
    """
    inertia = params[INERTIA]
    return 2.0 * bandwidth * inertia, bandwidth * bandwidth * inertia


def speed_reference_gain(form: str, bandwidth: float, inertia: float) -> float:
    """k_t of the 2DOF PI T* = k_t omega* - k_p omega + integral k_i (omega* - omega), N m s/rad.

    With k_p = 2 alpha_s J and k_i = alpha_s^2 J (:func:`speed_controller_gains`) the
    closed loop with ideal torque control is

        omega_m = (k_t s + k_i) / (J s^2 + k_p s + k_i) omega_m*
                  - s / (J s^2 + k_p s + k_i) T_L,

    so k_t places the reference-tracking zero and leaves the load response alone:

    * ``"ip"``: k_t = 0, omega_m / omega_m* = alpha_s^2 / (s + alpha_s)^2 (no zero, no
      overshoot, 10-90 % rise 3.36 / alpha_s, torque peak J alpha_s Delta omega / e on
      a step);
    * ``"2dof"``: k_t = alpha_s J, the zero cancels one pole and
      omega_m / omega_m* = alpha_s / (s + alpha_s) (rise 2.20 / alpha_s, torque step
      J alpha_s Delta omega at once).

    Source: motulator's speed control docs ("Speed Control", 2DOF PI controller, gain
    selection k_t = alpha_s J, k_p = (alpha_s + alpha_i) J, k_i = alpha_s alpha_i J,
    here with alpha_i = alpha_s, its default; after Harnefors et al.); ``k_t = k_p``
    would be the standard 1DOF PI.
    """
    if form == "ip":
        return 0.0
    if form == "2dof":
        return bandwidth * inertia
    raise ParameterError(f"speed_controller must be one of {', '.join(SPEED_CONTROLLERS)}, "
                         f"got {form!r}")


@njit(cache=True)
def flux_reference(t, flux_ref, ramp_time):
    """The rotor-flux reference ramp psi*(t) and its slope.

    Parameters
    ----------
    t : float
        Time since the start, s.
    flux_ref : float
        Final flux psi_ref, Wb.
    ramp_time : float
        Duration of the ramp from 0 to psi_ref, s; zero means a step at t = 0.

    Returns
    -------
    psi : float
        psi*(t), Wb.
    dpsi : float
        d psi*/dt, Wb/s.
    """
    if ramp_time <= 0.0 or t >= ramp_time:
        return flux_ref, 0.0
    if t < 0.0:
        return 0.0, 0.0
    slope = flux_ref / ramp_time
    return slope * t, slope


@njit(cache=True)
def flux_forcing_current(psi_star, psi, params):
    """d-axis current that makes the rotor flux close its gap to psi* with the time
    constant :data:`FLUX_FORCING_TIME`: :func:`magnetizing_current` at the flux feedback
    psi with d psi/dt = (psi* - psi) / FLUX_FORCING_TIME, A (limited by the caller).

    From zero flux it asks tau_r / FLUX_FORCING_TIME x psi*/L_m (143 x on the paper's
    motor, tau_r 1.43 s): the current limit binds, and the flux rises as fast as that
    current builds it, L_m i_max (1 - exp(-t / tau_r)).
    """
    return magnetizing_current(psi, (psi_star - psi) / FLUX_FORCING_TIME, params)


@njit(cache=True)
def magnetizing_current(psi, dpsi, params):
    """d-axis current reference that makes the rotor flux follow psi*(t).

    Inverse of the rotor-flux equation in rotor-flux coordinates,
    tau_r d psi_r/dt + psi_r = L_m i_d, so i_d* = (psi* + tau_r dpsi*/dt) / L_m
    (the forcing term tau_r dpsi*/dt builds the flux along the ramp instead of
    with the time constant tau_r: 1.43 s on the paper's motor). On a motor with a
    saturation curve, L_m = L_r = L_M(psi*) of the curve
    (:func:`imekf.motor.model.saturated_coefficients`): i_d* = psi* / L_M(psi*) +
    dpsi*/dt / R_r, the exact inverse of the saturated rotor equation.

    Parameters
    ----------
    psi : float
        psi*, Wb.
    dpsi : float
        d psi*/dt, Wb/s.
    params : ndarray
        Packed motor parameters.

    Returns
    -------
    float
        i_d*, A.
    """
    if is_saturable(params):
        _, _, _, inv_tau_r, lm = saturated_coefficients(psi, params)
        return (psi + dpsi / inv_tau_r) / lm
    _, _, _, inv_tau_r = model_coefficients(params)
    return (psi + dpsi / inv_tau_r) / params[LM]


@njit(cache=True)
def flux_injection(t, start, amplitude, frequency):
    """The ripple added to the d-current reference: A sin(2 pi f (t - start)) from
    ``start`` on, A (zero before it and for A = 0).

    A low-frequency ripple on the flux (d-current) reference makes the rotor time
    constant show in the stator quantities: the rotor flux follows i_d through
    tau_r d psi_r/dt + psi_r = L_m i_d, a dynamic that involves R_r but not the speed,
    so R_r and the speed become separately observable (an AC component superimposed on
    the flux current as in Sugimoto and Tamai, "Secondary resistance identification of
    an induction-motor applied model reference adaptive system and its
    characteristics", IEEE Trans. Ind. Appl. 23(2), 1987; reviewed with the other
    injection methods by Toliyat, Levi and Raina, "A review of RFO induction motor
    parameter estimation techniques", IEEE Trans. Energy Convers. 18(2), 2003).

    Parameters
    ----------
    t : float
        Time, s.
    start : float
        When the ripple starts (the end of magnetising), s.
    amplitude : float
        Peak, A.
    frequency : float
        Hz.

    Returns
    -------
    float
        The ripple, A.
    """
    if amplitude <= 0.0 or t < start:
        return 0.0
    return amplitude * math.sin(2.0 * math.pi * frequency * (t - start))


@njit(cache=True)
def torque_per_current(psi_r, params):
    """dT_e/di_q at rotor flux psi_r: (3/2) p (L_m/L_r) psi_r, N m/A.

    Evaluated by :func:`imekf.motor.model.electromagnetic_torque` in rotor-flux
    coordinates (psi = (psi_r, 0), i = (0, 1 A)); the cross product is frame
    invariant.
    """
    return electromagnetic_torque(0.0, 1.0, psi_r, 0.0, params)


@njit(cache=True)
def synchronous_speed(i_d, i_q, psi_r, omega_r, params):
    """Speed of the rotor flux, omega_s = omega_r + R_r L_m i_q / (L_r psi_r).

    Taken from the rotor-flux equation of :func:`imekf.motor.model.electrical_derivatives`
    evaluated in rotor-flux coordinates: with psi = (psi_r, 0) the flux
    angle moves at (d psi_rb/dt) / psi_r.

    Parameters
    ----------
    i_d, i_q : float
        Stator current in rotor-flux coordinates, A.
    psi_r : float
        Rotor flux magnitude, Wb (positive).
    omega_r : float
        Rotor speed, electrical rad/s.
    params : ndarray
        Packed motor parameters.

    Returns
    -------
    float
        omega_s, electrical rad/s.
    """
    _, _, _, d_psi_rb = electrical_derivatives(i_d, i_q, psi_r, 0.0, omega_r, 0.0, 0.0, params)
    return d_psi_rb / psi_r


@njit(cache=True)
def current_references(i_d_demand, torque_demand, psi_r, params, current_limit,
                       i_q_limit=math.inf):
    """d-q current references with the current limit, i_d having priority.

    i_d* is the flux demand limited to the current limit (:func:`limit_vector`);
    the torque limit seen by the speed loop is the smaller of the set limit
    and what the remaining q current can give at this flux; then
    i_q* = T* / ((3/2) p (L_m/L_r) psi_r) is limited to the remaining
    sqrt(i_max^2 - i_d*^2).

    Parameters
    ----------
    i_d_demand : float
        d current wanted for the flux, A.
    torque_demand : float
        T*, N m (the speed PI limits it to :func:`available_torque`).
    psi_r : float
        Rotor flux used for the torque constant, Wb (positive).
    params : ndarray
        Packed motor parameters.
    current_limit : float
        i_max, largest |i_dq*|, A.
    i_q_limit : float
        Any further |i_q*| limit, A (the breakdown limit, :func:`breakdown_current`).

    Returns
    -------
    i_d : float
        i_d*, A.
    i_q : float
        i_q*, A.
    """
    i_d, _ = limit_vector(i_d_demand, 0.0, current_limit)
    i_q_max = min(math.sqrt(max(current_limit * current_limit - i_d * i_d, 0.0)), i_q_limit)
    i_q = torque_demand / torque_per_current(psi_r, params)
    i_q = min(max(i_q, -i_q_max), i_q_max)
    return limit_vector(i_d, i_q, current_limit)


@njit(cache=True)
def breakdown_current(psi_r, i_d, params, factor):
    """Largest q current the present fluxes can turn into torque: the breakdown limit.

    In inverse-Gamma terms (psi_R = (L_m/L_r) psi_r, L_sigma = sigma L_s,
    L_M = L_m^2 / L_r) the stator flux in rotor-flux coordinates is
    psi_s = (psi_R + L_sigma i_d, L_sigma i_q). At a given stator flux the torque peaks
    at the breakdown (pull-out) point, where psi_s leads psi_R by 45 degrees
    (L_sigma i_q = psi_R + L_sigma i_d); beyond it more slip gives less torque and the
    flux collapses. Holding i_q to ``factor`` x that point is

        |i_q| <= factor (psi_R / L_sigma + i_d),

    the q-axis limit "based on the maximum stator current and the breakdown slip" of
    motulator's current-vector control (``CurrentReferenceGenerator`` in
    Aalto-Electric-Drives/motulator, ``i_sq_max = psi_R / L_sgm + i_sd_ref``). It scales
    with the fluxes *as they are now*: while the motor magnetises the rotor flux is
    small but the stator flux's d part already carries the magnetising current. In
    steady state (i_d = psi_r / L_m) it is factor psi_r / (sigma L_m), the slip
    ``factor`` x omega_b with omega_b = R_r / (sigma L_r) (the equivalent circuit with
    R_s neglected); omega_b is checked against the pull-out slip of
    :func:`imekf.motor.steady_state.breakdown_point` in ``tests/control/test_limits.py``.

    Parameters
    ----------
    psi_r : float
        Rotor flux magnitude (estimate), Wb.
    i_d : float
        d current (the reference), A; a negative sum gives zero.
    params : ndarray
        Packed motor parameters.
    factor : float
        Fraction of the breakdown point (> 0); 0 or less returns infinity (no limit).

    Returns
    -------
    float
        The largest |i_q*|, A.
    """
    if factor <= 0.0:
        return math.inf
    l_m = params[LM]
    l_r = params[LR]
    sigma = 1.0 - l_m * l_m / (params[LS] * l_r)
    return factor * max(l_m / l_r * abs(psi_r) / (sigma * params[LS]) + i_d, 0.0)


@njit(cache=True)
def q_current_limit(i_d, psi_r, params, current_limit, breakdown_factor):
    """|i_q*| limit: the smaller of the current-vector room sqrt(i_max^2 - i_d^2) (i_d
    has priority) and :func:`breakdown_current` at the present flux, A."""
    i_q_max = math.sqrt(max(current_limit * current_limit - i_d * i_d, 0.0))
    return min(i_q_max, breakdown_current(psi_r, i_d, params, breakdown_factor))


@njit(cache=True)
def available_torque(i_d, psi_r, params, current_limit, torque_limit, torque_limited=True,
                     breakdown_factor=0.0, psi_breakdown=-1.0):
    """Torque the speed PI may ask for, N m.

    min(T_max, (3/2) p (L_m/L_r) psi_r i_q,max) with i_q,max of
    :func:`q_current_limit` (the current left by the d current and the breakdown
    limit at the flux ``psi_breakdown``, default ``psi_r``), so the speed PI's
    anti-windup sees every limit; T_max only when ``torque_limited``.
    """
    psi_b = psi_r if psi_breakdown < 0.0 else psi_breakdown
    i_q_max = q_current_limit(i_d, psi_b, params, current_limit, breakdown_factor)
    torque = torque_per_current(psi_r, params) * i_q_max
    if torque_limited:
        return min(torque_limit, torque)
    return torque


@njit(cache=True)
def speed_controller_step(speed_ref, speed_ref_slope, speed, integral, kp, ki, sample_period,
                          torque_limit, inertia, kt=0.0):
    """Speed PI in 2DOF form, with acceleration feed-forward and anti-windup.

    T* = clip(I + kt omega_m* - kp omega_m + J a*, -T_max, T_max),
    I += ki T (omega_m* - omega_m + ((kp - kt) / ki) a*)   (a* = d omega_m*/dt),

    kt = 0 is the IP form (proportional part on the measurement only), kt = alpha_s J
    the 2DOF PI (:func:`speed_reference_gain`).

    The anti-windup depends on the form. The IP form (kt = 0) integrates conditionally:
    the increment is skipped when it would drive T* further into the limit. The 2DOF
    PI (kt > 0) integrates the realised torque, as motulator's ``PIController`` does:
    with the held part H = I - (kp - kt) omega_m + J a*,

    T* = clip(kt (omega_m* - omega_m) + H, -T_max, T_max),
    I += T ((ki / kt) (T* - H) + (kp - kt) a*),

    the same increment as above while T* is inside its limits; at a limit H follows
    T* with the rate ki / kt, so after a torque-limited acceleration T* leaves the
    limit only as the speed arrives (no frozen integrator to catch up). On
    a step of the reference (a* = 0 at the sample instants) the loop answers
    as (kt s + ki) / (J s^2 + kp s + ki) (:func:`speed_controller_gains`); the two
    feed-forward terms make (J s^2 + kp s + ki) omega_m = (J s^2 + kp s + ki)
    omega_m*, so a ramp is followed without the lag (kp - kt) a* / ki (2 a* / alpha_s
    for the IP form) that the controller alone would leave. A zero slope switches
    the feed-forward off.

    The IP form is written with :func:`imekf.control.pi.pi_step` as the integrator: called
    with zero proportional gain and the output limits -T_max + kp omega_m - J a*
    and T_max + kp omega_m - J a*, its output plus J a* - kp omega_m is T*,
    and its clamping anti-windup and integrator clip see the true T*.

    Parameters
    ----------
    speed_ref : float
        omega_m*, mechanical speed reference, rad/s.
    speed_ref_slope : float
        a* = d omega_m*/dt, rad/s^2 (zero for no feed-forward).
    speed : float
        omega_m, mechanical speed feedback, rad/s.
    integral : float
        Integrator state I, N m.
    kp, ki : float
        Gains (:func:`speed_controller_gains`).
    sample_period : float
        T, s.
    torque_limit : float
        |T*| limit, N m.
    inertia : float
        J of the controller's model, kg m^2.
    kt : float
        Reference gain, N m s/rad (0: the IP form).

    Returns
    -------
    torque : float
        T*, N m.
    integral : float
        New integrator state, N m.
    """
    if kt > 0.0:
        held = integral - (kp - kt) * speed + inertia * speed_ref_slope
        torque = min(max(kt * (speed_ref - speed) + held, -torque_limit), torque_limit)
        integral += sample_period * (ki / kt * (torque - held) + (kp - kt) * speed_ref_slope)
        return torque, integral
    offset = inertia * speed_ref_slope + kt * speed_ref - kp * speed
    error = speed_ref - speed + (kp - kt) / ki * speed_ref_slope
    output, integral = pi_step(error, integral, 0.0, ki, sample_period,
                               -torque_limit - offset, torque_limit - offset)
    return output + offset, integral


@njit(cache=True)
def field_weakening_step(reduction, wanted_voltage, voltage_limit, utilisation, gain,
                         i_d_demand, sample_period):
    """Field weakening by voltage feedback: the i_d* reduction integrates the voltage excess.

        d(Delta i_d)/dt = k_fw (k_u u_max - |u_wanted|),
        Delta i_d in [-(1 - floor) i_d,demand, 0],   i_d* = i_d,demand + Delta i_d,

    with |u_wanted| the magnitude the current PIs ask for before the SVM limit. Below
    base speed the voltage is inside k_u u_max and the reduction stays at zero; above
    it the d current (and with tau_r the flux) falls until the voltage fits, which
    also gives the q current more of the current limit. The breakdown limit
    (:func:`breakdown_current`) follows the weakened flux estimate. Source: the
    field weakening of motulator's current-vector control (``CurrentReferenceGenerator.
    update``: ``i_sd += T k_fw (u_s_max - |u_s_ref|)``, after Hinkkanen and Luomi,
    IEEE Trans. Ind. Appl., 2006), its default gain k_fw = 2 R_R / (omega_nom L_sigma^2).

    Parameters
    ----------
    reduction : float
        Delta i_d, A (<= 0).
    wanted_voltage : float
        |u_wanted|, V.
    voltage_limit : float
        u_max, V.
    utilisation : float
        k_u.
    gain : float
        k_fw, A/(V s).
    i_d_demand : float
        The flux's d current, A.
    sample_period : float
        T, s.

    Returns
    -------
    float
        The new Delta i_d, A.
    """
    reduction += sample_period * gain * (utilisation * voltage_limit - wanted_voltage)
    lowest = -(1.0 - FIELD_WEAKENING_FLOOR) * max(i_d_demand, 0.0)
    return min(max(reduction, lowest), 0.0)


@njit(cache=True)
def current_controller_step(i_d_ref, i_q_ref, i_d, i_q, feed_d, feed_q, integral_d,
                            integral_q, kp, ki, sample_period, dc_link_voltage, voltage_limit,
                            overmodulation_radius=0.0):
    """d and q current PIs plus feed-forward, limited to the SVM circle.

    u_x = ff_x + kp e_x + I_x on each axis. The vector is limited to the
    linear range of SVM keeping its angle (:func:`imekf.inverter.svm.limit_voltage`;
    the circle is the same in any rotating frame). Each PI is then given the
    headroom the limited vector leaves it, |u_x| <= sqrt(u_max^2 - u'_y^2) with
    u'_y the other axis' limited voltage, as its output limits: unlimited, the
    vector is strictly inside and nothing changes; limited, the PI outputs are
    exactly the limited vector and their clamping anti-windup
    (:func:`imekf.control.pi.pi_step`) stops integrating outward.

    Parameters
    ----------
    i_d_ref, i_q_ref : float
        Current references, A.
    i_d, i_q : float
        Measured current in the same frame, A.
    feed_d, feed_q : float
        Feed-forward (decoupling and back-EMF) voltages, V.
    integral_d, integral_q : float
        Integrator states, V.
    kp, ki : float
        Gains (:func:`current_controller_gains`).
    sample_period : float
        T, s.
    dc_link_voltage : float
        u_dc, V.
    voltage_limit : float
        u_max, radius of the SVM linear range for u_dc, V.
    overmodulation_radius : float
        With overmodulation, the hexagon's radius in the direction of the wanted
        voltage (:func:`imekf.inverter.svm.hexagon_radius`), V, used instead of the
        linear range; 0 (default): the linear range.

    Returns
    -------
    u_d, u_q : float
        Limited voltage reference, V.
    integral_d, integral_q : float
        New integrator states, V.
    """
    e_d = i_d_ref - i_d
    e_q = i_q_ref - i_q
    wanted_d = feed_d + kp * e_d + integral_d
    wanted_q = feed_q + kp * e_q + integral_q
    if overmodulation_radius > 0.0:
        voltage_limit = overmodulation_radius
        limited_d, limited_q = limit_vector(wanted_d, wanted_q, voltage_limit)
    else:
        limited_d, limited_q = limit_voltage(wanted_d, wanted_q, dc_link_voltage)
    square = voltage_limit * voltage_limit
    room_d = math.sqrt(max(square - limited_q * limited_q, 0.0))
    room_q = math.sqrt(max(square - limited_d * limited_d, 0.0))
    out_d, integral_d = pi_step(e_d, integral_d, kp, ki, sample_period,
                                -room_d - feed_d, room_d - feed_d)
    out_q, integral_q = pi_step(e_q, integral_q, kp, ki, sample_period,
                                -room_q - feed_q, room_q - feed_q)
    if overmodulation_radius > 0.0:
        u_d, u_q = limit_vector(feed_d + out_d, feed_q + out_q, voltage_limit)
    else:
        u_d, u_q = limit_voltage(feed_d + out_d, feed_q + out_q, dc_link_voltage)
    return u_d, u_q, integral_d, integral_q


def controller_settings(
    params: np.ndarray,
    sample_period: float,
    inverter: InverterConfig,
    controller: ControllerConfig,
    limits: LimitsConfig,
    delay_compensation: float = DELAY_PERIODS,
) -> ControllerSettings:
    """The controller's constant settings (:class:`ControllerSettings`) from its
    configurations, each field read from the one that holds it.

    Parameters
    ----------
    params : ndarray
        Packed motor parameters of the controller's model of the motor.
    sample_period : float
        T, s (the compiled step takes it as an argument).
    inverter : InverterConfig
        ``dc_link_voltage`` (given, not None) and ``overmodulation``.
    controller : ControllerConfig
        The loops, with ``flux_reference`` given (and ``field_weakening_gain`` when
        ``field_weakening``): a resolved configuration
        (:meth:`imekf.simulation.drive.DriveConfig.resolve`).
    limits : LimitsConfig
        With ``torque_limit`` and ``current_limit`` given.
    delay_compensation : float
        Angle advance of the output voltage in sample periods (default
        :data:`DELAY_PERIODS`; 0 switches it off).
    """
    check_number("controller", "sample_period", sample_period)
    check_number("controller", "delay_compensation", delay_compensation, allow_zero=True)
    for owner, config, names in (
            ("drive.inverter", inverter, ("dc_link_voltage",)),
            ("drive.controller", controller, ("flux_reference",)
             + (("speed_bandwidth",) if controller.speed_kp is None else ())
             + (("field_weakening_gain",) if controller.field_weakening else ())),
            ("drive.limits", limits, ("torque_limit", "current_limit"))):
        for name in names:
            if getattr(config, name) is None:
                raise ParameterError(f"{owner}.{name} is not resolved; call "
                                     "DriveConfig.resolve(motor) first")
    if controller.flux_injection_amplitude > 0.0 \
            and not controller.flux_injection_frequency < 0.5 / sample_period:
        raise ParameterError(
            f"drive.controller.flux_injection_frequency must be below half the sample rate "
            f"({0.5 / sample_period:g} Hz) when flux_injection_amplitude is set, got "
            f"{controller.flux_injection_frequency!r}")
    params = np.ascontiguousarray(params, dtype=np.float64)
    kp_c, ki_c = current_controller_gains(params, float(controller.current_bandwidth))
    if controller.speed_kp is not None:  # the gains given: k_t = k_p / 2 = alpha_s J
        kp_s, ki_s = float(controller.speed_kp), float(controller.speed_ki)
        kt_s = speed_reference_gain(controller.speed_controller, 0.5 * kp_s, 1.0)
    else:
        bandwidth = float(controller.speed_bandwidth)
        kp_s, ki_s = speed_controller_gains(params, bandwidth)
        kt_s = speed_reference_gain(controller.speed_controller, bandwidth,
                                    float(params[INERTIA]))
    dc_link_voltage = float(inverter.dc_link_voltage)
    return ControllerSettings(
        kp_current=kp_c,
        ki_current=ki_c,
        kp_speed=kp_s,
        ki_speed=ki_s,
        kt_speed=kt_s,
        torque_limit=float(limits.torque_limit),
        current_limit=float(limits.current_limit),
        flux_reference=float(controller.flux_reference),
        flux_ramp_time=float(controller.flux_ramp_time),
        magnetizing_time=float(controller.magnetizing_time),
        dc_link_voltage=dc_link_voltage,
        # the radius of SVM's linear range, as svm.limit_voltage defines it
        voltage_limit=float(limit_voltage(2.0 * dc_link_voltage, 0.0, dc_link_voltage)[0]),
        delay_compensation=float(delay_compensation),
        torque_limited=bool(limits.torque_limited),
        breakdown_factor=float(limits.breakdown_factor),
        acceleration_feedforward=bool(controller.acceleration_feedforward),
        field_weakening_gain=(float(controller.field_weakening_gain)
                              if controller.field_weakening else 0.0),
        voltage_utilisation=float(controller.voltage_utilisation),
        overmodulation=bool(inverter.overmodulation),
        injection_amplitude=float(controller.flux_injection_amplitude),
        injection_frequency=float(controller.flux_injection_frequency),
        magnetizing_boost=bool(controller.magnetizing_boost),
    )


def make_controller_state(settings: ControllerSettings | None = None,
                          mechanical_speed: float = 0.0) -> np.ndarray:
    """Controller memory (slots ``C_*``) for a bumpless start.

    The current integrators start empty (the feed-forward carries the
    steady-state voltage) and the angle at 0. The speed integrator holds
    I = (kp - kt) omega_m in steady state (:func:`speed_controller_step`), so it
    starts at (kp - kt) omega_m(0): the first torque reference is zero at any initial speed
    instead of a full brake on a motor that is already turning.

    Parameters
    ----------
    settings : ControllerSettings, optional
        :func:`controller_settings` (needed when ``mechanical_speed`` is not zero).
    mechanical_speed : float
        Speed feedback at the start, mechanical rad/s.
    """
    state = np.zeros(N_CONTROLLER_STATES)
    if mechanical_speed != 0.0:
        if settings is None:
            raise ParameterError("make_controller_state needs the settings for a non-zero speed")
        state[C_INTEGRAL_SPEED] = (settings.kp_speed - settings.kt_speed) * mechanical_speed
    return state


@njit(cache=True)
def foc_step(t, sample_period, speed_ref, speed_ref_slope, i_alpha, i_beta, psi_alpha,
             psi_beta, omega_r, params, settings, state, out):
    """One sample of the speed-controlled rotor-flux-oriented drive.

    1. Flux: psi*(t) ramp and i_d* = (psi* + tau_r dpsi*/dt) / L_m.
    2. Speed: while t < magnetizing time, no torque (the speed integrator held
       for a bumpless start) and the frame fixed on the alpha axis (DC
       magnetisation); then the speed PI (:func:`speed_controller_step`) on mechanical speed with
       acceleration feed-forward, its torque limit reduced to what the
       current limit and the breakdown limit at the present flux leave
       (:func:`available_torque`).
    3. i_q* = T* / ((3/2) p (L_m/L_r) psi_r), current limit with i_d priority and
       the breakdown limit of the flux feedback (:func:`breakdown_current`).
    4. Current PIs in the frame of the flux angle theta with the feed-forward
       u_d,ff = -omega_s sigma L_s i_q* - (L_m R_r / L_r^2) psi_r and
       u_q,ff = omega_s sigma L_s i_d* + omega_r (L_m/L_r) psi_r, limited to the
       SVM circle with anti-windup (:func:`current_controller_step`). The
       cross terms use the references, not the noisy measurements (they agree
       in steady state). The flux term of u_d,ff completes the decoupling of
       the voltage equations in the module docstring, so each axis is exactly
       the plant 1 / (sigma L_s s + R_sigma) the gains were designed for; an
       uncompensated voltage would be rejected only with that plant's slow
       pole R_sigma / (sigma L_s) (4 rad/s on the paper's motor).
    5. Back to alpha-beta at theta + 1.5 omega_s T (the voltage computed at
       t_k acts over [t_k+1, t_k+2); see :data:`DELAY_PERIODS`).

    Parameters
    ----------
    t : float
        Time, s.
    sample_period : float
        T, s: the period of the PIs' integrators and of the output delay.
    speed_ref : float
        Speed reference, electrical rad/s.
    speed_ref_slope : float
        Its time derivative, electrical rad/s^2 (acceleration feed-forward;
        zero for none).
    i_alpha, i_beta : float
        Measured stator current, A.
    psi_alpha, psi_beta : float
        Rotor flux (estimated or true), Wb; its angle orients the frame.
    omega_r : float
        Rotor speed (estimated or true), electrical rad/s.
    params : ndarray
        Packed motor parameters (the controller's model of the motor).
    settings : ControllerSettings
        :func:`controller_settings`.
    state : ndarray
        :func:`make_controller_state`; updated in place.
    out : ndarray, shape (N_OUTPUTS,)
        Output signals (slots ``O_*``), written in place.
    """
    T = sample_period
    psi_set = settings.flux_reference
    i_max = settings.current_limit
    pole_pairs = params[POLE_PAIRS]

    # flux feedback: angle (kept while the flux is too small to give one) and magnitude
    psi_mag = math.hypot(psi_alpha, psi_beta)
    magnetizing = t < settings.magnetizing_time
    if magnetizing:
        # DC magnetisation along the alpha axis, as drives do before a start: the
        # rotor flux builds along the current, so the frame is known without any
        # estimate (which cannot give an angle before there is flux)
        theta = 0.0
        state[C_ANGLE] = theta
    elif psi_mag > FLUX_ANGLE_FLOOR * psi_set:
        theta = math.atan2(psi_beta, psi_alpha)
        state[C_ANGLE] = theta
    else:
        theta = state[C_ANGLE]
    psi_used = max(psi_mag, FLUX_DIVISOR_FLOOR * psi_set)

    # 1. flux reference and magnetizing current
    psi_star, dpsi_star = flux_reference(t, psi_set, settings.flux_ramp_time)
    i_d_flux = magnetizing_current(psi_star, dpsi_star, params)
    if magnetizing and settings.magnetizing_boost:
        i_d_flux = max(i_d_flux, flux_forcing_current(psi_star, psi_mag, params))
    if magnetizing or settings.field_weakening_gain <= 0.0:
        state[C_FIELD_WEAKENING] = 0.0
    i_d_demand = i_d_flux + state[C_FIELD_WEAKENING]
    if not magnetizing:
        i_d_demand += flux_injection(t, settings.magnetizing_time,
                                     settings.injection_amplitude,
                                     settings.injection_frequency)
    i_d_limited, _ = limit_vector(i_d_demand, 0.0, i_max)

    # 2. speed loop (mechanical rad/s). While magnetising it gives no torque: the
    # speed is not observable while the flux is building, and a speed loop acting
    # on that estimate would only inject noise as torque. Its integrator waits at
    # kp omega_m so that the torque starts from zero when it is released.
    if magnetizing:
        speed_ref = 0.0
        torque_star = 0.0
        state[C_INTEGRAL_SPEED] = (settings.kp_speed - settings.kt_speed) * omega_r / pole_pairs
    else:
        torque_max = available_torque(i_d_limited, psi_used, params, i_max,
                                      settings.torque_limit, settings.torque_limited,
                                      settings.breakdown_factor, psi_mag)
        slope = speed_ref_slope if settings.acceleration_feedforward else 0.0
        torque_star, state[C_INTEGRAL_SPEED] = speed_controller_step(
            speed_ref / pole_pairs, slope / pole_pairs, omega_r / pole_pairs,
            state[C_INTEGRAL_SPEED], settings.kp_speed, settings.ki_speed, T,
            torque_max, params[INERTIA], settings.kt_speed)

    # 3. current references
    i_q_breakdown = breakdown_current(psi_mag, i_d_limited, params, settings.breakdown_factor)
    i_d_star, i_q_star = current_references(i_d_demand, torque_star, psi_used, params, i_max,
                                            i_q_breakdown)

    # 4. current loop in the flux frame
    i_d, i_q = park(i_alpha, i_beta, theta)
    omega_s = synchronous_speed(i_d_star, i_q_star, psi_used, omega_r, params)
    _, _, b, inv_tau_r = model_coefficients(params)
    transient_inductance = 1.0 / b  # sigma L_s
    flux_coupling = params[LM] / params[LR] * psi_mag  # (L_m/L_r) psi_r, Wb
    feed_d = -omega_s * transient_inductance * i_q_star - inv_tau_r * flux_coupling
    feed_q = omega_s * transient_inductance * i_d_star + omega_r * flux_coupling
    advance = settings.delay_compensation * omega_s * T
    wanted_d = feed_d + settings.kp_current * (i_d_star - i_d) + state[C_INTEGRAL_D]
    wanted_q = feed_q + settings.kp_current * (i_q_star - i_q) + state[C_INTEGRAL_Q]
    radius = 0.0  # linear range
    u_limit = settings.voltage_limit
    if settings.overmodulation:
        # the hexagon in the direction the wanted voltage will have in alpha-beta
        radius = hexagon_radius(theta + advance + math.atan2(wanted_q, wanted_d),
                                settings.dc_link_voltage)
        u_limit = radius
    if settings.field_weakening_gain > 0.0 and not magnetizing:
        state[C_FIELD_WEAKENING] = field_weakening_step(
            state[C_FIELD_WEAKENING], math.hypot(wanted_d, wanted_q), u_limit,
            settings.voltage_utilisation, settings.field_weakening_gain, i_d_flux, T)
    u_d, u_q, state[C_INTEGRAL_D], state[C_INTEGRAL_Q] = current_controller_step(
        i_d_star, i_q_star, i_d, i_q, feed_d, feed_q, state[C_INTEGRAL_D],
        state[C_INTEGRAL_Q], settings.kp_current, settings.ki_current, T,
        settings.dc_link_voltage, settings.voltage_limit, radius)

    # 5. to the stationary frame, with the angle advanced over the output delay
    u_alpha, u_beta = inverse_park(u_d, u_q, theta + advance)
    if settings.overmodulation:
        u_alpha, u_beta = limit_voltage_hexagon(u_alpha, u_beta, settings.dc_link_voltage)
    else:
        u_alpha, u_beta = limit_voltage(u_alpha, u_beta, settings.dc_link_voltage)

    out[O_U_ALPHA] = u_alpha
    out[O_U_BETA] = u_beta
    out[O_I_D_REF] = i_d_star
    out[O_I_Q_REF] = i_q_star
    out[O_I_D] = i_d
    out[O_I_Q] = i_q
    out[O_FLUX_REF] = psi_star
    out[O_TORQUE_REF] = torque_star
    out[O_SPEED_REF] = speed_ref
    out[O_SYNCHRONOUS_SPEED] = omega_s
    out[O_ANGLE] = theta
