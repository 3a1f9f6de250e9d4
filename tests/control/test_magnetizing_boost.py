"""The flux forced while magnetising (``magnetizing_boost``): the forcing current by hand,
and the flux of a start from zero built within the magnetising time, the current within
its limit."""

import numpy as np
import pytest

from imekf.control.foc import FLUX_FORCING_TIME, flux_forcing_current
from imekf.motor.motor_file import load_motor
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario

PAPER = load_motor("paper-2.2kw")


@pytest.mark.parametrize("psi", [0.0, 0.3, 0.8])
def test_the_forcing_current_closes_the_gap_in_the_forcing_time(psi):
    """tau_r d psi/dt + psi = L_m i_d with d psi/dt = (psi* - psi) / FLUX_FORCING_TIME."""
    psi_star = 0.86
    tau_r = PAPER.rotor_inductance / PAPER.rotor_resistance
    by_hand = (psi + tau_r * (psi_star - psi) / FLUX_FORCING_TIME) / PAPER.magnetizing_inductance
    assert flux_forcing_current(psi_star, psi, PAPER.pack()) == pytest.approx(by_hand,
                                                                              rel=1e-12)


@pytest.fixture(scope="module")
def starts():
    """magnetise-from-zero's first 0.3 s (magnetising until 0.2 s), with and without."""
    scenario = load_scenario("magnetise-from-zero").shortened(0.3)
    return {boost: (scenario, run_scenario(scenario.with_drive(
        controller={"magnetizing_boost": boost}))) for boost in (False, True)}


def test_with_the_boost_the_flux_is_built_while_magnetising(starts):
    scenario, result = starts[True]
    drive = scenario.drive.resolve(scenario.motor)
    psi_ref = drive.controller.flux_reference
    at = np.searchsorted(result.time, 0.2)
    assert result.flux_magnitude[at] == pytest.approx(psi_ref, rel=0.02)
    assert np.abs(result.current_reference_dq[:, 0]).max() <= drive.limits.current_limit * (
        1 + 1e-12)
    building = result.flux_magnitude < 0.9 * psi_ref  # the current limit binds there
    tau_r = PAPER.rotor_inductance / PAPER.rotor_resistance
    t_90 = -tau_r * np.log(1 - 0.9 * psi_ref / (PAPER.magnetizing_inductance
                                                  * drive.limits.current_limit))
    assert result.time[np.argmin(building)] == pytest.approx(t_90, rel=0.05)  # 0.145 s
    np.testing.assert_allclose(result.current_reference_dq[building, 0],
                               drive.limits.current_limit, rtol=1e-12)
    settled = result.time >= 0.2
    np.testing.assert_allclose(result.flux_magnitude[settled], psi_ref, rtol=0.02)


def test_without_it_the_flux_builds_with_the_rotor_time_constant(starts):
    scenario, result = starts[False]
    psi_ref = scenario.drive.resolve(scenario.motor).controller.flux_reference
    at = np.searchsorted(result.time, 0.2)
    tau_r = PAPER.rotor_inductance / PAPER.rotor_resistance
    assert result.flux_magnitude[at] == pytest.approx(psi_ref * (1 - np.exp(-0.2 / tau_r)),
                                                      rel=0.05)
