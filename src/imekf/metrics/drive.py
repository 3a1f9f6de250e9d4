"""Metrics of a closed-loop run (from results only).

Windows: *steady* is the final ``steady_window`` seconds of the run; *start-up*
runs from the end of magnetising (the speed reference leaving zero) to the
start of the steady window. A scenario's further windows (``[[scenario.windows]]``,
one per segment of a multi-part profile, say) each get :func:`window_metrics`.
"""

from __future__ import annotations

import math

import numpy as np

from imekf.frames import angle_difference, polar
from imekf.simulation.drive import DriveResult


def _fundamental(signal: np.ndarray, time: np.ndarray, frequency: float) -> complex:
    """Complex amplitude of ``signal`` at ``frequency`` (Hz), by projection."""
    phasor = np.exp(-2j * math.pi * frequency * time)
    return complex(2.0 * np.mean((signal - np.mean(signal)) * phasor))


def windows(result: DriveResult, steady_window: float) -> tuple[slice, slice]:
    """(start-up, steady) index ranges of a run."""
    n = len(result.time)
    T = result.config.sample_period
    steady_start = max(0, n - int(round(steady_window / T)))
    moving = np.nonzero(np.abs(result.speed_reference_rpm[:steady_start]) > 0)[0]
    startup_start = int(moving[0]) if len(moving) else 0
    return slice(startup_start, steady_start), slice(steady_start, n)


def window_slice(result: DriveResult, start: float, stop: float) -> slice:
    """The samples k of the window [start, stop) (s): round(start / T) <= k < round(stop / T),
    within the run (empty where the run stopped before)."""
    n = len(result.time)
    T = result.config.sample_period
    return slice(min(n, int(round(start / T))), min(n, int(round(stop / T))))


WINDOW_METRICS = {
    "speed_error_rms_rpm": ("speed estimation error RMS", "rpm"),
    "speed_error_max_rpm": ("speed estimation error max |.|", "rpm"),
    "speed_error_mean_rpm": ("speed estimation error mean", "rpm"),
    "speed_rpm": ("speed (true) mean", "rpm"),
    "speed_tracking_error_rpm": ("true speed minus reference, mean", "rpm"),
    "flux_estimation_error_percent": ("flux estimation error (RMS vector / |psi|)", "%"),
    "flux_magnitude_error_percent": ("mean estimated / mean true |psi| - 1", "%"),
    "flux_angle_error_deg": ("flux angle error (RMS)", "deg"),
    "flux_angle_error_max_deg": ("flux angle error max |.|", "deg"),
    "flux_wb": ("true |psi_r| mean", "Wb"),
}
"""Label and unit of each of :func:`window_metrics`' numbers."""


def window_metrics(result: DriveResult, window: slice) -> dict[str, float]:
    """The estimation and tracking numbers of a run over one window of samples
    (:data:`WINDOW_METRICS`: speeds in rpm, the estimate minus the truth; flux errors
    against the true rotor flux); NaN for an empty window."""
    if window.stop <= window.start:
        return {key: float("nan") for key in WINDOW_METRICS}
    est = result.estimated_flux[window]
    true = result.rotor_flux[window]
    est_mag, est_angle = polar(est)
    true_mag, true_angle = polar(true)
    angle_error = np.degrees(angle_difference(est_angle, true_angle))
    error = result.speed_error_rpm[window]
    speed = result.speed_rpm[window]
    return {
        "speed_error_rms_rpm": float(np.sqrt(np.mean(error**2))),
        "speed_error_max_rpm": float(np.max(np.abs(error))),
        "speed_error_mean_rpm": float(np.mean(error)),
        "speed_rpm": float(np.mean(speed)),
        "speed_tracking_error_rpm": float(np.mean(speed
                                                  - result.speed_reference_rpm[window])),
        "flux_estimation_error_percent": float(
            100 * np.sqrt(np.mean(np.sum((est - true) ** 2, axis=1))) / np.mean(true_mag)
        ),
        "flux_magnitude_error_percent": float(100 * (np.mean(est_mag) / np.mean(true_mag) - 1)),
        "flux_angle_error_deg": float(np.sqrt(np.mean(angle_error**2))),
        "flux_angle_error_max_deg": float(np.max(np.abs(angle_error))),
        "flux_wb": float(np.mean(true_mag)),
    }


