"""Tuning on closed-loop scenarios through the sweep engine, validated on held-out ones."""

import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.metrics.drive import drive_metrics
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario
from imekf.sweep.execute import run_tasks
from imekf.sweep.runs import ChunkTask
from imekf.tune import Objective, ScenarioSource, tune_scenarios


@pytest.fixture(scope="module")
def scenarios():
    return {name: load_scenario(name).shortened(duration) for name, duration in
            (("low-speed", 1.0), ("reversal", 1.0), ("load-step", 1.6))}


def test_sweep_runs_take_ekf_settings(scenarios):
    scenario = scenarios["low-speed"]
    config = scenario.drive.estimator.ekf.with_changes(process_noise_speed_density=100.0,
                                             measurement_noise=4e-4)
    values = {"ekf.process_noise_speed_density": 100.0, "ekf.measurement_noise": 4e-4}
    metrics = ("speed_error_rms_rpm_steady",)
    rows = run_tasks([ChunkTask(scenario, None, metrics, 72.0,
                                ({"run": 0, "draw": 0}, {"run": 1, "draw": 0, **values}))],
                     workers=1)
    direct = drive_metrics(run_scenario(scenario.with_drive(estimator={"ekf": config})),
                           scenario.steady_window)
    assert rows[1]["speed_error_rms_rpm_steady"] == direct["speed_error_rms_rpm_steady"]
    assert rows[0]["speed_error_rms_rpm_steady"] != rows[1]["speed_error_rms_rpm_steady"]


@pytest.fixture(scope="module")
def source(scenarios):
    return ScenarioSource([scenarios["low-speed"], scenarios["reversal"]],
                          [scenarios["load-step"]], workers=2)


def tuned_tuning_rows(outcome):
    return [r for r in outcome.validation if r["setting"] == "tuned" and r["part"] == "tuning"]


def test_tune_and_validate_on_held_out_scenarios(source):
    outcome = tune_scenarios(source, Objective("speed_rms"), budget=16, population=8, seed=1,
                             nis_scaling=False)
    run = outcome.run
    assert len(run.history) == 2
    assert {(r["setting"], r["part"], r["scenario"]) for r in outcome.validation} == {
        (s, p, n) for s in ("default", "tuned")
        for p, names in (("tuning", ("low-speed", "reversal")), ("validation", ("load-step",)))
        for n in names}
    # the search's score (threads, through the sweep engine) is what a plain run gives
    tuned = tuned_tuning_rows(outcome)
    assert np.mean([r["objective"] for r in tuned]) == pytest.approx(run.best_value, rel=1e-12)


def test_nis_scaling_in_closed_loop(source):
    # scaling Q, R and P0 together leaves the filter's estimates equal to rounding; in
    # closed loop (ADC quantisation, PWM) such differences grow, so the runs are close
    # to, not equal to, the unscaled ones
    outcome = tune_scenarios(source, Objective("speed_rms"), budget=16, population=8, seed=1)
    tuned = tuned_tuning_rows(outcome)
    assert np.mean([r["objective"] for r in tuned]) == pytest.approx(outcome.run.best_value,
                                                                     rel=0.02)
    assert np.mean([r["mean_nis"] for r in tuned]) == pytest.approx(2.0, rel=0.02)


def test_refused_scenario_sets(scenarios):
    with pytest.raises(ParameterError, match="both tuned on and held out"):
        ScenarioSource([scenarios["low-speed"]], [scenarios["low-speed"]])
    other = scenarios["reversal"].with_drive(sample_period=2e-4)
    with pytest.raises(ParameterError, match="different sample periods"):
        ScenarioSource([scenarios["low-speed"]], [other])
    with pytest.raises(ParameterError, match="at least one"):
        ScenarioSource([scenarios["low-speed"]], [])


def test_a_generation_on_a_dask_cluster_scores_as_here(scenarios):
    import os

    if os.environ.get("CI") == "true":
        import distributed
    else:
        distributed = pytest.importorskip("distributed", reason="dask is not installed")
    source = ScenarioSource([scenarios["low-speed"]], [scenarios["reversal"]], workers=1)
    space = source.space()
    offsets = np.random.default_rng(1).uniform(-1, 1, (3, 7))
    here = source.score(offsets, space, Objective())
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = ScenarioSource(source.tuning, source.validation,
                                scheduler=cluster.scheduler_address)
        there = remote.score(offsets, space, Objective())
    assert np.array_equal(here, there)


