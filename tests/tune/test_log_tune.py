"""Tuning on a closed-loop drive log: better than the defaults on data the search did not
see, consistent after the NIS scaling, and the written file is the tuned filter."""

import numpy as np
import pytest

from imekf.errors import InputDataError
from imekf.estimators.config_file import read_ekf_config
from imekf.estimators.ekf import EkfConfig, run_ekf
from imekf.reports.tune_output import write_outputs
from imekf.tune import LogSource, Objective, scaled, tune_log


def test_joint_scaling_keeps_the_estimates_and_scales_the_nis(log_source):
    s = log_source
    config = EkfConfig(sample_period=1e-4)
    a = run_ekf(s.motor, s.voltage, s.current, config)
    b = run_ekf(s.motor, s.voltage, s.current, scaled(config, 7.0))
    assert np.allclose(b.speed_rpm, a.speed_rpm, rtol=0, atol=1e-7 * np.abs(a.speed_rpm).max())
    assert np.allclose(b.nis, a.nis / 7.0, rtol=1e-6, atol=1e-12)


def test_a_generation_scores_as_the_single_filters(log_source):
    s = log_source
    space = s.space()
    offsets = np.random.default_rng(0).uniform(-1, 1, (8, 7))
    values = s.score(offsets, space, Objective())
    for k in (0, 5):
        config = space.config(offsets[k])
        result = run_ekf(s.motor, s.voltage[:s.split], s.current[:s.split], config)
        rows = s.tuning_rows
        error = result.speed_rpm[rows] - s.measured_speed_rpm[rows]
        assert values[k] == pytest.approx(np.sqrt(np.mean(error**2)), rel=1e-9)


@pytest.mark.parametrize("count", [1, 3, 11])
def test_a_generation_of_any_size_scores_in_the_lanes(log_source, monkeypatch, count):
    """Candidates are padded to whole groups of SIMD lanes (the per-filter loop is never
    compiled for tune), and each scores as it does in a full group."""
    from imekf.estimators import batch
    from imekf.estimators.batch_lanes import LANES
    from imekf.tune import log_source as module

    sizes = []
    real = batch.run_ekf_batch

    def counted(*args, **kwargs):
        sizes.append(len(kwargs["process_noise"]))
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "run_ekf_batch", counted)
    s = log_source
    space = s.space()
    offsets = np.random.default_rng(1).uniform(-1, 1, (16, 7))
    full = s.score(offsets, space, Objective())
    part = s.score(offsets[:count], space, Objective())
    assert part.shape == (count,) and sizes[-1] % LANES == 0 and sizes[-1] >= count
    np.testing.assert_array_equal(part, full[:count])


def test_candidates_scored_one_by_one_score_as_in_the_lanes(log_source, monkeypatch):
    """lanes=False (tune while the batch is not compiled) runs each candidate through
    run_ekf, never the batch, and gives the lanes' scores to rounding; a candidate that
    diverges scores the penalty of the rows it left, as in the lanes (NaN speed from the
    failing sample on); tune_log asks a callable before each generation."""
    from imekf.errors import DivergenceError
    from imekf.tune import log_source as module
    from imekf.tune.objective import penalised

    s = log_source
    space = s.space()
    offsets = np.random.default_rng(2).uniform(-1, 1, (8, 7))
    offsets[3] = space.upper  # the box's corner
    lanes = s.score(offsets, space, Objective())
    monkeypatch.setattr(module, "run_ekf_batch", None)  # not called
    alone = s.score(offsets, space, Objective(), lanes=False)
    np.testing.assert_allclose(alone, lanes, rtol=1e-9)
    rows = s.tuning_rows

    def diverging(*args, **kwargs):
        raise DivergenceError("EKF diverged", sample_index=rows.start + 100)

    monkeypatch.setattr(module, "run_ekf", diverging)
    unfinished = (rows.stop - rows.start - 100) / (rows.stop - rows.start)
    np.testing.assert_allclose(s.score(offsets[:1], space, Objective(), lanes=False),
                               [penalised(unfinished)])
    monkeypatch.undo()
    asked = []
    outcome = tune_log(s, budget=24, population=8,
                       lanes=lambda: asked.append(1) is not None)  # False: one by one
    assert len(asked) == 1 + 3 and outcome.run.evaluations == 24


