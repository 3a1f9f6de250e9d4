"""The verdicts of `imekf compare` on rows whose answers are worked out by hand.

verdict: worst = max(steady RMS speed error, |true - reference|); ok if worst is
within min(1 % of rated, max(10 % of the reference, 0.2 % of rated)) and the
flux angle error RMS within 5 degrees; failed if worst > 5 % of rated or the
angle > 30 degrees or either is not finite; biased otherwise.
"""

import math

import numpy as np
import pytest

from imekf.control.config import ControllerConfig
from imekf.metrics.compare import verdict

RATED = 1500.0  # rpm: 1 % = 15, 5 % = 75, 0.2 % = 3


def row(rms, tracking=0.0, angle=1.0, reference=1000.0, diverged=False):
    return {"diverged": diverged, "speed_error_rms_rpm_steady": rms,
            "speed_tracking_error_rpm": tracking, "flux_angle_error_deg": angle,
            "speed_reference_rpm": reference}


@pytest.mark.parametrize("cell, expected", [
    (row(10.0), "ok"),  # 10 <= min(15, 100)
    (row(15.0), "ok"),  # on the limit
    (row(15.1), "biased"),
    (row(2.0, tracking=-16.0), "biased"),  # the true speed misses the reference
    (row(10.0, angle=5.0), "ok"),
    (row(10.0, angle=5.1), "biased"),
    (row(10.0, angle=30.1), "failed"),
    (row(75.0), "biased"),  # 5 % of rated: still biased
    (row(75.1), "failed"),
    (row(1.0, tracking=80.0), "failed"),
    # low speed: 50 rpm reference, ok within max(5, 3) = 5 rpm
    (row(4.9, reference=50.0), "ok"),
    (row(5.1, reference=50.0), "biased"),
    # 10 rpm reference: 10 % is 1 rpm, the floor of 0.2 % of rated (3 rpm) holds
    (row(2.9, reference=-10.0), "ok"),
    (row(3.1, reference=-10.0), "biased"),
    (row(math.nan), "failed"),
    (row(1.0, angle=math.inf), "failed"),
    (row(1.0, diverged=True), "diverged"),
])
def test_verdict_known_answers(cell, expected):
    assert verdict(cell, RATED) == expected


def test_a_tripped_run_fails_whatever_its_numbers():
    tripped = {**row(1.0), "tripped": True}
    assert verdict(row(1.0), RATED) == "ok" and verdict(tripped, RATED) == "failed"


@pytest.mark.parametrize("error, expected", [
    pytest.param([9.0, 5.0, 1.0, 0.5, -1.0, 0.0], 0.2, id="settles-at-the-third-sample"),
    pytest.param([9.0, 1.0, 3.0, 0.5, 1.0, -2.0], 0.3, id="leaves-once-more-then-settles"),
    pytest.param([1.0, 0.0, -1.0, 1.0, 0.0, 1.0], 0.0, id="never-out"),
    pytest.param([0.0, 0.0, 0.0, 0.0, 0.0, 7.0], math.nan, id="out-at-the-end"),
    pytest.param([3.0, 2.0, 2.0, 2.0, 2.0, 2.0], 0.1, id="band-edge-counts-as-in"),
    pytest.param([9.0, 0.0, 0.0, 0.0, 5.0, 0.0], 0.5, id="in-at-the-last-sample"),
])
def test_convergence_time_on_hand_made_traces(error, expected):
    from imekf.metrics.compare import convergence_time

    time = 0.1 * np.arange(len(error))
    got = convergence_time(time, np.array(error), band=2.0)
    if math.isnan(expected):
        assert math.isnan(got)
    else:
        assert got == pytest.approx(expected, abs=1e-12)


def test_sensored_estimators_are_kept_apart_in_the_table():
    from imekf.reports.compare_report import COLUMNS, csv_columns, markdown_table

    def row(estimator):
        cells = {key: 1.0 for key, _, _ in COLUMNS}
        return cells | {"scenario": "s", "estimator": estimator, "verdict": "ok",
                        "extra_error": "-", "diverged": False, "divergence_message": ""}

    rows = [row("ekf-rr"), row("ekf"), row("current-model"), row("mras")]
    sensorless, sensored = markdown_table(rows).split("\n\nSensored")
    assert sensorless.startswith("Sensorless:")
    assert "| ekf |" in sensorless and "| mras |" in sensorless
    assert "ekf-rr" not in sensorless and "current-model" not in sensorless
    assert sensored.startswith(": reads the measured speed (a reference, not comparable")
    assert "| ekf-rr |" in sensored and "| current-model |" in sensored
    assert csv_columns(rows)["sensored"] == [1, 0, 1, 0]
    # a row's own flag first (a folder's rows), the registry for a row without one
    rows[1]["sensored"] = True
    assert csv_columns(rows)["sensored"] == [1, 1, 1, 0]


