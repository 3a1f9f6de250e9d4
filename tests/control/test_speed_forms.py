"""Speed-controller forms: IP and 2DOF PI (reference gain), acceleration feed-forward."""

import math

import numpy as np
import pytest

from imekf.control import foc
from imekf.control.config import ControllerConfig
from imekf.errors import ParameterError

J = 0.015  # kg m^2
ALPHA = 2.0 * math.pi * 5.0  # rad/s
T = 1e-4  # s


def _run(form, reference, slope, duration=1.0, load=0.0):
    """The speed PI on an ideal torque loop and J d omega/dt = T* - T_L (exact per step)."""
    params = np.zeros(8)
    params[foc.INERTIA] = J
    kp, ki = foc.speed_controller_gains(params, ALPHA)
    kt = foc.speed_reference_gain(form, ALPHA, J)
    n = int(round(duration / T))
    speed, integral = 0.0, 0.0
    speeds, torques = np.zeros(n), np.zeros(n)
    for k in range(n):
        t = k * T
        torque, integral = foc.speed_controller_step(reference(t), slope(t), speed, integral,
                                                     kp, ki, T, 1e9, J, kt)
        speeds[k], torques[k] = speed, torque
        speed += T * (torque - load) / J
    return np.arange(n) * T, speeds, torques


def test_gains_and_names():
    assert foc.speed_reference_gain("ip", ALPHA, J) == 0.0
    assert foc.speed_reference_gain("2dof", ALPHA, J) == pytest.approx(ALPHA * J)
    with pytest.raises(ParameterError, match="speed_controller must be one of ip, 2dof"):
        foc.speed_reference_gain("pid", ALPHA, J)


@pytest.mark.parametrize("form", ["ip", "2dof"])
def test_step_follows_the_designed_transfer_function(form):
    step = 10.0  # rad/s
    t, speed, torque = _run(form, lambda t: step, lambda t: 0.0)
    if form == "ip":
        expected = step * (1 - (1 + ALPHA * t) * np.exp(-ALPHA * t))
        peak = J * ALPHA * step / math.e
    else:
        expected = step * (1 - np.exp(-ALPHA * t))
        peak = J * ALPHA * step
    assert np.max(np.abs(speed - expected)) < 0.01 * step
    assert np.max(torque) == pytest.approx(peak, rel=0.01)


def test_load_response_is_the_same_for_both_forms():
    dips = []
    for form in ("ip", "2dof"):
        _, speed, _ = _run(form, lambda t: 0.0, lambda t: 0.0, load=1.0)
        dips.append(speed.min())
    assert dips[0] == pytest.approx(dips[1], rel=1e-12)
    assert dips[0] == pytest.approx(-1.0 / (math.e * J * ALPHA), rel=0.01)


@pytest.mark.parametrize("form, lag_factor", [("ip", 2.0), ("2dof", 1.0)])
def test_ramp_lag_without_and_with_feed_forward(form, lag_factor):
    accel = 100.0  # rad/s^2

    def ramp(t):
        return accel * t

    _, speed, _ = _run(form, ramp, lambda t: accel, duration=1.5)
    t_end = 1.5 - T
    assert abs(ramp(t_end) - speed[-1]) < 1e-3 * accel  # feed-forward: no lag
    _, speed, _ = _run(form, ramp, lambda t: 0.0, duration=1.5)
    # the controller alone lags by (kp - kt) a / ki = lag_factor a / alpha_s
    assert ramp(t_end) - speed[-1] == pytest.approx(lag_factor * accel / ALPHA, rel=0.01)


def test_drive_config_names_bad_forms():
    from imekf.simulation.drive import DriveConfig

    with pytest.raises(ParameterError,
                       match=r"drive\.controller\.speed_controller must be one of ip, 2dof"):
        DriveConfig(controller=ControllerConfig(speed_controller="pid"))
    with pytest.raises(ParameterError, match=r"drive\.controller\.acceleration_feedforward"):
        DriveConfig(controller=ControllerConfig(acceleration_feedforward=1))
    assert DriveConfig(controller=ControllerConfig(
        speed_controller="2dof")).controller.speed_controller == "2dof"


def test_2dof_holds_the_limit_until_the_speed_arrives():
    """Torque-limited step (1 N m on J): the 2DOF PI's integrator follows the realised
    torque (its anti-windup), so the output stays at the limit until the speed is nearly
    there; the speed reaches 99 % within 10 ms of the minimum time 0.99 step J / T_max
    (a clamped integrator, frozen at the limit, lets go about 30 ms late), and does not
    overshoot."""
    params = np.zeros(8)
    params[foc.INERTIA] = J
    kp, ki = foc.speed_controller_gains(params, ALPHA)
    kt = foc.speed_reference_gain("2dof", ALPHA, J)
    step, limit = 100.0, 1.0  # rad/s, N m
    speed, integral, speeds = 0.0, 0.0, []
    for _ in range(30000):
        torque, integral = foc.speed_controller_step(step, 0.0, speed, integral, kp, ki, T,
                                                     limit, J, kt)
        assert abs(torque) <= limit
        speed += T * torque / J
        speeds.append(speed)
    speeds = np.array(speeds)
    t99 = (np.argmax(speeds >= 0.99 * step) + 1) * T
    assert 0.0 <= t99 - 0.99 * step * J / limit < 0.010
    assert speeds.max() < step * 1.005


def test_2dof_in_its_linear_range_integrates_the_error():
    """Unsaturated, one step of the 2DOF form adds k_i T (omega* - omega) + (k_p - k_t) T a*
    to the integrator and outputs I + k_t omega* - k_p omega + J a*."""
    params = np.zeros(8)
    params[foc.INERTIA] = J
    kp, ki = foc.speed_controller_gains(params, ALPHA)
    kt = foc.speed_reference_gain("2dof", ALPHA, J)
    reference, slope, speed, integral = 52.0, 30.0, 50.0, 0.4
    torque, new = foc.speed_controller_step(reference, slope, speed, integral, kp, ki, T,
                                            1e9, J, kt)
    assert torque == pytest.approx(integral + kt * reference - kp * speed + J * slope,
                                   rel=1e-12)
    assert new == pytest.approx(integral + ki * T * (reference - speed)
                                + (kp - kt) * T * slope, rel=1e-12)
