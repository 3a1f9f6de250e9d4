import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.tune import DIVERGENCE_PENALTY_RPM, Objective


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
