"""Magnetic saturation: the curve, the saturated plant against the equivalent circuit
solved with the same curve, the unsaturated plant unchanged, the motor file's table."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from imekf.cli.main import main
from imekf.errors import ImekfError, ParameterError
from imekf.motor.model import (
    magnetizing_inductance_at,
    magnetizing_inductance_slope,
    saturated_state_derivatives,
    state_derivatives,
)
from imekf.motor.motor_file import load_motor, motor_from_mapping, motor_to_toml
from imekf.motor.parameters import SAT_COEFFICIENT, SaturationCurve
from imekf.motor.plant import (
    rk4_advance,
    rk4_advance_saturated,
    simulate_open_loop,
    sinusoidal_voltage,
)
from imekf.motor.steady_state import operating_point

SATURATED = "motulator-2.2kw-saturated"


def _at_inductance(motor, inductance):
    """The linear motor with L_m = L_r = inductance, the leakage kept (inverse-Gamma)."""
    leakage = motor.stator_inductance - motor.magnetizing_inductance
    return motor.with_changes(saturation=None, magnetizing_inductance=inductance,
                              rotor_inductance=inductance,
                              stator_inductance=leakage + inductance)


def test_shipped_presets_other_than_the_saturated_one_have_no_curve():
    from imekf.motor.motor_file import preset_names
    for name in preset_names():
        motor = load_motor(name)
        assert (motor.saturation is not None) == (name == SATURATED)
        if motor.saturation is None:
            assert motor.pack()[SAT_COEFFICIENT] == 0.0


def test_curve_values_by_hand():
    curve = SaturationCurve(0.3, 0.9, 7.0)
    assert curve.inductance(0.0) == 0.3
    assert curve.inductance(1 / 0.9) == pytest.approx(0.15)
    assert curve.inductance(0.5) == pytest.approx(0.3 / (1 + 0.45**7))
    assert curve.flux_at_inductance(curve.inductance(0.8)) == pytest.approx(0.8)
    packed = load_motor(SATURATED).pack()
    c = load_motor(SATURATED).saturation
    for psi in (0.0, 0.3, 0.95, 1.2, -1.1):
        assert magnetizing_inductance_at(psi, packed) == pytest.approx(c.inductance(psi),
                                                                        rel=1e-14)


def test_file_inductance_is_the_curve_at_rated_flux():
    """The preset's constant L_m is the curve at the fixed point of the no-load circuit."""
    motor = load_motor(SATURATED)
    psi = math.sqrt(2) * operating_point(motor, 0.0).rotor_flux_rms
    assert motor.saturation.inductance(psi) == pytest.approx(motor.magnetizing_inductance,
                                                             rel=2e-3)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 1.5), st.floats(0.3, 2.0), st.floats(1.0, 12.0))
def test_slope_is_the_derivative_and_the_current_rises(psi, beta, s):
    packed = load_motor(SATURATED).pack()
    packed[SAT_COEFFICIENT] = beta
    packed[SAT_COEFFICIENT + 1] = s
    h = 1e-6 * psi
    numeric = (magnetizing_inductance_at(psi + h, packed)
               - magnetizing_inductance_at(psi - h, packed)) / (2 * h)
    slope = magnetizing_inductance_slope(psi, packed)
    assert slope == pytest.approx(numeric, rel=1e-6, abs=1e-9)
    assert magnetizing_inductance_slope(-psi, packed) == pytest.approx(-slope)
    # a magnetization curve: the magnetizing current psi / L(psi) rises with psi
    assert 1 / magnetizing_inductance_at(psi, packed) + psi * -slope / (
        magnetizing_inductance_at(psi, packed) ** 2) > 0


