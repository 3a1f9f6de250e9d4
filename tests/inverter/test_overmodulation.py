"""Overmodulation: the SVM hexagon (imekf.inverter.svm.hexagon_radius, limit_voltage_hexagon)."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from imekf.inverter import svm

U_DC = 540.0


def test_hexagon_vertices_and_edges():
    assert svm.hexagon_radius(0.0, U_DC) == pytest.approx(2.0 * U_DC / 3.0)
    assert svm.hexagon_radius(math.pi / 6, U_DC) == pytest.approx(U_DC / math.sqrt(3.0))
    assert svm.hexagon_radius(-math.pi / 3, U_DC) == pytest.approx(2.0 * U_DC / 3.0)


@given(st.floats(-math.pi, math.pi))
def test_on_the_hexagon_one_leg_is_always_on_and_one_always_off(angle):
    """Independent of the formula: a vector on the boundary needs the whole DC link
    between its highest and lowest phase (duty cycles exactly 1 and 0)."""
    r = svm.hexagon_radius(angle, U_DC)
    d = svm.duty_cycles(r * math.cos(angle), r * math.sin(angle), U_DC, True)
    assert max(d) == pytest.approx(1.0, abs=1e-9) and min(d) == pytest.approx(0.0, abs=1e-9)
    u = svm.average_voltage(*d, U_DC)
    assert math.hypot(*u) == pytest.approx(r, rel=1e-9)
    # beyond it the vector is scaled back onto the boundary, keeping its angle
    a, b = svm.limit_voltage_hexagon(2 * r * math.cos(angle), 2 * r * math.sin(angle), U_DC)
    assert math.hypot(a, b) == pytest.approx(r, rel=1e-12)
    assert math.atan2(b, a) == pytest.approx(angle, abs=1e-9)
    # without overmodulation the same request stays in the linear range
    d = svm.duty_cycles(r * math.cos(angle), r * math.sin(angle), U_DC)
    assert math.hypot(*svm.average_voltage(*d, U_DC)) == pytest.approx(U_DC / math.sqrt(3.0))