def test_the_figure_puts_the_sensored_estimators_last_and_marks_them(tmp_path, monkeypatch):
    import dataclasses

    from test_drive_report import synthetic_result

    from imekf.reports.compare_report import plot_scenario
    from imekf.reports.plotting import plt
    from imekf.scenarios.scenario_file import load_scenario

    base = synthetic_result()
    results = {name: dataclasses.replace(base, config=base.config.with_changes(
        estimator={"name": name})) for name in ("current-model", "ekf", "ekf-rr", "mras")}
    figures = []
    close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig: (figures.append(fig), close(fig)))
    plot_scenario(load_scenario("load-step"), results, tmp_path / "s.png")
    titles = [ax.get_title(loc="left") for ax in figures[0].axes]
    assert titles == ["ekf  (sensorless)", "mras  (sensorless)",
                      "current-model  (sensored: reads the measured speed, not ranked with "
                      "the sensorless)",
                      "ekf-rr  (sensored: reads the measured speed, not ranked with the "
                      "sensorless)"]


def test_cell_metrics_of_a_run_made_from_formulas():
    """The comparison row of the synthetic run of test_drive_report.py (answers by hand):
    speed errors from the end of magnetising (0.2 s) to the end and in the last 0.5 s,
    the flux errors over the fluxed time, the shares of rated speed, the verdict."""
    import dataclasses

    from test_drive_report import MOVING, STEADY, N, T, synthetic_result

    from imekf.metrics.compare import cell_metrics
    from imekf.scenarios.scenario_file import load_scenario
    from imekf.simulation.drive import DriveConfig

    scenario = dataclasses.replace(load_scenario("load-step"), steady_window=0.5)
    rated = scenario.motor.rated.speed
    result = dataclasses.replace(synthetic_result(),
                                 config=DriveConfig(sample_period=T,
                                                    controller=ControllerConfig(flux_reference=0.9)))
    row = cell_metrics(scenario, "ekf", result)
    n_startup = N - STEADY - MOVING
    mean_square = ((n_startup - 1) * 100.0 + 625.0 + STEADY * 4.25) / (N - MOVING)
    assert row["speed_error_rms_rpm"] == pytest.approx(math.sqrt(mean_square), rel=1e-9)
    assert row["speed_error_max_rpm"] == 25.0
    assert row["speed_error_rms_percent"] == pytest.approx(100 * math.sqrt(mean_square)
                                                           / rated, rel=1e-9)
    assert row["speed_error_max_percent"] == pytest.approx(2500.0 / rated, rel=1e-12)
    assert row["speed_error_rms_rpm_steady"] == pytest.approx(math.sqrt(4.25), rel=1e-9)
    assert row["speed_error_mean_rpm_steady"] == pytest.approx(1.5, rel=1e-9)
    assert row["speed_tracking_error_rpm"] == pytest.approx(3.0, rel=1e-9)
    assert row["speed_reference_rpm"] == 1000.0
    assert row["flux_angle_error_deg"] == pytest.approx(2.0, rel=1e-9)
    # |psi_hat| - |psi| = 0.02 + 0.01 cos(2 pi 100 t) over whole periods: RMS sqrt(4.5e-4)
    assert row["flux_magnitude_error_percent"] == pytest.approx(100 * math.sqrt(4.5e-4),
                                                                rel=1e-9)
    assert row["convergence_time_s"] == 0.0  # the error never leaves 2 % of rated speed
    assert row["verdict"] == "ok" and row["extra_error"] == "-"
    assert (row["scenario"], row["estimator"], row["diverged"]) == ("load-step", "ekf", False)
    # a start-up error beyond the band: converged after its last sample out of it
    late = result.estimated_speed_rpm.copy()
    late[12_000] += 400.0
    row = cell_metrics(scenario, "ekf", dataclasses.replace(result, estimated_speed_rpm=late))
    assert row["convergence_time_s"] == pytest.approx(12_001 * T, rel=1e-12)
    assert row["speed_error_max_rpm"] == 410.0


