"""The magnetising curve from no-load runs at several flux levels, against the curve of
the saturated plant (motulator-2.2kw-saturated's [motor.saturation]); the single-axis,
no-load and mechanical fits with that curve on the runs of the `real-world` scenario's
inverter (switched, 2 us dead time, smooth sign, 1 V threshold)."""

import numpy as np
import pytest

from imekf.errors import InputDataError
from imekf.identify import runs
from imekf.identify.circuit import Estimate, InverseGamma
from imekf.identify.designed import fit_dc, fit_mechanics, fit_single_axis
from imekf.identify.saturation import fit_saturation, magnetising_point
from imekf.identify.session import identify
from imekf.motor.motor_file import load_motor
from imekf.simulation.drive import DriveConfig

FLUXES = (0.4, 0.6, 0.75, 0.9, 1.0)
"""Wb: the drive's flux references of the no-load runs (rated no-load flux 0.948 Wb)."""


@pytest.fixture(scope="module")
def plant():
    return load_motor("motulator-2.2kw-saturated")


@pytest.fixture(scope="module")
def points(plant):
    truth = InverseGamma.from_motor(plant)
    leakage = Estimate(truth.leakage_inductance, 0.0, "H")
    return [magnetising_point(runs.no_load_log(plant, flux_reference=flux), leakage)
            for flux in FLUXES]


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


INVERTER = {"dead_time": 2e-6, "sign_current": 0.21, "threshold_voltage": 1.0}
"""The `real-world` scenario's inverter (s, A, V)."""
SWITCHED_FLUXES = (0.948, 0.4, 0.7, 1.0)
"""Wb: no-load runs on that inverter, uncompensated, the rated no-load flux first (with
the encoder's speed: its start-up gives the inertia)."""


@pytest.fixture(scope="module")
def switched(plant):
    dc = runs.dc_test_log(plant, levels=runs.DC_CURVE_LEVELS, hold=1.0, **INVERTER)
    sa = runs.standstill_test_log(plant, duration=2.0, dwells=(0.002, 0.15), **INVERTER)
    drive = DriveConfig().with_changes(inverter={"model": "switched", **INVERTER})
    no_load = [runs.no_load_log(plant, config=drive, flux_reference=flux, with_speed=k == 0)
               for k, flux in enumerate(SWITCHED_FLUXES)]
    return dc, sa, no_load


def test_the_single_axis_fit_with_the_curve_finds_the_leakage(plant, switched):
    """The test's flux crosses the knee (0.5 to 1 Wb): a constant L_M moves L_sigma by
    2 %; with the plant's curve in the model L_sigma and R_R are right and the residual
    is the sensor noise."""
    dc, sa, _ = switched
    fit = fit_dc(dc)
    rs, curve = fit.parameters["stator_resistance"].value, fit.inverter_curve
    truth = InverseGamma.from_motor(plant)
    linear = fit_single_axis(sa, rs, 0.0, curve)
    assert linear.parameters["leakage_inductance"].value > 1.01 * truth.leakage_inductance
    saturated = fit_single_axis(sa, rs, 0.0, curve, saturation=plant.saturation)
    p = saturated.parameters
    assert p["leakage_inductance"].value == pytest.approx(truth.leakage_inductance, rel=0.003)
    assert p["rotor_resistance"].value == pytest.approx(truth.rotor_resistance, rel=0.005)
    assert "magnetizing_inductance" not in p
    assert saturated.residual_rms < 0.03 < linear.residual_rms  # noise 0.02 A per phase


def test_the_inverter_curve_puts_the_uncompensated_runs_on_the_plants_curve(plant, switched):
    dc, _, no_load = switched
    curve = fit_dc(dc).inverter_curve
    leakage = Estimate(InverseGamma.from_motor(plant).leakage_inductance, 0.0, "H")
    for flux, log in zip(SWITCHED_FLUXES, no_load, strict=True):
        point = magnetising_point(log, leakage, curve)
        assert point.flux == pytest.approx(flux, rel=0.01)
        assert point.inductance.value == pytest.approx(plant.saturation.inductance(point.flux),
                                                       rel=0.002), flux


def test_the_start_up_gives_the_inertia_with_the_curve(plant, switched):
    """From zero flux through the knee: the flux rebuilt with the constant L_M puts J
    10 % off; with the curve within 3 %."""
    start_up = switched[2][0]
    truth = InverseGamma.from_motor(plant)
    constant = fit_mechanics(start_up, truth, plant.pole_pairs)["inertia"].value
    assert abs(constant / plant.inertia - 1.0) > 0.05
    inertia = fit_mechanics(start_up, truth, plant.pole_pairs, plant.saturation)["inertia"]
    assert inertia.value == pytest.approx(plant.inertia, rel=0.03)


def test_identify_on_the_switched_runs_finds_the_plant(plant, switched):
    """The whole identification: the single-axis test and the curve fitted in turn."""
    dc, sa, no_load = switched
    result = identify([dc, sa, *no_load], pole_pairs=2, split="inverse-gamma")
    found, truth = result.circuit, InverseGamma.from_motor(plant)
    assert found.stator_resistance == pytest.approx(truth.stator_resistance, rel=0.005)
    assert found.rotor_resistance == pytest.approx(truth.rotor_resistance, rel=0.01)
    assert found.leakage_inductance == pytest.approx(truth.leakage_inductance, rel=0.005)
    assert found.magnetizing_inductance == pytest.approx(truth.magnetizing_inductance,
                                                         rel=0.005)
    flux = np.linspace(0.3, 1.0, 36)
    np.testing.assert_allclose(result.motor.saturation.inductance(flux),
                               plant.saturation.inductance(flux), rtol=0.01)
    assert result.motor.inertia == pytest.approx(plant.inertia, rel=0.03)
    assert result.fits[1].kind == "single-axis" and "magnetising curve" in result.fits[1].notes[1]
    assert any("passes" in note for note in result.notes)
