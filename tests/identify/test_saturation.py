"""The magnetising curve from no-load runs at several flux levels, against the curve of
the saturated plant (motulator-2.2kw-saturated's [motor.saturation])."""

import numpy as np
import pytest

from imekf.errors import InputDataError
from imekf.identify import runs
from imekf.identify.circuit import Estimate, InverseGamma
from imekf.identify.saturation import fit_saturation, magnetising_point
from imekf.motor.motor_file import load_motor

FLUXES = (0.4, 0.6, 0.75, 0.9, 1.0)
"""Wb: the drive's flux references of the no-load runs (rated no-load flux 0.948 Wb)."""


@pytest.fixture(scope="module")
def plant():
    return load_motor("motulator-2.2kw-saturated")


@pytest.fixture(scope="module")
def points(plant):
    truth = InverseGamma.from_motor(plant)
    leakage = Estimate(truth.leakage_inductance, 0.0, "H")
    return [magnetising_point(runs.no_load_log(plant, flux_reference=flux),
                              plant.stator_resistance, leakage) for flux in FLUXES]


def test_each_run_gives_a_point_of_the_plants_curve(plant, points):
    for flux, point in zip(FLUXES, points, strict=True):
        assert point.flux == pytest.approx(flux, rel=0.01)  # the drive holds its reference
        truth = plant.saturation.inductance(point.flux)  # the plant's L_M at that flux
        assert point.inductance.value == pytest.approx(truth, rel=0.01), flux


def test_the_fitted_curve_follows_the_plants(plant, points):
    curve = fit_saturation(points)
    flux = np.linspace(FLUXES[0], FLUXES[-1], 25)
    np.testing.assert_allclose(curve.inductance(flux), plant.saturation.inductance(flux),
                               rtol=0.01)


def test_fewer_than_three_levels_are_refused(points):
    with pytest.raises(InputDataError, match="3 or more flux levels"):
        fit_saturation(points[:2])
