"""drive_metrics on a synthetic run whose answers are computed by hand."""

import dataclasses
import math

import numpy as np
import pytest
from drive_results import made_result

from imekf.metrics.drive import drive_metrics, windows
from imekf.simulation.drive import DriveConfig, DriveResult

T = 1e-4  # s
N = 20_000  # 2 s
STEADY = 5_000  # the last 0.5 s
MOVING = 2_000  # the speed reference leaves zero at 0.2 s
F_FLUX = 10.0  # Hz, the flux's rotation
OFFSET_DEG = 2.0  # estimated minus true flux angle
SPIKE = 7_000  # one start-up sample with a large speed error


def synthetic_result() -> DriveResult:
    """A run built from formulas (every field not read by the metrics is zero).

    True flux 1 Wb rotating at 10 Hz; the estimate leads it by 2 degrees and its
    magnitude is 1.02 + 0.01 cos(2 pi 100 t) Wb (extremes on samples: the
    100 Hz period is 100 samples). True speed = reference + 3 rpm in the steady
    window; estimated minus true speed: 10 rpm in start-up (one sample -25),
    1.5 + 2 sin(2 pi 10 t) rpm in the steady window.
    """
    t = np.arange(N) * T
    theta = 2 * math.pi * F_FLUX * t
    true_flux = np.column_stack([np.cos(theta), np.sin(theta)])
    magnitude = 1.02 + 0.01 * np.cos(2 * math.pi * 100.0 * t)
    offset = math.radians(OFFSET_DEG)
    estimated_flux = magnitude[:, None] * np.column_stack([np.cos(theta + offset),
                                                          np.sin(theta + offset)])
    reference = np.where(np.arange(N) >= MOVING, 1000.0, 0.0)
    speed = reference + 3.0
    error = np.zeros(N)
    error[MOVING:N - STEADY] = 10.0
    error[SPIKE] = -25.0
    error[N - STEADY:] = 1.5 + 2.0 * np.sin(2 * math.pi * 10.0 * t[N - STEADY:])
    given = {"time": t, "rotor_flux": true_flux, "estimated_flux": estimated_flux,
             "speed_rpm": speed, "estimated_speed_rpm": speed + error,
             "speed_reference_rpm": reference, "config": DriveConfig(sample_period=T)}
    return made_result(N, given)


def test_windows():
    startup, steady = windows(synthetic_result(), 0.5)
    assert (startup.start, startup.stop) == (MOVING, N - STEADY)
    assert (steady.start, steady.stop) == (N - STEADY, N)


def test_drive_metrics_known_answers():
    m = drive_metrics(synthetic_result(), steady_window=0.5)
    # |psi_hat| from 1.01 to 1.03 about a mean of 1.02 (50 whole periods)
    assert m["flux_magnitude_ripple_percent"] == pytest.approx(100 * 0.02 / 1.02, rel=1e-9)
    assert m["flux_phase_shift_deg"] == pytest.approx(90.0, abs=1e-9)
    # |m e^{j delta} - 1|^2 = m^2 - 2 m cos(delta) + 1, mean m^2 = 1.02^2 + 0.01^2 / 2
    mean_square = 1.02**2 + 0.01**2 / 2 - 2 * 1.02 * math.cos(math.radians(OFFSET_DEG)) + 1
    assert m["flux_estimation_error_percent"] == pytest.approx(100 * math.sqrt(mean_square),
                                                               rel=1e-9)
    assert m["flux_magnitude_error_percent"] == pytest.approx(2.0, rel=1e-9)
    assert m["flux_angle_error_deg"] == pytest.approx(OFFSET_DEG, rel=1e-9)
    assert m["flux_angle_error_max_deg"] == pytest.approx(OFFSET_DEG, rel=1e-9)
    n_startup = N - STEADY - MOVING
    assert m["speed_error_rms_rpm_startup"] == pytest.approx(
        math.sqrt((100.0 * (n_startup - 1) + 625.0) / n_startup), rel=1e-12)
    assert m["speed_error_max_rpm_startup"] == pytest.approx(25.0, rel=1e-12)
    # 1.5 + 2 sin over 5 whole periods: mean 1.5, RMS sqrt(1.5^2 + 2^2 / 2), max 3.5
    assert m["speed_error_rms_rpm_steady"] == pytest.approx(math.sqrt(4.25), rel=1e-9)
    assert m["speed_error_max_rpm_steady"] == pytest.approx(3.5, rel=1e-9)
    assert m["speed_error_mean_rpm_steady"] == pytest.approx(1.5, rel=1e-9)
    assert m["steady_speed_rpm"] == pytest.approx(1003.0, rel=1e-12)
    assert m["speed_reference_rpm"] == 1000.0
    assert m["speed_tracking_error_rpm"] == pytest.approx(3.0, rel=1e-9)
    assert m["steady_flux_wb"] == pytest.approx(1.0, rel=1e-12)
    # the angle advances 2 pi 10 Hz over (STEADY - 1) T
    assert m["electrical_frequency_hz"] == pytest.approx(F_FLUX, rel=1e-9)


