import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.tune import DIVERGENCE_PENALTY_RPM, Objective
from imekf.tune.objective import penalised


def test_objectives_on_known_errors():
    error = np.array([[3.0, -4.0, 0.0, 0.0]])
    assert Objective("speed_rms").score(error)[0] == pytest.approx(2.5)
    assert Objective("speed_max").score(error)[0] == pytest.approx(4.0)
    assert Objective("weighted", (2.0, 0.5)).score(error)[0] == pytest.approx(7.0)


def test_divergence_is_penalised_and_earlier_is_worse():
    error = np.zeros((3, 10))
    error[1, 5:] = np.nan
    error[2, 2:] = np.nan
    values = Objective().score(error)
    assert values[0] == 0.0
    assert DIVERGENCE_PENALTY_RPM < values[1] < values[2]


def test_bad_objectives():
    with pytest.raises(ParameterError, match="unknown objective 'speed_rmse'"):
        Objective("speed_rmse")
    with pytest.raises(ParameterError, match="weights"):
        Objective("weighted", (0.0, 0.0))


def test_each_row_is_scored_on_its_own():
    """Rows of a generation, worked out by hand: RMS, max, the weighted sum, a finite
    error beyond the penalty capped at it, and a diverged row at the penalty x (1 + the
    share of its rows left unrun)."""
    error = np.array([[3.0, -4.0, 0.0, 0.0],
                      [1.0, 1.0, 1.0, -1.0],
                      [0.0, 0.0, 0.0, 6.0],
                      [2e6, 0.0, 0.0, 0.0],
                      [1.0, np.nan, np.nan, np.nan]])
    rms = Objective("speed_rms").score(error)
    assert rms[:4] == pytest.approx([2.5, 1.0, 3.0, DIVERGENCE_PENALTY_RPM])
    assert rms[4] == pytest.approx(DIVERGENCE_PENALTY_RPM * 1.75)
    peak = Objective("speed_max").score(error)
    assert peak[:4] == pytest.approx([4.0, 1.0, 6.0, DIVERGENCE_PENALTY_RPM])
    weighted = Objective("weighted", (2.0, 0.5)).score(error)
    assert weighted[:3] == pytest.approx([7.0, 2.5, 9.0])
    assert Objective("speed_rms").score([3.0, -4.0, 0.0, 0.0]) == pytest.approx([2.5])
    assert penalised([0.0, 0.5, 1.0]) == pytest.approx(DIVERGENCE_PENALTY_RPM
                                                       * np.array([1.0, 1.5, 2.0]))


def test_scenario_objectives_are_the_mean_rms_and_the_larger_max():
    metrics = {"speed_error_rms_rpm_startup": 8.0, "speed_error_rms_rpm_steady": 2.0,
               "speed_error_max_rpm_startup": 30.0, "speed_error_max_rpm_steady": 45.0,
               "flux_angle_error_deg": 1.25}
    assert Objective("speed_rms").from_metrics(metrics) == 5.0
    assert Objective("speed_max").from_metrics(metrics) == 45.0
    assert Objective("weighted", (1.0, 0.1)).from_metrics(metrics) == pytest.approx(9.5)
    assert Objective("flux_angle_rms").from_metrics(metrics) == 1.25
    swapped = {**metrics, "speed_error_max_rpm_startup": 50.0}
    assert Objective("speed_max").from_metrics(swapped) == 50.0
    with pytest.raises(ParameterError, match="needs the true flux angle"):
        Objective("flux_angle_rms").score(np.zeros((1, 3)))