def test_cell_metrics_of_a_run_cut_short_and_of_an_extra_state():
    """A run that diverged within its first samples has no numbers, and says so; a variant
    with an extra state (ekf-load) reports its final error against the truth."""
    import dataclasses

    import numpy as np
    from test_drive_report import T, synthetic_result

    from imekf.metrics.compare import cell_metrics
    from imekf.scenarios.scenario_file import load_scenario
    from imekf.simulation.drive import DriveConfig

    scenario = dataclasses.replace(load_scenario("load-step"), steady_window=0.5)
    result = dataclasses.replace(synthetic_result(),
                                 config=DriveConfig(sample_period=T,
                                                    controller=ControllerConfig(flux_reference=0.9)))
    short = {f.name: getattr(result, f.name)[:5] for f in dataclasses.fields(result)
             if isinstance(getattr(result, f.name), np.ndarray)}
    cut = dataclasses.replace(result, diverged_at=4, **short)
    row = cell_metrics(scenario, "ekf", cut)
    assert (row["verdict"], row["extra_error"], row["diverged"]) == ("diverged", "diverged",
                                                                   True)
    assert math.isnan(row["speed_error_rms_rpm"]) and math.isnan(row["convergence_time_s"])
    load = dataclasses.replace(result, estimated_extras=np.full((result.time.size, 1), 1.46),
                               config=result.config.with_changes(estimator={"name": "ekf-load"}))
    row = cell_metrics(scenario, "ekf-load", load)
    torque = scenario.motor.rated_torque
    assert row["extra_error"] == f"T_L 1.46 N m ({100 * 1.46 / torque:+.1f} % rated)"
    assert row["extra_states"]["load_torque"] == {
        "symbol": "T_L", "unit": "N m", "column": "load_torque_nm", "final": 1.46,
        "truth": 0.0, "error": pytest.approx(100 * 1.46 / torque), "error_unit": "% rated",
        "window_s": [pytest.approx(1.5), pytest.approx(1.9999)]}
    assert row["sensored"] is False and "extra_states" not in cell_metrics(scenario, "ekf",
                                                                           result)
    reads_speed = dataclasses.replace(result, config=result.config.with_changes(
        estimator={"name": "ekf-rr"}), estimated_extras=np.full((result.time.size, 1), 2.1))
    assert cell_metrics(scenario, "ekf-rr", reads_speed)["sensored"] is True


def _compare_run():
    import dataclasses

    from test_drive_report import T, synthetic_result

    from imekf.scenarios.scenario_file import load_scenario
    from imekf.simulation.drive import DriveConfig

    scenario = dataclasses.replace(load_scenario("load-step"), steady_window=0.5)
    result = dataclasses.replace(synthetic_result(),
                                 config=DriveConfig(sample_period=T,
                                                    controller=ControllerConfig(flux_reference=0.9)))
    return scenario, result


def test_flux_errors_count_only_the_fluxed_samples():
    """Flux errors over the samples after magnetising whose true |psi| is above half the
    reference (0.45 Wb of 0.9): a weak flux (0.3 Wb, 20 degrees off) and one exactly at
    half (0.45 Wb, 10 degrees off) are left out; 0.5 Wb (-4 degrees) and 1 Wb (2 degrees)
    count. The estimate is 1.02 x the true magnitude, so the magnitude error is 2 % of
    each sample's true |psi|, over the mean true |psi| of the counted samples."""
    import dataclasses

    from test_drive_report import MOVING, N

    from imekf.metrics.compare import cell_metrics

    scenario, result = _compare_run()
    magnitude = np.ones(N)
    offset = np.full(N, 2.0)
    segments = ((0.3, 20.0), (0.45, 10.0), (0.5, -4.0))
    for k, (m, deg) in enumerate(segments):
        rows = slice(MOVING + 2000 * k, MOVING + 2000 * (k + 1))
        magnitude[rows], offset[rows] = m, deg
    theta = 2 * math.pi * 10.0 * result.time
    theta[MOVING + 2000:MOVING + 4000] = 0.0  # on the alpha axis: |psi| is exactly 0.45
    true = magnitude[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])
    est_angle = theta + np.radians(offset)
    estimated = 1.02 * magnitude[:, None] * np.column_stack([np.cos(est_angle),
                                                            np.sin(est_angle)])
    run = dataclasses.replace(result, rotor_flux=true, estimated_flux=estimated)
    row = cell_metrics(scenario, "ekf", run)
    counted = np.zeros(N, dtype=bool)
    counted[MOVING + 4000:] = True  # the 0.5 Wb segment and the 1 Wb rest
    n_half, n_one = 2000, counted.sum() - 2000
    assert row["flux_angle_error_deg"] == pytest.approx(
        math.sqrt((n_half * 16.0 + n_one * 4.0) / (n_half + n_one)), rel=1e-9)
    mean_true = (n_half * 0.5 + n_one * 1.0) / (n_half + n_one)
    rms_error = math.sqrt((n_half * 0.01**2 + n_one * 0.02**2) / (n_half + n_one))
    assert row["flux_magnitude_error_percent"] == pytest.approx(100 * rms_error / mean_true,
                                                                rel=1e-9)