def test_phase_shift_of_a_negative_sequence_estimate_is_minus_90():
    """psi_beta leading instead of lagging (a mirrored estimate): -90 degrees."""
    result = synthetic_result()
    mirrored = result.estimated_flux * [1.0, -1.0]
    m = drive_metrics(dataclasses.replace(result, estimated_flux=mirrored), 0.5)
    assert m["flux_phase_shift_deg"] == pytest.approx(-90.0, abs=1e-6)


@pytest.mark.parametrize("estimator, sensorless, words", [
    ("mras", True, "load-step: motulator-2.2kw, sensorless (mras)"),
    ("ekf-rs-rr", True, "load-step: motulator-2.2kw, sensorless (ekf-rs-rr)"),
    ("ekf-rr", True, "load-step: motulator-2.2kw, speed-sensored (ekf-rr reads the measured "
                     "speed)"),
    ("current-model", True, "load-step: motulator-2.2kw, speed-sensored (current-model reads "
                            "the measured speed)"),
    ("ekf", False, "load-step: motulator-2.2kw, sensored (ekf estimating)"),
])
def test_figures_name_the_estimator_that_ran(tmp_path, monkeypatch, estimator, sensorless,
                                             words):
    from imekf.reports.drive_report import plot_flux_steady, plot_overview, plot_speed
    from imekf.reports.plotting import plt
    from imekf.reports.run_report import figure_title
    from imekf.scenarios.scenario_file import load_scenario

    base = synthetic_result()
    result = dataclasses.replace(base,
                                 config=base.config.with_changes(sensing={
                                     "sensorless": sensorless}, estimator={"name": estimator}))
    assert figure_title(load_scenario("load-step"), result) == words
    figures = {}
    close = plt.close
    for plot in (plot_speed, plot_flux_steady, plot_overview):
        monkeypatch.setattr(plt, "close", lambda fig, p=plot: (figures.__setitem__(p, fig),
                                                               close(fig)))
        plot(result, tmp_path / "f.png", title=words)

    def labels(plot):
        return [line.get_label() for ax in figures[plot].axes for line in ax.get_lines()]

    assert f"estimated ({estimator})" in labels(plot_speed)
    assert f"estimated psi_alpha ({estimator})" in labels(plot_flux_steady)
    assert f"estimated |psi_r| ({estimator})" in labels(plot_overview)
    for plot, fig in figures.items():
        assert fig.axes[0].get_title() == words, plot
        assert not any("EKF" in label for label in labels(plot)), plot


def test_a_run_that_never_moves_starts_up_at_its_first_sample():
    result = synthetic_result()
    still = dataclasses.replace(result, speed_reference_rpm=np.zeros(N))
    startup, steady = windows(still, 0.5)
    assert (startup.start, startup.stop) == (0, N - STEADY)


def test_the_phase_shift_of_a_slow_flux_is_measured_from_1_hz():
    """Above 0.5 Hz the shift is measured (here a 1 Hz flux); at standstill it is NaN."""
    t = np.arange(N) * T
    theta = 2 * math.pi * 1.0 * t
    flux = np.column_stack([np.cos(theta), np.sin(theta)])
    slow = dataclasses.replace(synthetic_result(), rotor_flux=flux, estimated_flux=flux)
    m = drive_metrics(slow, 0.5)
    assert m["electrical_frequency_hz"] == pytest.approx(1.0, rel=1e-9)
    assert math.isfinite(m["flux_phase_shift_deg"])
    still = dataclasses.replace(synthetic_result(), rotor_flux=np.tile([1.0, 0.0], (N, 1)),
                                estimated_flux=np.tile([1.0, 0.0], (N, 1)))
    assert math.isnan(drive_metrics(still, 0.5)["flux_phase_shift_deg"])


def test_the_start_up_begins_at_the_first_nonzero_reference_however_small():
    """The start-up window opens at the first sample whose speed reference is not zero
    (0.5 rpm here, from row 3000); a steady window longer than the run is all of it; the
    reported reference is the last sample's."""
    result = synthetic_result()
    reference = np.where(np.arange(N) >= 3000, 0.5, 0.0)
    reference[-1] = 0.75
    slow = dataclasses.replace(result, speed_reference_rpm=reference)
    startup, steady = windows(slow, 0.5)
    assert (startup.start, startup.stop) == (3000, N - STEADY)
    assert (steady.start, steady.stop) == (N - STEADY, N)
    assert windows(slow, 10.0)[1] == slice(0, N)
    assert drive_metrics(slow)["speed_reference_rpm"] == 0.75