def test_the_held_out_rows_are_not_the_tuning_rows(log_source):
    """A change of the measured speed in one part changes that part's score only, and
    each part is scored on its own rows after its own convergence skip."""
    from dataclasses import replace

    s = log_source
    config = EkfConfig(sample_period=1e-4)
    base = {r["part"]: r for r in s.evaluate(config, Objective())}
    n, split = s.n_rows, s.split
    assert split == round(0.7 * n)
    for part, rows in (("tuning", slice(0, split)), ("validation", slice(split, n))):
        speed = s.measured_speed_rpm.copy()
        speed[rows] += 500.0
        moved = {r["part"]: r for r in replace(s, measured_speed_rpm=speed).evaluate(
            config, Objective())}
        other = "validation" if part == "tuning" else "tuning"
        assert moved[other]["objective"] == base[other]["objective"]
        assert moved[part]["speed_mean_rpm"] == pytest.approx(
            base[part]["speed_mean_rpm"] - 500.0, abs=1e-6)
    tuning, held = base["tuning"], base["validation"]
    skip = lambda rows: int(np.ceil(0.1 * rows))  # noqa: E731
    assert tuning["from_s"] == pytest.approx(skip(split) * 1e-4)
    assert tuning["to_s"] == pytest.approx(split * 1e-4)
    assert held["from_s"] == pytest.approx((split + skip(n - split)) * 1e-4)
    assert held["to_s"] == pytest.approx(n * 1e-4)


@pytest.fixture(scope="module")
def outcome(log_source):
    return tune_log(log_source, budget=16 * 12, population=16, seed=1)


def test_tuned_beats_the_defaults_on_the_held_out_part(outcome):
    run = outcome.run
    assert run.improved and run.best_value < run.base_value
    tuned, default = outcome.row("tuned"), outcome.row("default")
    assert tuned["speed_rms_rpm"] < default["speed_rms_rpm"]
    # the search's own numbers agree with a plain run of the written settings
    assert outcome.row("tuned", "tuning")["objective"] == pytest.approx(run.best_value,
                                                                        rel=1e-6)
    # consistent on the tuning part after the scaling, and not far off on the held-out part
    assert outcome.row("tuned", "tuning")["mean_nis"] == pytest.approx(2.0, rel=1e-6)
    assert 1.0 < tuned["mean_nis"] < 4.0


def test_written_file_is_the_tuned_filter(outcome, tmp_path):
    paths = write_outputs(tmp_path / "out", config=outcome.tuned_config, header="test",
                          per_second=outcome.per_second, validation=outcome.validation,
                          history=outcome.run.history, base_value=outcome.run.base_value,
                          objective_label="speed_rms", summary={"ok": True})
    assert read_ekf_config(paths["ekf.toml"]) == outcome.tuned_config
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(
        ["ekf.toml", "validation.csv", "history.csv", "convergence.png", "summary.json"])


def test_too_short_a_log_is_refused(log_source):
    s = log_source
    with pytest.raises(InputDataError, match="too few"):
        LogSource(s.motor, s.voltage[:200], s.current[:200], s.measured_speed_rpm[:200], 1e-4,
                  source="short.csv")


def test_each_part_is_scored_as_numpy_scores_the_filter_run(log_source):
    """Every number of a validation row, from one filter run over the whole log: speed
    error RMS, max and mean, mean NIS, the share of NIS above the chi-square 95 % point
    with 2 degrees of freedom (-2 ln 0.05) and the mean log-likelihood."""
    import math

    s = log_source
    config = EkfConfig(sample_period=1e-4, measurement_noise=5e-4)
    rows = {r["part"]: r for r in s.evaluate(config, Objective("speed_max"))}
    result = run_ekf(s.motor, s.voltage, s.current, config)
    n, split = s.n_rows, s.split
    for part, start, stop in (("tuning", 0, split), ("validation", split, n)):
        scored = slice(start + math.ceil(0.1 * (stop - start)), stop)
        error = result.speed_rpm[scored] - s.measured_speed_rpm[scored]
        nis = result.nis[scored]
        row = rows[part]
        assert row["status"] == "ok"
        assert row["speed_rms_rpm"] == pytest.approx(np.sqrt(np.mean(error**2)), rel=1e-12)
        assert row["speed_max_rpm"] == pytest.approx(np.max(np.abs(error)), rel=1e-12)
        assert row["objective"] == row["speed_max_rpm"]
        assert row["speed_mean_rpm"] == pytest.approx(np.mean(error), rel=1e-12)
        assert row["mean_nis"] == pytest.approx(np.mean(nis), rel=1e-12)
        share = np.mean(nis > -2 * math.log(0.05))
        assert row["nis_above_95_share"] == pytest.approx(share, rel=1e-12)
        assert 0.0 < share < 1.0
        assert row["log_likelihood_per_sample"] == pytest.approx(
            np.mean(result.log_likelihood[scored]), rel=1e-12)


def test_the_space_is_around_the_given_base_at_the_logs_period(log_source):
    from dataclasses import replace

    base = EkfConfig(measurement_noise=1e-3)
    space = log_source.space(base, decades_noise=2.0, decades_p0=1.0)
    assert space.base == base and space.sample_period == 1e-4
    assert (space.decades_noise, space.decades_p0) == (2.0, 1.0)
    assert log_source.space().base == EkfConfig()
    slow = replace(log_source, sample_period=2e-4)
    assert slow.space().sample_period == 2e-4
