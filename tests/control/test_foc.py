"""Tests of the rotor-flux-oriented control pieces (imekf.control.foc)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imekf.control import foc
from imekf.control.config import ControllerConfig, LimitsConfig
from imekf.errors import ParameterError
from imekf.inverter.config import InverterConfig

SAMPLE_PERIOD = 100e-6  # s


@pytest.fixture(scope="module")
def motor(loaded_motor):
    return loaded_motor


def test_current_gains_are_internal_model_design(paper_motor):
    alpha = 2 * math.pi * 200.0
    kp, ki = foc.current_controller_gains(paper_motor.pack(), alpha)
    r_sigma = paper_motor.stator_resistance + paper_motor.rotor_resistance * (
        paper_motor.magnetizing_inductance / paper_motor.rotor_inductance) ** 2
    assert kp == pytest.approx(alpha * paper_motor.transient_inductance, rel=1e-12)
    assert ki == pytest.approx(alpha * r_sigma, rel=1e-12)
    assert kp == pytest.approx(278.6, abs=0.1)  # V/A, the figure quoted in drive.py


def test_speed_gains_place_a_double_pole(motor):
    alpha = 2 * math.pi * 5.0
    kp, ki = foc.speed_controller_gains(motor.pack(), alpha)
    roots = np.roots([motor.inertia, kp, ki])  # J s^2 + kp s + ki
    assert np.allclose(roots, -alpha, rtol=1e-6)


def test_flux_reference_ramp():
    assert foc.flux_reference(0.0, 0.9, 0.3) == (0.0, 3.0)
    psi, dpsi = foc.flux_reference(0.15, 0.9, 0.3)
    assert psi == pytest.approx(0.45) and dpsi == pytest.approx(3.0)
    assert foc.flux_reference(0.3, 0.9, 0.3) == (0.9, 0.0)
    assert foc.flux_reference(0.0, 0.9, 0.0) == (0.9, 0.0)  # no ramp: a step


def test_forcing_term_makes_the_flux_follow_the_ramp(paper_motor):
    """tau_r dpsi/dt + psi = Lm i_d with i_d* gives psi = psi* along the ramp."""
    params = paper_motor.pack()
    tau_r = paper_motor.rotor_time_constant
    dt, psi = 1e-4, 0.0
    for k in range(3000):
        ref, slope = foc.flux_reference(k * dt, 0.8, 0.3)
        i_d = foc.magnetizing_current(ref, slope, params)
        # exact step of the first-order flux equation with i_d held over dt
        psi = paper_motor.magnetizing_inductance * i_d + (
            psi - paper_motor.magnetizing_inductance * i_d) * math.exp(-dt / tau_r)
        if k * dt < 0.3:
            assert abs(psi - (ref + slope * dt)) < 1e-3
    assert psi == pytest.approx(0.8, rel=1e-3)
    # without the forcing term tau_r = 1.43 s: after 0.3 s only 19 % of the flux
    assert 1 - math.exp(-0.3 / tau_r) < 0.2


def test_torque_constant_and_slip_match_the_field_formulas(motor):
    params = motor.pack()
    lm, lr, p = motor.magnetizing_inductance, motor.rotor_inductance, motor.pole_pairs
    assert foc.torque_per_current(0.9, params) == pytest.approx(1.5 * p * lm / lr * 0.9)
    slip = motor.rotor_resistance * lm * 5.0 / (lr * 0.9)
    assert foc.synchronous_speed(4.0, 5.0, 0.9, 300.0, params) == pytest.approx(300.0 + slip)


def test_current_references_give_d_priority(motor):
    params = motor.pack()
    # flux demand above the limit: i_d takes it all, no torque current left
    i_d, i_q = foc.current_references(12.0, 20.0, 0.9, params, 10.0)
    assert (i_d, i_q) == (pytest.approx(10.0), pytest.approx(0.0))
    # large torque demand: i_q limited to the circle left by i_d
    i_d, i_q = foc.current_references(4.0, 100.0, 0.9, params, 10.0)
    assert i_d == pytest.approx(4.0)
    assert i_q == pytest.approx(math.sqrt(100 - 16))
    # within the limits: i_q = T / ((3/2) p (Lm/Lr) psi)
    i_d, i_q = foc.current_references(4.0, 5.4, 0.9, params, 10.0)
    assert i_q == pytest.approx(5.4 / (3.0 * 0.9))
    assert foc.available_torque(4.0, 0.9, params, 10.0, 29.2) == pytest.approx(
        min(29.2, 2.7 * math.sqrt(84)))


def test_speed_step_gives_no_proportional_kick_and_ramp_feed_forward(motor):
    params = motor.pack()
    kp, ki = foc.speed_controller_gains(params, 30.0)
    # a reference step: the output starts from the integrator alone
    torque, integral = foc.speed_controller_step(100.0, 0.0, 0.0, 0.0, kp, ki, 1e-4, 30.0,
                                                 motor.inertia)
    assert torque == 0.0 and integral == pytest.approx(ki * 1e-4 * 100.0)
    # on a ramp with the speed on it: the feed-forward J a* appears at once
    torque, _ = foc.speed_controller_step(100.0, 50.0, 100.0, kp * 100.0, kp, ki, 1e-4, 30.0,
                                          motor.inertia)
    assert torque == pytest.approx(motor.inertia * 50.0)


def test_speed_loop_follows_a_ramp_without_lag(motor):
    """Ideal torque on J: with the feed-forward the speed sits on the ramp."""
    params = motor.pack()
    kp, ki = foc.speed_controller_gains(params, 30.0)
    dt, w, integral = 1e-4, 0.0, 0.0
    for k in range(5000):
        ref, slope = 20.0 * k * dt, 20.0
        torque, integral = foc.speed_controller_step(ref, slope, w, integral, kp, ki, dt, 30.0,
                                                     motor.inertia)
        w += dt * torque / motor.inertia
    assert w == pytest.approx(20.0 * 5000 * dt, abs=0.05)


def test_speed_anti_windup_leaves_the_limit_promptly(motor):
    params = motor.pack()
    kp, ki = foc.speed_controller_gains(params, 30.0)
    dt, w, integral = 1e-4, 0.0, 0.0
    limit = 1.0  # N m: the speed ramps at limit / J
    for _ in range(20000):  # 2 s pinned at the torque limit
        torque, integral = foc.speed_controller_step(150.0, 0.0, w, integral, kp, ki, dt, limit,
                                                     motor.inertia)
        w += dt * torque / motor.inertia
        assert abs(torque) <= limit + 1e-12
        if w > 150.0:
            break
    peak = w
    for _ in range(20000):
        torque, integral = foc.speed_controller_step(150.0, 0.0, w, integral, kp, ki, dt, limit,
                                                     motor.inertia)
        w += dt * torque / motor.inertia
        peak = max(peak, w)
    assert peak < 150.0 * 1.02  # no wind-up overshoot
    assert w == pytest.approx(150.0, abs=0.01)


def test_current_controller_tracks_first_order_design(motor):
    """R-L plant sigma Ls di/dt = u - R_sigma i with the DSP's one-period delay:
    the step response follows 1 - exp(-alpha_c t) up to the delay."""
    params = motor.pack()
    alpha = 2 * math.pi * 200.0
    kp, ki = foc.current_controller_gains(params, alpha)
    l_sigma = motor.transient_inductance
    r_sigma = ki / alpha
    dt, i, integral, u_next = 1e-4, 0.0, 0.0, 0.0
    response = []
    for _ in range(60):
        response.append(i)
        u, _, integral, _ = foc.current_controller_step(
            1.0, 0.0, i, 0.0, 0.0, 0.0, integral, 0.0, kp, ki, dt, 1000.0, 1000.0 / math.sqrt(3))
        # exact step of the R-L circuit with the previous command
        i = u_next / r_sigma + (i - u_next / r_sigma) * math.exp(-dt * r_sigma / l_sigma)
        u_next = u
    t = np.arange(60) * dt
    design = 1 - np.exp(-alpha * np.clip(t - 1.5 * dt, 0, None))
    assert np.max(np.abs(np.array(response) - design)) < 0.12
    assert max(response) < 1.08  # little overshoot
    assert response[-1] == pytest.approx(1.0, abs=0.01)


@settings(max_examples=200, deadline=None)
@given(
    feed_d=st.floats(-400, 400), feed_q=st.floats(-400, 400),
    e_d=st.floats(-20, 20), e_q=st.floats(-20, 20),
    integral_d=st.floats(-100, 100), integral_q=st.floats(-100, 100),
)
def test_voltage_limit_keeps_the_angle_and_pi_sees_it(feed_d, feed_q, e_d, e_q, integral_d,
                                                      integral_q):
    kp, ki, u_dc = 26.4, 7288.0, 540.0
    u_max = u_dc / math.sqrt(3)

    def step(i_d, i_q):
        return foc.current_controller_step(e_d, e_q, 0.0, 0.0, feed_d, feed_q, i_d, i_q, kp, ki,
                                           1e-4, u_dc, u_max)

    u_d, u_q, new_d, new_q = step(integral_d, integral_q)
    wanted = np.array([feed_d + kp * e_d + integral_d, feed_q + kp * e_q + integral_q])
    magnitude = math.hypot(u_d, u_q)
    assert magnitude <= u_max * (1 + 1e-9)
    if np.hypot(*wanted) <= u_max * (1 - 1e-9):
        assert (u_d, u_q) == (pytest.approx(wanted[0]), pytest.approx(wanted[1]))
    else:  # limited keeping the angle
        scaled = wanted * u_max / np.hypot(*wanted)
        assert u_d == pytest.approx(scaled[0], abs=1e-6 * u_max)
        assert u_q == pytest.approx(scaled[1], abs=1e-6 * u_max)
    # anti-windup: held errors never wind an integrator beyond the voltage circle
    for _ in range(200):
        u_d, u_q, new_d, new_q = step(new_d, new_q)
        assert abs(feed_d + new_d) <= u_max * (1 + 1e-9)
        assert abs(feed_q + new_q) <= u_max * (1 + 1e-9)
        assert math.hypot(u_d, u_q) <= u_max * (1 + 1e-9)


def test_voltage_saturated_current_loop_recovers_without_windup(motor):
    """A reference far beyond what the voltage allows, held for 0.2 s, then a
    reachable one: the voltage leaves the limit as soon as the current has come
    down, and the current reaches the new reference within a few ms."""
    params = motor.pack()
    kp, ki = foc.current_controller_gains(params, 2 * math.pi * 200.0)
    l_sigma, r_sigma = motor.transient_inductance, ki / (2 * math.pi * 200.0)
    u_dc = 100.0
    u_max = u_dc / math.sqrt(3)
    dt, i, integral, u_next = 1e-4, 0.0, 0.0, 0.0
    current, voltage = [], []
    for k in range(2100):
        ref = 50.0 if k < 2000 else 2.0  # 50 A would need 290 V: unreachable
        u, _, integral, _ = foc.current_controller_step(
            ref, 0.0, i, 0.0, 0.0, 0.0, integral, 0.0, kp, ki, dt, u_dc, u_max)
        i = u_next / r_sigma + (i - u_next / r_sigma) * math.exp(-dt * r_sigma / l_sigma)
        u_next = u
        current.append(i)
        voltage.append(u)
        assert abs(integral) <= u_max + 1e-9
    assert current[1999] == pytest.approx(u_max / r_sigma, rel=1e-3)  # pinned at the limit
    assert voltage[2000] == pytest.approx(-u_max)  # turns round at once
    assert max(current[2030:]) < 2.0 * 1.05  # no overshoot from a wound-up integrator
    assert min(current[2030:]) > 2.0 * 0.7
    assert current[-1] == pytest.approx(2.0, rel=0.06)


def test_foc_step_orients_on_the_flux(motor):
    params = motor.pack()
    settings_ = foc.controller_settings(
        params, SAMPLE_PERIOD, InverterConfig(dc_link_voltage=566.0),
        ControllerConfig(current_bandwidth=1256.6, speed_bandwidth=31.4, flux_reference=0.9,
                         flux_ramp_time=0.3, magnetizing_time=0.4, field_weakening=False),
        LimitsConfig(torque_limit=29.2, current_limit=10.6, breakdown_factor=0.0))
    state = foc.make_controller_state()
    out = np.zeros(foc.N_OUTPUTS)
    theta = 0.7
    psi = 0.9 * np.array([math.cos(theta), math.sin(theta)])
    i_ab = 4.0 * np.array([math.cos(theta), math.sin(theta)])
    foc.foc_step(1.0, SAMPLE_PERIOD, 0.0, 0.0, i_ab[0], i_ab[1], psi[0], psi[1], 0.0, params,
                 settings_, state, out)
    assert out[foc.O_ANGLE] == pytest.approx(theta)
    assert out[foc.O_I_D] == pytest.approx(4.0) and out[foc.O_I_Q] == pytest.approx(0.0, abs=1e-12)
    assert out[foc.O_FLUX_REF] == pytest.approx(0.9)
    assert out[foc.O_I_D_REF] == pytest.approx(0.9 / motor.magnetizing_inductance)
    # with no flux the last usable angle is kept
    foc.foc_step(1.0, SAMPLE_PERIOD, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, params, settings_, state,
                 out)
    assert out[foc.O_ANGLE] == pytest.approx(theta)
    # while magnetizing: no speed reference, no torque, the frame on the alpha axis
    foc.foc_step(0.1, SAMPLE_PERIOD, 100.0, 5.0, i_ab[0], i_ab[1], psi[0], psi[1], 30.0, params,
                 settings_, state, out)
    assert out[foc.O_SPEED_REF] == 0.0
    assert out[foc.O_TORQUE_REF] == 0.0 and out[foc.O_I_Q_REF] == 0.0
    assert out[foc.O_ANGLE] == 0.0


def test_controller_settings_names_an_unresolved_setting(motor):
    with pytest.raises(ParameterError,
                       match=r"drive\.controller\.speed_bandwidth is not resolved"):
        foc.controller_settings(motor.pack(), SAMPLE_PERIOD, InverterConfig(dc_link_voltage=566.0),
                                ControllerConfig(flux_reference=0.9, field_weakening=False),
                                LimitsConfig(torque_limit=29.0, current_limit=10.0))
    controller = ControllerConfig(flux_reference=0.9, speed_bandwidth=20.0,
                                  field_weakening=False)
    limits = LimitsConfig(torque_limit=29.0, current_limit=10.0)
    with pytest.raises(ParameterError, match=r"drive\.inverter\.dc_link_voltage is not resolved"):
        foc.controller_settings(motor.pack(), SAMPLE_PERIOD, InverterConfig(), controller,
                                limits)
    with pytest.raises(ParameterError, match=r"drive\.limits\.current_limit is not resolved"):
        foc.controller_settings(motor.pack(), SAMPLE_PERIOD, InverterConfig(dc_link_voltage=566.0),
                                controller, LimitsConfig(torque_limit=29.0))
    with pytest.raises(ParameterError, match="field_weakening_gain is not resolved"):
        foc.controller_settings(motor.pack(), SAMPLE_PERIOD, InverterConfig(dc_link_voltage=566.0),
                                ControllerConfig(flux_reference=0.9, field_weakening=True,
                                                 speed_bandwidth=20.0), limits)
