"""The drive's record (simulation/drive_loop.run_drive_logged): the loop's log kept in
blocks and copied by quantity must hold exactly the values of the loop's own log over
the whole run, at any block size, and up to the period where a run stopped."""

import numpy as np
import pytest

from imekf.estimators.ekf import EkfConfig
from imekf.simulation import drive as drive_module
from imekf.simulation import drive_loop as loop
from imekf.simulation.drive import DriveConfig, simulate_drive
from imekf.simulation.profiles import Profile

SPEED = Profile.ramp(0.1, 0.25, 0.0, 900.0)  # rpm
LOAD = Profile.steps(0.0, [(0.2, 5.0)])  # N m
ABSURD_EKF = EkfConfig(process_noise_speed_density=1e24)


def test_the_columns_cover_every_slot_of_the_log_once():
    slots = sorted(first + m for first, width in loop.LOG_COLUMNS for m in range(width))
    assert slots == list(range(loop.N_LOG))


def _inputs(motor, config, duration):
    """What simulate_drive hands the loop (its own set-up, without running it)."""
    captured = {}

    def capture(*args):
        captured["args"] = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
        raise StopIteration

    original = drive_module.loop.run_drive_logged
    drive_module.loop.run_drive_logged = capture
    try:
        with pytest.raises(StopIteration):
            simulate_drive(motor, config, SPEED, LOAD, duration)
    finally:
        drive_module.loop.run_drive_logged = original
    return captured["args"]


def _copy_state(args):
    out = []
    for a in args:
        if isinstance(a, np.ndarray):
            out.append(a.copy())
        elif hasattr(a, "_fields") and any(isinstance(v, np.ndarray) for v in a):
            out.append(type(a)(*(v.copy() if isinstance(v, np.ndarray) else v for v in a)))
        else:
            out.append(a)
    return out


@pytest.mark.parametrize("block_rows", [1, 7, 512, 4000])
@pytest.mark.parametrize("case", ["runs through", "diverges", "trips"])
def test_record_equals_the_loop_log_bit_for_bit(loaded_motor, block_rows, case):
    config = DriveConfig(seed=3)
    if case != "runs through":  # an absurd Q (as in test_drive.py): the run stops part-way
        config = config.with_changes(estimator={"ekf": ABSURD_EKF})
    if case == "diverges":  # without the protection: the filter fails
        config = config.with_changes(limits={"overcurrent_trip": 0.0, "overspeed_trip": 0.0})
    args = _inputs(loaded_motor, config, 0.3)
    k_start, k_stop = args[0], args[1]
    n = k_stop - k_start
    # the reference: one call of the loop over the whole run into a full log
    ref = _copy_state(args)
    log = np.zeros((n, loop.N_LOG))
    ref_status, ref_index = loop.run_drive(*ref[:12], log, ref[14])
    # the record, in blocks of block_rows
    new = _copy_state(args)
    block = np.zeros((min(n, block_rows), loop.N_LOG))
    record = np.full(n * loop.N_LOG, np.nan)
    status, index = loop.run_drive_logged(*new[:12], block, record, new[14])
    assert (status, index) == (ref_status, ref_index)
    if case != "runs through":
        assert status != 0 and 0 < index < n
        assert (status in (loop.TRIP_OVERCURRENT, loop.TRIP_OVERSPEED)) == (case == "trips")
    rows = n if status == 0 else index
    quantities = loop.record_quantities(record, rows)
    for (first, width), array in zip(loop.LOG_COLUMNS, quantities, strict=True):
        assert array.flags.c_contiguous and array.shape == ((rows, width) if width > 1
                                                            else (rows,))
        expected = log[:rows, first:first + width].reshape(array.shape)
        assert np.array_equal(array, expected, equal_nan=True)
    # the states the loop leaves behind are the same too
    for a, b in zip(ref[8:12], new[8:12], strict=True):
        if isinstance(a, np.ndarray):
            assert np.array_equal(a, b, equal_nan=True)


def test_result_arrays_are_the_record(loaded_motor):
    """DriveResult's arrays hold the log's columns (spot checks against the loop log)."""
    config = DriveConfig(seed=5)
    args = _inputs(loaded_motor, config, 0.2)
    n = args[1] - args[0]
    log = np.zeros((n, loop.N_LOG))
    loop.run_drive(*_copy_state(args)[:12], log, args[14])
    r = simulate_drive(loaded_motor, config, SPEED, LOAD, 0.2)
    assert np.array_equal(r.stator_current, log[:, loop.L_CURRENT:loop.L_CURRENT + 2])
    assert np.array_equal(r.estimated_flux, log[:, loop.L_ESTIMATE + 2:loop.L_ESTIMATE + 4])
    assert np.array_equal(r.covariance_diagonal,
                          log[:, loop.L_COVARIANCE:loop.L_COVARIANCE + 5])
    assert r.estimated_extras.shape == (n, 0)  # the paper's EKF: no extra state
    assert np.isnan(log[:, loop.L_EXTRAS:loop.L_EXTRAS + loop.N_LOGGED_EXTRAS]).all()
    assert np.array_equal(r.speed_rpm, loaded_motor.rpm_from_electrical(log[:, loop.L_SPEED]))
    assert np.array_equal(r.sampled_current,
                          log[:, loop.L_SAMPLED_CURRENT:loop.L_SAMPLED_CURRENT + 2])


def test_whole_run_noise_is_the_seeded_stream_and_kept_per_thread():
    first = drive_module._sensor_noise(11, 300, 0.02)
    assert np.array_equal(first, 0.02 * np.random.default_rng(11).standard_normal((300, 2)))
    assert drive_module._sensor_noise(11, 300, 0.02) is first  # drawn once
    assert not np.array_equal(drive_module._sensor_noise(12, 300, 0.02)[:5], first[:5])
    again = drive_module._sensor_noise(11, 300, 0.02)
    assert again is not first and np.array_equal(again, first)  # only the last is kept
    assert np.array_equal(drive_module._sensor_noise(11, 300, 0.03),
                          0.03 * np.random.default_rng(11).standard_normal((300, 2)))


def test_runs_sharing_a_seed_give_what_each_gives_alone(loaded_motor):
    """Run B after run A (same seed: B gets A's noise array) equals B in a fresh thread."""
    import threading

    config = DriveConfig(seed=9)
    simulate_drive(loaded_motor, config, SPEED, 0.0, 0.15)
    after = simulate_drive(loaded_motor, config, SPEED, LOAD, 0.15)
    alone = {}
    thread = threading.Thread(target=lambda: alone.setdefault(
        "r", simulate_drive(loaded_motor, config, SPEED, LOAD, 0.15)))
    thread.start()
    thread.join()
    assert np.array_equal(after.sampled_current, alone["r"].sampled_current)
    assert np.array_equal(after.estimated_flux, alone["r"].estimated_flux)


def test_the_noise_of_a_long_run_is_not_kept(monkeypatch):
    monkeypatch.setattr(drive_module, "NOISE_KEPT_PERIODS", 100)
    long = drive_module._sensor_noise(13, 101, 0.02)
    assert drive_module._sensor_noise(13, 101, 0.02) is not long
    short = drive_module._sensor_noise(13, 100, 0.02)
    assert drive_module._sensor_noise(13, 100, 0.02) is short