def test_scenario_objectives_from_metrics():
    metrics = {"speed_error_rms_rpm_startup": 3.0, "speed_error_rms_rpm_steady": 1.0,
               "speed_error_max_rpm_startup": 9.0, "speed_error_max_rpm_steady": 4.0,
               "flux_angle_error_deg": 0.5}
    assert Objective("speed_rms").from_metrics(metrics) == 2.0
    assert Objective("speed_max").from_metrics(metrics) == 9.0
    assert Objective("weighted", (1.0, 0.5)).from_metrics(metrics) == 6.5
    assert Objective("flux_angle_rms").from_metrics(metrics) == 0.5
    assert ScenarioSource.row_value({"status": "failed", **metrics}, Objective()) > 1e5
    # a run that ran through scores its objective; one with a non-finite metric the
    # penalty of a filter that ran none of its rows (twice the divergence penalty)
    assert ScenarioSource.row_value({"status": "ok", **metrics}, Objective()) == 2.0
    broken = {"status": "ok", **metrics, "speed_error_rms_rpm_steady": float("nan")}
    assert ScenarioSource.row_value(broken, Objective()) == 2e5
    assert ScenarioSource.row_value({"status": "diverged", **metrics}, Objective()) == 2e5


def test_the_nis_is_scored_after_the_filters_convergence(source):
    """The NIS of a held-out scenario is the filter's over the last 90 % of its data: the
    start, where the filter converges from its initial state, is left out."""
    from imekf.estimators.ekf import run_ekf

    (row,) = source.evaluate(None, Objective())  # the held-out part by default
    scenario = source.validation[0]
    result = run_scenario(scenario, raise_on_divergence=False)
    filt = run_ekf(scenario.motor, result.applied_voltage, result.sampled_current,
                   scenario.drive.estimator.ekf.with_changes(sample_period=source.sample_period))
    nis = filt.nis
    start = len(nis) // 10
    assert row["mean_nis"] == pytest.approx(float(np.mean(nis[start:])), rel=1e-12)
    assert row["nis_above_95_share"] == pytest.approx(
        float(np.mean(nis[start:] > -2 * np.log(0.05))), rel=1e-12)
    assert row["log_likelihood_per_sample"] == pytest.approx(
        float(np.mean(filt.log_likelihood[start:])), rel=1e-12)
    metrics = drive_metrics(result, scenario.steady_window)
    assert row["speed_rms_rpm"] == pytest.approx(0.5 * (metrics["speed_error_rms_rpm_startup"]
                                                        + metrics["speed_error_rms_rpm_steady"]))
    assert row["speed_max_rpm"] == max(metrics["speed_error_max_rpm_startup"],
                                       metrics["speed_error_max_rpm_steady"])
    assert row["speed_mean_rpm"] == metrics["speed_error_mean_rpm_steady"]
    assert row["flux_angle_rms_deg"] == metrics["flux_angle_error_deg"]
    assert row["objective"] == row["speed_rms_rpm"]
    assert (row["part"], row["scenario"], row["status"]) == ("validation", "load-step", "ok")
    assert (row["from_s"], row["to_s"]) == (0.0, scenario.duration)
    # the skipped start is not like the rest (magnetising): leaving it in changes the score
    # by far more than the tolerance above
    assert abs(np.mean(nis) - np.mean(nis[start:])) > 1e-4 * np.mean(nis[start:])


def test_a_diverging_setting_is_reported_per_scenario_and_the_rest_still_run(source):
    """A setting whose filter blows up (a speed process noise of 1e300) diverges in every
    tuning scenario: each row says so (the runs go on to the next scenario), none has a
    score, and the NIS over them is NaN."""
    import math

    from imekf.estimators.ekf import EkfConfig

    bad = EkfConfig(process_noise_speed_density=1e300)
    rows = source.evaluate(bad, Objective(), "tuning")
    assert [r["scenario"] for r in rows] == ["low-speed", "reversal"]
    assert all(r["status"].startswith("diverged: ") and "objective" not in r for r in rows)
    assert math.isnan(source.nis_of(bad))


def test_a_filter_that_diverges_on_the_logged_data_has_no_nis(source, monkeypatch):
    """The drive ran through but the filter re-run on its logged data diverges: the run's
    scores stand and its NIS, NIS share and log-likelihood are NaN (not numbers)."""
    import math

    from imekf.errors import DivergenceError
    from imekf.tune import scenario_source

    def diverging(*args, **kwargs):
        raise DivergenceError("covariance not positive definite", 7, 7e-4)

    monkeypatch.setattr(scenario_source, "run_ekf", diverging)
    (row,) = source.evaluate(None, Objective())
    assert row["status"] == "ok" and math.isfinite(row["objective"])
    for key in ("mean_nis", "nis_above_95_share", "log_likelihood_per_sample"):
        assert isinstance(row[key], float) and math.isnan(row[key]), key
