"""estimate_in_batches: the same estimates as run_estimator, one batch in memory."""

from __future__ import annotations

import numpy as np
import pytest

from imekf.errors import DivergenceError
from imekf.estimators.ekf import EkfConfig
from imekf.estimators.record import estimate_in_batches, run_estimator
from imekf.motor.motor_file import load_motor


@pytest.fixture(scope="module")
def record():
    n = 2000
    t = np.arange(n) * 1e-4
    voltage = 300.0 * np.column_stack([np.cos(314.0 * t), np.sin(314.0 * t)])
    current = 5.0 * np.column_stack([np.cos(314.0 * t - 0.5), np.sin(314.0 * t - 0.5)])
    return load_motor("motulator-2.2kw"), voltage, current, t


@pytest.mark.parametrize("estimator", ["ekf", "ekf-load", "mras"])
@pytest.mark.parametrize("rows", [1, 7, 500, 2000, 5000])
def test_batches_join_to_the_whole_run(record, estimator, rows):
    motor, voltage, current, t = record
    config = EkfConfig(sample_period=1e-4)
    whole = run_estimator(motor, voltage, current, estimator, config, time=t)
    seen, fractions = [], []
    parts = estimate_in_batches(motor, voltage, current, estimator, config, time=t, rows=rows,
                                progress=fractions.append)
    for part in parts:
        seen.append((part.time.copy(), part.rotor_flux.copy(), part.electrical_speed.copy(),
                     part.covariance_diagonal.copy(), part.innovation.copy(),
                     None if part.nis is None else part.nis.copy(),
                     part.extra_states.get("load_torque")))
    assert fractions[-1] == 1.0 and len(fractions) == -(-len(t) // rows)
    joined = [np.concatenate(column) if column[0] is not None else None
              for column in zip(*seen, strict=True)]
    expected = [whole.time, whole.rotor_flux, whole.electrical_speed,
                whole.covariance_diagonal, whole.innovation, whole.nis,
                whole.extra_states.get("load_torque")]
    for got, want in zip(joined, expected, strict=True):
        if want is None:
            assert got is None
        else:  # the same compiled loop continued: equal to the bit
            np.testing.assert_array_equal(got, want)


def test_divergence_names_the_row_of_the_whole_record(record):
    motor, voltage, current, t = record
    current = current.copy()
    current[1234] = np.nan
    config = EkfConfig(sample_period=1e-4)
    with pytest.raises(DivergenceError) as whole:
        run_estimator(motor, voltage, current, "ekf", config, time=t)
    with pytest.raises(DivergenceError) as batched:
        for _ in estimate_in_batches(motor, voltage, current, "ekf", config, time=t, rows=500):
            pass
    assert str(batched.value) == str(whole.value) and batched.value.sample_index == 1234