def test_unsaturated_plant_is_unchanged(loaded_motor):
    """Without a curve rk4_advance runs today's code; the saturated integrator on the
    same (curve-less) parameters agrees to rounding; and so does a curve too weak to
    matter (beta 1e-9 / Wb) against the linear plant at L_M0."""
    params = loaded_motor.pack()
    x0 = np.array([1.0, -2.0, 0.5, 0.3, 150.0])
    a = x0.copy()
    b = x0.copy()
    rk4_advance(a, 200.0, -50.0, 3.0, False, params, 1e-4, 5)
    rk4_advance_saturated(b, 200.0, -50.0, 3.0, False, params, 1e-4, 5)
    np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)
    weak = loaded_motor.with_changes(saturation=SaturationCurve(0.224 + 1e-14, 1e-9, 2.0))
    c = x0.copy()
    rk4_advance(c, 200.0, -50.0, 3.0, False, weak.pack(), 1e-4, 5)
    np.testing.assert_allclose(a, c, rtol=1e-11, atol=1e-11)
    d1 = state_derivatives(*x0, 200.0, -50.0, 3.0, False, params)
    d2 = saturated_state_derivatives(*x0, 200.0, -50.0, 3.0, False, params)
    np.testing.assert_allclose(d1, d2, rtol=1e-13)


@pytest.mark.parametrize("speed_rpm, voltage_factor", [(1450.0, 1.0), (1495.0, 1.1),
                                                       (1480.0, 0.8)])
def test_saturated_steady_state_matches_the_circuit_with_the_same_curve(speed_rpm,
                                                                        voltage_factor):
    """Locked speed, balanced supply: |psi_r| is constant, so the saturated machine is the
    linear circuit at L_M(|psi_r|); the flux is the fixed point psi = circuit(L_M(psi)),
    found by scipy's brentq on the circuit of motor/steady_state.py (which shares no code
    with the model)."""
    motor = load_motor(SATURATED)
    rated = motor.rated
    v = voltage_factor * rated.phase_voltage
    slip = 1.0 - speed_rpm / motor.synchronous_speed_rpm

    def residual(psi):
        op = operating_point(_at_inductance(motor, motor.saturation.inductance(psi)), slip,
                             v, rated.frequency)
        return math.sqrt(2) * op.rotor_flux_rms - psi

    psi = brentq(residual, 0.1, 2.0, xtol=1e-14)
    expected = operating_point(_at_inductance(motor, motor.saturation.inductance(psi)), slip,
                               v, rated.frequency)
    T = 1e-4
    n = 15000  # 1.5 s: 14 rotor time constants
    result = simulate_open_loop(motor, sinusoidal_voltage(math.sqrt(2) * v, rated.frequency,
                                                          n, T), T,
                                locked_speed=motor.electrical_from_rpm(speed_rpm))
    last = slice(n - 2000, None)  # the last 0.2 s (10 periods)
    flux = np.hypot(*result.rotor_flux[last].T)
    current_rms = np.sqrt(np.mean(np.sum(result.stator_current[last] ** 2, axis=1)) / 2)
    assert flux.mean() == pytest.approx(psi, rel=2e-4)
    assert flux.std() < 1e-4 * psi
    assert current_rms == pytest.approx(expected.stator_current_rms, rel=1e-3)
    assert result.torque[last].mean() == pytest.approx(expected.torque, rel=2e-3)
    # and the linear motor at the file's constant L_m is measurably off: the test can fail
    linear = operating_point(motor.with_changes(saturation=None), slip, v, rated.frequency)
    if voltage_factor > 1.0:
        assert abs(linear.stator_current_rms / current_rms - 1) > 0.05


def _document(**saturation):
    text = motor_to_toml(load_motor(SATURATED))
    import tomllib
    data = tomllib.loads(text)
    data["motor"]["saturation"].update(saturation)
    return data


def test_motor_file_round_trip():
    motor = load_motor(SATURATED)
    again = motor_from_mapping(_document(), "x.toml")
    assert again.saturation == motor.saturation
    np.testing.assert_array_equal(again.pack(), motor.pack())


