"""The limits that follow the flux: breakdown (maximum-slip) limit, current vector, torque."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from imekf.control import foc
from imekf.control.config import ControllerConfig, LimitsConfig
from imekf.inverter.config import InverterConfig
from imekf.motor.steady_state import breakdown_point

SAMPLE_PERIOD = 125e-6  # s


def _breakdown_slip(motor):
    """omega_b = R_r / (sigma L_r), rad/s, and sigma L_m, H."""
    sigma = motor.leakage_factor
    return (motor.rotor_resistance / (sigma * motor.rotor_inductance),
            sigma * motor.magnetizing_inductance)


@pytest.mark.parametrize("name", ["paper_motor", "loaded_motor"])
def test_breakdown_slip_is_r_r_over_sigma_l_r_on_the_equivalent_circuit(name, request):
    """Independent check of the limit's premise: with R_s -> 0 the stator flux is
    V / omega at fixed voltage and frequency, and the equivalent circuit's pull-out
    slip frequency is R_r / (sigma L_r)."""
    motor = request.getfixturevalue(name).with_changes(stator_resistance=1e-9)
    omega_b, _ = _breakdown_slip(motor)
    point = breakdown_point(motor)
    slip_frequency = point.slip * 2.0 * math.pi * motor.rated.frequency
    assert slip_frequency == pytest.approx(omega_b, rel=1e-4)


@given(st.floats(0.05, 1.2), st.floats(0.1, 1.0))
def test_breakdown_current_holds_the_slip_to_the_breakdown_slip(psi, factor):
    """At i_q = breakdown_current the slip of the motor model (foc.synchronous_speed,
    from motor.model) is factor x R_r / (sigma L_r), whatever the flux."""
    from imekf.motor.motor_file import load_motor

    motor = load_motor("paper-2.2kw")
    params = motor.pack()
    omega_b, _ = _breakdown_slip(motor)
    i_d = psi / motor.magnetizing_inductance  # steady state
    i_q = foc.breakdown_current(psi, i_d, params, factor)
    slip = foc.synchronous_speed(i_d, i_q, psi, 100.0, params) - 100.0
    assert slip == pytest.approx(factor * omega_b, rel=1e-9)
    assert foc.breakdown_current(psi, i_d, params, 0.0) == math.inf  # 0 switches it off


@given(st.floats(0.0, 1.2), st.floats(0.0, 10.0), st.floats(0.1, 1.0))
def test_breakdown_current_holds_the_stator_flux_within_45_degrees(psi, i_d, factor):
    """Any d current (a magnetising one above psi_r / L_m): at the limit the stator flux
    psi_R + L_sigma i_dq (inverse-Gamma, computed here from the T parameters) leads the
    rotor flux by atan(factor), 45 degrees at factor 1."""
    from imekf.motor.motor_file import load_motor

    motor = load_motor("paper-2.2kw")
    l_m, l_r, l_s = (motor.magnetizing_inductance, motor.rotor_inductance,
                     motor.stator_inductance)
    psi_big_r = l_m / l_r * psi
    l_sigma = l_s - l_m**2 / l_r
    i_q = foc.breakdown_current(psi, i_d, motor.pack(), factor)
    assert l_sigma * i_q == pytest.approx(factor * (psi_big_r + l_sigma * i_d), rel=1e-9)


def test_q_current_and_torque_limits(paper_motor):
    params = paper_motor.pack()
    _, sigma_lm = _breakdown_slip(paper_motor)
    psi = 0.15  # Wb: a fifth of the flux, while magnetising
    bd = psi / sigma_lm  # with the steady-state d current psi / L_m
    assert bd == pytest.approx(foc.breakdown_current(psi, psi / paper_motor.magnetizing_inductance,
                                                     params, 1.0))
    # while magnetising, the d current (1 A) above psi / L_m: the stator flux carries it
    psi_big_r = paper_motor.magnetizing_inductance / paper_motor.rotor_inductance * psi
    l_sigma = paper_motor.stator_inductance - (paper_motor.magnetizing_inductance**2
                                               / paper_motor.rotor_inductance)
    bd = psi_big_r / l_sigma + 1.0
    assert bd == pytest.approx(foc.breakdown_current(psi, 1.0, params, 1.0))
    assert psi / sigma_lm < bd < 3.0  # A: far below the 9.5 A current limit
    # the q current of a large torque demand stops at the breakdown limit
    i_d, i_q = foc.current_references(1.0, 50.0, psi, params, 9.5, bd)
    assert i_d == pytest.approx(1.0) and i_q == pytest.approx(bd)
    assert foc.q_current_limit(1.0, psi, params, 9.5, 1.0) == pytest.approx(bd)
    # with a full flux the current vector limit binds first when it is smaller
    assert foc.q_current_limit(3.0, 0.8, params, 4.0, 1.0) == pytest.approx(math.sqrt(7.0))
    # the torque the speed PI sees carries the same limits
    k_t = foc.torque_per_current(psi, params)
    assert foc.available_torque(1.0, psi, params, 9.5, 100.0, True, 1.0) == pytest.approx(k_t * bd)
    assert foc.available_torque(1.0, psi, params, 9.5, 0.1, True, 1.0) == pytest.approx(0.1)
    # the torque limit switched off: only the current and breakdown limits remain
    assert foc.available_torque(1.0, psi, params, 9.5, 0.1, False, 1.0) == pytest.approx(k_t * bd)
    assert foc.available_torque(1.0, 0.8, params, 9.5, 0.1, False, 0.0) == pytest.approx(
        foc.torque_per_current(0.8, params) * math.sqrt(9.5**2 - 1.0))


def test_foc_step_limits_i_q_by_the_present_flux(paper_motor):
    params = paper_motor.pack()
    settings = foc.controller_settings(
        params, SAMPLE_PERIOD, InverterConfig(dc_link_voltage=537.0),
        ControllerConfig(current_bandwidth=1256.6, speed_bandwidth=31.4, flux_reference=0.82,
                         flux_ramp_time=0.0, magnetizing_time=0.2, field_weakening=False),
        LimitsConfig(torque_limit=28.0, current_limit=9.5, breakdown_factor=1.0))
    state = foc.make_controller_state()
    out = np.zeros(foc.N_OUTPUTS)
    for psi in (0.1, 0.2, 0.4, 0.8):
        # a wound-up speed PI asks for all the torque it may
        state[foc.C_INTEGRAL_SPEED] = 1e3
        foc.foc_step(0.5, SAMPLE_PERIOD, 300.0, 0.0, 1.0, 0.0, psi, 0.0, 0.0, params,
                     settings, state, out)
        bd = foc.breakdown_current(psi, out[foc.O_I_D_REF], params, 1.0)
        room = math.sqrt(9.5**2 - out[foc.O_I_D_REF] ** 2)
        assert out[foc.O_I_Q_REF] == pytest.approx(min(bd, room))
    off = settings._replace(breakdown_factor=0.0, torque_limited=False)
    state = foc.make_controller_state()
    state[foc.C_INTEGRAL_SPEED] = 1e3
    foc.foc_step(0.5, SAMPLE_PERIOD, 300.0, 0.0, 1.0, 0.0, 0.1, 0.0, 0.0, params, off, state,
                 out)
    assert out[foc.O_I_Q_REF] == pytest.approx(math.sqrt(9.5**2 - out[foc.O_I_D_REF] ** 2))


def test_bad_limit_settings_are_named():
    from imekf.errors import ParameterError
    from imekf.simulation.drive import DriveConfig

    with pytest.raises(ParameterError, match=r"drive\.limits\.breakdown_factor must be in 0\.\.10 "
                                             r"\(0: off\), got -1"):
        DriveConfig(limits=LimitsConfig(breakdown_factor=-1.0))
    with pytest.raises(ParameterError, match=r"drive\.limits\.breakdown_factor must be in 0\.\.10"):
        DriveConfig(limits=LimitsConfig(breakdown_factor=11.0))
    with pytest.raises(ParameterError, match=r"drive\.limits\.torque_limited"):
        DriveConfig(limits=LimitsConfig(torque_limited="yes"))
