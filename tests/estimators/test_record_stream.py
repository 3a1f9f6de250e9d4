"""estimate_stream: parts of any sizes (one row included) give the estimates of the whole
record bit for bit; a divergence names the row of the whole record; too few rows and
parts of bad shape are refused."""

from __future__ import annotations

import numpy as np
import pytest

from imekf.errors import DivergenceError, ParameterError
from imekf.estimators.ekf import EkfConfig
from imekf.estimators.record import estimate_stream, run_estimator
from imekf.motor.motor_file import load_motor


@pytest.fixture(scope="module")
def record():
    n = 1500
    t = np.arange(n) * 1e-4
    voltage = 300.0 * np.column_stack([np.cos(314.0 * t), np.sin(314.0 * t)])
    current = 5.0 * np.column_stack([np.cos(314.0 * t - 0.5), np.sin(314.0 * t - 0.5)])
    return load_motor("motulator-2.2kw"), voltage, current, t


def parts_of(voltage, current, t, sizes):
    start = 0
    for size in sizes:
        yield voltage[start:start + size], current[start:start + size], t[start:start + size]
        start += size


@pytest.mark.parametrize("estimator", ["ekf", "ekf-load", "mras"])
def test_uneven_parts_join_to_the_whole_run_bit_for_bit(record, estimator):
    motor, voltage, current, t = record
    config = EkfConfig(sample_period=1e-4)
    whole = run_estimator(motor, voltage, current, estimator, config, time=t)
    sizes = [1, 1, 2, 700, 3, 0, 1, 500, 292]
    assert sum(sizes) == len(t)
    fractions = []
    speed, flux, diag = [], [], []
    for part in estimate_stream(motor, parts_of(voltage, current, t, sizes), estimator, config,
                                rows=len(t), progress=fractions.append):
        speed.append(part.electrical_speed.copy())
        flux.append(part.rotor_flux.copy())
        diag.append(part.covariance_diagonal.copy())
    np.testing.assert_array_equal(np.concatenate(speed), whole.electrical_speed)
    np.testing.assert_array_equal(np.concatenate(flux), whole.rotor_flux)
    np.testing.assert_array_equal(np.concatenate(diag), whole.covariance_diagonal)
    assert fractions[-1] == 1.0 and len(fractions) == len([s for s in sizes if s])


def test_divergence_in_a_later_part_names_the_row_of_the_record(record):
    motor, voltage, current, t = record
    current = current.copy()
    current[1001] = np.nan
    config = EkfConfig(sample_period=1e-4)
    with pytest.raises(DivergenceError) as whole:
        run_estimator(motor, voltage, current, "ekf", config, time=t)
    with pytest.raises(DivergenceError) as streamed:
        for _ in estimate_stream(motor, parts_of(voltage, current, t, [400, 400, 700]), "ekf",
                                 config):
            pass
    assert str(streamed.value) == str(whole.value)
    assert streamed.value.sample_index == 1001


def test_too_few_rows_and_bad_parts_are_refused(record):
    motor, voltage, current, t = record
    config = EkfConfig(sample_period=1e-4)
    with pytest.raises(ParameterError, match="at least 2 samples"):
        list(estimate_stream(motor, parts_of(voltage, current, t, [1]), "ekf", config))
    with pytest.raises(ParameterError, match="time has shape"):
        list(estimate_stream(motor, [(voltage[:5], current[:5], t[:4])], "ekf", config))
    with pytest.raises(ParameterError, match="stator_voltage"):
        list(estimate_stream(motor, [(voltage[:5, :1], current[:5], t[:5])], "ekf", config))