METRIC_LABELS = {
    "flux_magnitude_ripple_percent": ("flux magnitude ripple (peak-peak / mean)", "%"),
    "flux_phase_shift_deg": ("psi_alpha to psi_beta phase shift", "deg"),
    "flux_estimation_error_percent": ("flux estimation error (RMS vector / |psi|)", "%"),
    "flux_angle_error_deg": ("flux angle error (RMS)", "deg"),
    "speed_error_rms_rpm_startup": ("speed estimation error RMS, start-up", "rpm"),
    "speed_error_max_rpm_startup": ("speed estimation error max, start-up", "rpm"),
    "speed_error_rms_rpm_steady": ("speed estimation error RMS, steady state", "rpm"),
    "steady_speed_rpm": ("steady-state speed (true)", "rpm"),
}
"""Label and unit of the main :func:`drive_metrics`, in the order reports show them."""


def drive_metrics(result: DriveResult, steady_window: float = 0.5) -> dict[str, float]:
    """The numbers of a run (SI except where the name gives rpm, deg or percent).

    Keys
    ----
    flux_magnitude_ripple_percent
        Peak-to-peak of the estimated |psi_r| over its mean, steady window, %.
    flux_phase_shift_deg
        Phase of the estimated psi_beta's fundamental minus psi_alpha's, steady
        window (90 for a positive-sequence rotating flux), degrees.
    flux_estimation_error_percent
        RMS of |psi_est - psi_true| (vector) over the mean true |psi|, steady, %.
    flux_magnitude_error_percent
        Mean estimated over mean true |psi| minus one, steady, %.
    flux_angle_error_deg, flux_angle_error_max_deg
        RMS and maximum of the estimated minus true flux angle, steady, degrees.
    speed_error_rms_rpm_startup, speed_error_max_rpm_startup
        Estimated minus true speed during start-up, rpm.
    speed_error_rms_rpm_steady, speed_error_max_rpm_steady, speed_error_mean_rpm_steady
        Estimated minus true speed, steady window, rpm.
    steady_speed_rpm
        Mean true speed in the steady window, rpm.
    speed_reference_rpm
        Final speed reference, rpm.
    speed_tracking_error_rpm
        Mean true speed minus reference in the steady window, rpm.
    steady_flux_wb
        Mean true |psi_r| in the steady window, Wb.
    electrical_frequency_hz
        Stator (flux) frequency in the steady window, Hz.
    """
    startup, steady = windows(result, steady_window)
    t = result.time
    est = result.estimated_flux[steady]
    # magnitudes and angles of the steady window only (element by element the same
    # values as the DriveResult properties over the whole run, at a sixth of the work)
    est_mag, _ = polar(est)
    angle = np.unwrap(polar(result.rotor_flux[steady])[1])
    frequency = (angle[-1] - angle[0]) / (t[steady][-1] - t[steady][0]) / (2 * math.pi)
    if abs(frequency) > 0.5:
        a = _fundamental(est[:, 0], t[steady], frequency)
        b = _fundamental(est[:, 1], t[steady], frequency)
        # projecting on the rotation's own phasor, beta lags alpha by +90 degrees
        # in the direction of rotation, for either sign of the frequency
        shift = -math.degrees(np.angle(b / a))
    else:
        shift = float("nan")
    ss = window_metrics(result, steady)
    su = window_metrics(result, startup if startup.stop > startup.start else steady)
    return {
        "flux_magnitude_ripple_percent": float(100 * np.ptp(est_mag) / np.mean(est_mag)),
        "flux_phase_shift_deg": float(shift),
        **{key: ss[key] for key in ("flux_estimation_error_percent",
                                    "flux_magnitude_error_percent", "flux_angle_error_deg",
                                    "flux_angle_error_max_deg")},
        "speed_error_rms_rpm_startup": su["speed_error_rms_rpm"],
        "speed_error_max_rpm_startup": su["speed_error_max_rpm"],
        "speed_error_rms_rpm_steady": ss["speed_error_rms_rpm"],
        "speed_error_max_rpm_steady": ss["speed_error_max_rpm"],
        "speed_error_mean_rpm_steady": ss["speed_error_mean_rpm"],
        "steady_speed_rpm": ss["speed_rpm"],
        "speed_reference_rpm": float(result.speed_reference_rpm[-1]),
        "speed_tracking_error_rpm": ss["speed_tracking_error_rpm"],
        "steady_flux_wb": ss["flux_wb"],
        "electrical_frequency_hz": float(frequency),
    }