@pytest.mark.parametrize("change, words", [
    ({"exponent": 0.5}, "exponent must be between 1 and 50, got 0.5"),
    ({"exponent": 80.0}, "exponent must be between 1 and 50"),
    ({"flux_coefficient": -1.0}, "flux_coefficient"),
    ({"unsaturated_inductance": 0.0}, "unsaturated_inductance"),
    ({"exponent": "seven"}, "exponent"),
    ({"knee": 1.0}, "knee"),
    ({"unsaturated_inductance": 0.2}, "must exceed magnetizing_inductance (0.2212 H)"),
])
def test_bad_saturation_tables_name_the_key(change, words):
    with pytest.raises(ImekfError) as info:
        motor_from_mapping(_document(**change), "my.toml")
    message = str(info.value)
    assert message.startswith("my.toml") and "saturation" in message
    assert words in message


def test_missing_key_and_t_circuit_are_refused():
    data = _document()
    del data["motor"]["saturation"]["exponent"]
    with pytest.raises(ImekfError, match=r"\[motor.saturation\]: missing key 'exponent'"):
        motor_from_mapping(data, "my.toml")
    data = _document()
    data["motor"]["rotor_inductance"] = 0.23
    with pytest.raises(ParameterError, match="needs the inverse-Gamma circuit"):
        motor_from_mapping(data, "my.toml")


def test_cli_bad_curve_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    text = motor_to_toml(load_motor(SATURATED)).replace("exponent = 8.91", "exponent = -3.0")
    path.write_text(text)
    assert main(["motor", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    assert "[motor.saturation]" in err[0] and "exponent" in err[0] and "-3.0" in err[0]


@pytest.mark.parametrize("omega_r", [0.0, 5.0])
def test_saturated_plant_against_the_flux_state_equations(omega_r):
    """The plant's (i_s, psi_r) model against the flux-state form written here on its own
    (states psi_s, psi_r; i_s = (psi_s - psi_r) / L_sigma, i_r = psi_r / L_M(|psi_r|) - i_s,
    dpsi_s/dt = u - Rs i_s, dpsi_r/dt = -Rr i_r + j omega_r psi_r), integrated by scipy's
    solve_ivp: a DC voltage magnetises the motor beyond the knee (|psi_r| 0.99 to
    1.01 Wb after 0.6 s, where L_M is 0.18 to 0.19 H of the unsaturated 0.318 H) at a
    locked speed; compared at 0.2 s (rising) and 0.6 s."""
    from scipy.integrate import solve_ivp

    motor = load_motor(SATURATED)
    curve = motor.saturation
    rs, rr = motor.stator_resistance, motor.rotor_resistance
    l_sigma = motor.stator_inductance - motor.magnetizing_inductance
    u = np.array([20.0, -5.0])

    def flux_states(t, y):
        psi_s = complex(y[0], y[1])
        psi_r = complex(y[2], y[3])
        i_s = (psi_s - psi_r) / l_sigma
        i_r = psi_r / curve.inductance(abs(psi_r)) - i_s
        d_s = complex(*u) - rs * i_s
        d_r = -rr * i_r + 1j * omega_r * psi_r
        return [d_s.real, d_s.imag, d_r.real, d_r.imag]

    T, n = 1e-4, 6000
    sol = solve_ivp(flux_states, (0.0, n * T), [0.0, 0.0, 0.0, 0.0], method="DOP853",
                    rtol=1e-11, atol=1e-12, t_eval=[n * T / 3, n * T])
    plant = simulate_open_loop(motor, np.tile(u, (n, 1)), T, locked_speed=omega_r)
    for col, k in enumerate((n // 3, n)):
        psi_s = sol.y[0:2, col]
        psi_r = sol.y[2:4, col]
        i_s = (psi_s - psi_r) / l_sigma
        np.testing.assert_allclose(plant.rotor_flux[k], psi_r, rtol=0, atol=1e-8)
        np.testing.assert_allclose(plant.stator_current[k], i_s, rtol=0, atol=1e-7)
    assert 0.95 < np.hypot(*plant.rotor_flux[-1]) < 1.2  # beyond the knee
