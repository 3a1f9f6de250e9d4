"""Dead-time compensation and voltage reconstruction, checked against the switched
inverter model (:func:`switched_segments`), which they do not use."""

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from test_inverter_switched import PERIOD, U_DC, run, time_average

from imekf.inverter.svm import (
    average_voltage,
    average_voltage_with_errors,
    compensate_dead_time,
)

DEAD_TIME = 2e-6
BAND = 0.1  # A, the linear zone of the drive's default model
# duties that stay inside (0, 1) after a T_d / T = 0.02 shift, currents away from zero
inner = st.floats(min_value=0.03, max_value=0.97)
away = st.one_of(st.floats(min_value=0.2, max_value=30.0), st.floats(min_value=-30.0,
                                                                    max_value=-0.2))


@settings(deadline=None, max_examples=60)
@given(st.tuples(inner, inner, inner), st.tuples(away, away))
def test_compensation_restores_the_commanded_average(d, i_ab):
    """With the current signs known, the switched inverter applies what was commanded."""
    i = (i_ab[0], i_ab[1], -i_ab[0] - i_ab[1])  # a three-wire machine: the currents sum to 0
    assume(abs(i[2]) > 0.2)
    wanted = average_voltage(*d, U_DC)
    uncompensated = time_average(*run(d, i, DEAD_TIME))
    compensated = time_average(*run(compensate_dead_time(*d, *i, U_DC, DEAD_TIME, PERIOD,
                                                         BAND, 0.0, 0.0, True), i,
                                     DEAD_TIME))
    np.testing.assert_allclose(compensated, wanted, atol=1e-9 * U_DC)
    # and the error it removes is the dead time's (T_d / T) u_dc scale, not nothing
    assert np.hypot(*np.subtract(uncompensated, wanted)) > 0.5 * DEAD_TIME / PERIOD * U_DC


@settings(deadline=None, max_examples=60)
@given(st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0)),
       st.tuples(away, away, away))
def test_reconstruction_equals_the_switched_average(d, i):
    """From the duties, the DC link, T_d and the current signs: the voltage really applied
    (legs at 0 or 1 included, pulses shorter than T_d eaten). Outside the switched model's
    cut of a falling edge delayed past the period's end (i < 0, d > 1 - 2 T_d / T)."""
    assume(all(ix > 0 or dx <= 1.0 - 2 * DEAD_TIME / PERIOD or dx >= 1.0
               for dx, ix in zip(d, i, strict=True)))
    truth = time_average(*run(d, i, DEAD_TIME))
    reconstructed = average_voltage_with_errors(*d, *i, U_DC, DEAD_TIME, PERIOD, BAND, 0.0,
                                                0.0, True)
    np.testing.assert_allclose(reconstructed, truth, atol=1e-9 * U_DC)
