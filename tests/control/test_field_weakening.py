"""Field weakening by voltage feedback (imekf.control.foc.field_weakening_step)."""

import pytest

from imekf.control import foc


def test_reduction_integrates_the_voltage_excess_and_is_clipped():
    T, gain, limit = 1e-4, 30.0, 310.0
    # voltage inside k_u u_max: no reduction, never positive
    assert foc.field_weakening_step(0.0, 200.0, limit, 1.0, gain, 4.0, T) == 0.0
    # 10 V too much for one period: -T k_fw 10 V
    assert foc.field_weakening_step(0.0, 320.0, limit, 1.0, gain, 4.0, T) == pytest.approx(
        -T * gain * 10.0)
    # k_u < 1 starts earlier
    assert foc.field_weakening_step(0.0, 300.0, limit, 0.95, gain, 4.0, T) < 0.0
    # recovers when the voltage has room again
    assert foc.field_weakening_step(-1.0, 250.0, limit, 1.0, gain, 4.0, T) > -1.0
    # at most down to the floor fraction of the flux current
    floor = -(1.0 - foc.FIELD_WEAKENING_FLOOR) * 4.0
    assert foc.field_weakening_step(-3.19, 1e6, limit, 1.0, gain, 4.0, T) == pytest.approx(floor)
