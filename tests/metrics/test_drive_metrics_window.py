"""drive_metrics computes magnitudes and angles over the steady window only: it must
give exactly (bit for bit) what the same formulas give over the whole run's arrays
(the DriveResult properties, then the window), the way it computed them before."""

import math

import numpy as np
import pytest

from imekf.metrics.drive import _fundamental, drive_metrics, windows
from imekf.simulation.drive import DriveConfig, simulate_drive
from imekf.simulation.profiles import Profile


def whole_run_metrics(result, steady_window):
    """The reference: every quantity from the whole-run properties, then windowed."""
    startup, steady = windows(result, steady_window)
    t = result.time
    est = result.estimated_flux[steady]
    true = result.rotor_flux[steady]
    est_mag = result.estimated_flux_magnitude[steady]
    true_mag = result.flux_magnitude[steady]
    angle = np.unwrap(result.flux_angle[steady])
    frequency = (angle[-1] - angle[0]) / (t[steady][-1] - t[steady][0]) / (2 * math.pi)
    if abs(frequency) > 0.5:
        a = _fundamental(est[:, 0], t[steady], frequency)
        b = _fundamental(est[:, 1], t[steady], frequency)
        shift = -math.degrees(np.angle(b / a))
    else:
        shift = float("nan")
    angle_error = np.degrees(result.flux_angle_error[steady])
    ss = result.speed_error_rpm[steady]
    return {
        "flux_magnitude_ripple_percent": float(100 * np.ptp(est_mag) / np.mean(est_mag)),
        "flux_phase_shift_deg": float(shift),
        "flux_estimation_error_percent": float(
            100 * np.sqrt(np.mean(np.sum((est - true) ** 2, axis=1))) / np.mean(true_mag)),
        "flux_magnitude_error_percent": float(100 * (np.mean(est_mag) / np.mean(true_mag) - 1)),
        "flux_angle_error_deg": float(np.sqrt(np.mean(angle_error**2))),
        "flux_angle_error_max_deg": float(np.max(np.abs(angle_error))),
        "speed_error_rms_rpm_steady": float(np.sqrt(np.mean(ss**2))),
        "steady_flux_wb": float(np.mean(true_mag)),
        "electrical_frequency_hz": float(frequency),
    }


@pytest.mark.parametrize("speed, seed", [(900.0, 1), (-1300.0, 2), (0.0, 3)])
def test_window_metrics_equal_the_whole_run_formulas(loaded_motor, speed, seed):
    result = simulate_drive(loaded_motor, DriveConfig(seed=seed),
                            Profile.ramp(0.4, 0.6, 0.0, speed), 4.0, 0.9)
    got = drive_metrics(result, 0.3)
    for name, value in whole_run_metrics(result, 0.3).items():
        assert got[name] == value or (math.isnan(value) and math.isnan(got[name])), name
