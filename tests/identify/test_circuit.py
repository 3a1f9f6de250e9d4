"""The inverse-Gamma set and the leakage splits, checked against the T circuit."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from imekf.errors import ParameterError
from imekf.identify.circuit import Estimate, InverseGamma
from imekf.motor.motor_file import load_motor
from imekf.motor.plant import simulate_open_loop, sinusoidal_voltage
from imekf.motor.steady_state import operating_point


@pytest.mark.parametrize("name, split", [("paper-2.2kw", "equal"), ("simscape-4kw", "equal"),
                                         ("motulator-2.2kw", "inverse-gamma")])
def test_split_of_the_preset_gives_the_preset_back(name, split):
    motor = load_motor(name)
    values = InverseGamma.from_motor(motor).t_circuit(split)
    for key, value in values.items():
        assert value == pytest.approx(getattr(motor, key), rel=1e-12), key


def test_motulator_inverse_gamma_values_are_its_source_values():
    # the preset's comment: R_R = 2.1 ohm, L_sigma = 0.021 H, L_M = 0.224 H
    ig = InverseGamma.from_motor(load_motor("motulator-2.2kw"))
    assert (ig.rotor_resistance, ig.magnetizing_inductance) == pytest.approx((2.1, 0.224))
    assert ig.leakage_inductance == pytest.approx(0.021)


@given(rs=st.floats(0.1, 10), rr=st.floats(0.1, 10), l_sigma=st.floats(0.002, 0.2),
       l_m=st.floats(0.05, 2.0))
def test_both_splits_have_the_same_terminal_impedance(rs, rr, l_sigma, l_m):
    ig = InverseGamma(rs, rr, l_sigma, l_m)
    motors = [ig.motor("m", 2, 0.01, split=s) for s in ("equal", "inverse-gamma")]
    back = [InverseGamma.from_motor(m) for m in motors]
    for b in back:
        assert b.stator_resistance == pytest.approx(rs)
        assert b.rotor_resistance == pytest.approx(rr)
        assert b.leakage_inductance == pytest.approx(l_sigma)
        assert b.magnetizing_inductance == pytest.approx(l_m)
    # the equivalent circuit (motor/steady_state.py, independent of the model)
    for slip in (0.02, 0.3, 1.0):
        z = [operating_point(m, slip, 100.0, 50.0).stator_current_rms for m in motors]
        assert z[0] == pytest.approx(z[1], rel=1e-9)


def test_both_splits_give_the_same_currents_in_the_plant():
    ig = InverseGamma.from_motor(load_motor("paper-2.2kw"))
    v = sinusoidal_voltage(150.0, 30.0, 3000, 1e-4)
    currents = [simulate_open_loop(ig.motor("m", 2, 0.015, split=s), v, 1e-4).stator_current
                for s in ("equal", "inverse-gamma")]
    np.testing.assert_allclose(currents[0], currents[1], atol=1e-9)


def test_unknown_split_and_bad_values():
    ig = InverseGamma(1.0, 1.0, 0.01, 0.1)
    with pytest.raises(ParameterError, match="leakage split"):
        ig.t_circuit("lr=0")
    with pytest.raises(ParameterError, match="must be positive"):
        InverseGamma(-1.0, 1.0, 0.01, 0.1)


def test_estimate_flags_wide_intervals():
    assert Estimate(1.0, 0.05).well_determined
    assert not Estimate(1.0, 0.5).well_determined
    assert Estimate(1.0, math.nan).half_width == math.inf
