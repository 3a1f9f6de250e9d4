"""The flux-following limits in the closed loop (magnetising from zero flux)."""

import numpy as np
import pytest

from imekf.control.foc import breakdown_current
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario


@pytest.fixture(scope="module")
def runs():
    scenario = load_scenario("magnetise-from-zero").shortened(0.6)
    limited = run_scenario(scenario)
    unlimited = run_scenario(scenario.with_drive(limits={"breakdown_factor": 0.0}))
    return scenario, limited, unlimited


def test_i_q_follows_the_flux_estimate(runs):
    scenario, limited, _ = runs
    params = scenario.motor.pack()
    i_q = np.abs(limited.current_reference_dq[:, 1])
    bound = np.array([breakdown_current(p, i_d, params, 1.0) for p, i_d in
                      zip(limited.estimated_flux_magnitude, limited.current_reference_dq[:, 0],
                          strict=True)])
    # the limit of row k is computed from the posterior flux at t_k, the one logged
    assert np.all(i_q <= bound * (1 + 1e-9) + 1e-12)
    active = limited.time > 0.3
    assert np.mean(i_q[active] >= 0.99 * bound[active]) > 0.5  # and it binds while magnetising


def test_the_limit_keeps_the_flux_angle(runs):
    _, limited, unlimited = runs
    after = limited.time >= 0.2
    err_limited = np.degrees(np.abs(limited.flux_angle_error[after])).max()
    err_unlimited = np.degrees(np.abs(unlimited.flux_angle_error[after])).max()
    assert np.abs(unlimited.current_reference_dq[after, 1]).max() > 3.0  # A: runs away
    assert err_limited < 3.0
    assert err_limited < 0.5 * err_unlimited
    speed_limited = np.abs(limited.speed_error_rpm[after]).max()
    speed_unlimited = np.abs(unlimited.speed_error_rpm[after]).max()
    assert speed_limited < 0.7 * speed_unlimited  # measured 2.18 against 3.78 rpm