def test_flux_errors_of_a_run_that_never_fluxes_are_over_all_its_samples():
    """No sample above half the reference: the flux errors are over every sample after
    magnetising (here 0.2 Wb, 3 degrees off, estimate 1.1 x: 10 %)."""
    import dataclasses

    from imekf.metrics.compare import cell_metrics

    scenario, result = _compare_run()
    theta = 2 * math.pi * 10.0 * result.time
    true = 0.2 * np.column_stack([np.cos(theta), np.sin(theta)])
    est = theta + math.radians(3.0)
    estimated = 0.22 * np.column_stack([np.cos(est), np.sin(est)])
    row = cell_metrics(scenario, "ekf", dataclasses.replace(result, rotor_flux=true,
                                                            estimated_flux=estimated))
    assert row["flux_angle_error_deg"] == pytest.approx(3.0, rel=1e-9)
    assert row["flux_magnitude_error_percent"] == pytest.approx(10.0, rel=1e-9)


def test_the_steady_window_of_a_short_run_is_its_second_half():
    """A run of 6007 samples (0.6006 s) with a 0.5 s steady window: the window is half the
    run's duration, round(0.3003 s / 0.1 ms) = 3003 samples, rows 3004 to 6006. A steady
    error of 1 rpm there and 50 rpm before (row 3003 included) tells which rows count."""
    import dataclasses

    from imekf.metrics.compare import cell_metrics

    scenario, result = _compare_run()
    n = 6007
    short = {f.name: getattr(result, f.name)[:n] for f in dataclasses.fields(result)
             if isinstance(getattr(result, f.name), np.ndarray)}
    run = dataclasses.replace(result, **short)
    error = np.where(np.arange(n) >= 3004, 1.0, 50.0)
    run = dataclasses.replace(run, estimated_speed_rpm=run.speed_rpm + error)
    row = cell_metrics(scenario, "ekf", run)
    assert row["speed_error_rms_rpm_steady"] == pytest.approx(1.0, rel=1e-12)
    assert row["speed_error_mean_rpm_steady"] == pytest.approx(1.0, rel=1e-12)


def test_the_row_names_what_stopped_the_run():
    """divergence_message: the run's divergence message, else its fault (a trip), else
    empty."""
    import dataclasses

    from imekf.metrics.compare import cell_metrics

    scenario, result = _compare_run()
    diverged = dataclasses.replace(result, diverged_at=result.time.size,
                                   divergence_message="EKF covariance not finite at row 7")
    assert cell_metrics(scenario, "ekf", diverged)["divergence_message"] == (
        "EKF covariance not finite at row 7")
    tripped = dataclasses.replace(result, diverged_at=result.time.size,
                                  fault="overcurrent at row 9")
    row = cell_metrics(scenario, "ekf", tripped)
    assert row["divergence_message"] == "overcurrent at row 9" and row["tripped"] is True
    row = cell_metrics(scenario, "ekf", result)
    assert row["divergence_message"] == "" and row["tripped"] is False


def test_the_table_shows_every_number_of_a_cell():
    """The table's number columns are the cell's numbers (imekf.metrics.compare), no more,
    no fewer: a metric added to one and not the other is caught."""
    from imekf.metrics.compare import CELL_NUMBERS
    from imekf.reports.compare_report import COLUMNS

    shown = [key for key, _, fmt in COLUMNS if fmt != "{}"]
    assert sorted(shown) == sorted(CELL_NUMBERS)
