"""The CMA-ES search: finds a known minimum, seeded, stops on budget, time, Ctrl-C."""

import time

import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.tune import SearchSpace, search

TARGET = np.array([1.0, -0.5, 2.0, 0.3, 0.0, -1.0, 0.5])


def bowl(x):
    return np.sum((np.atleast_2d(x) - TARGET) ** 2, axis=1) + 1.0


def test_finds_the_minimum_inside_the_box():
    seen = []  # every candidate and its value, as the search scored them

    def recorded(x):
        values = bowl(x)
        seen.extend(zip(np.atleast_2d(x).tolist(), values.tolist(), strict=True))
        return values

    run = search(recorded, SearchSpace(), budget=1600, population=16, seed=3)
    assert run.best_value == pytest.approx(1.0, abs=1e-6)
    assert run.best_offsets == pytest.approx(TARGET, abs=1e-3)
    assert run.base_value == pytest.approx(bowl(np.zeros(7))[0])
    # the reported best is the best setting scored (the base, zeros, scored first), and
    # its value is that setting's
    candidates = seen[1:]
    assert run.best_value == min(v for _, v in seen)
    assert bowl(run.best_offsets)[0] == pytest.approx(run.best_value, rel=1e-12)
    # each generation's row: its own best and median, and the best of all so far
    for k, row in enumerate(run.history):
        generation = [v for _, v in candidates[16 * k:16 * (k + 1)]]
        assert row["best"] == min(generation)
        assert row["median"] == pytest.approx(float(np.median(generation)))
        assert row["best_so_far"] == min(v for _, v in seen[:1 + 16 * (k + 1)])
        assert row["evaluations"] == 16 * (k + 1)


def test_minimum_outside_the_box_stops_at_the_bound():
    run = search(lambda x: np.sum((np.atleast_2d(x) - 10.0) ** 2, axis=1),
                 SearchSpace(decades_noise=1.0, decades_p0=0.5), budget=800, population=16)
    assert run.best_offsets == pytest.approx([1.0] * 4 + [0.5] * 3, abs=1e-2)


def test_seeded_and_budgeted():
    a = search(bowl, SearchSpace(), budget=100, population=8, seed=5)
    b = search(bowl, SearchSpace(), budget=100, population=8, seed=5)
    c = search(bowl, SearchSpace(), budget=100, population=8, seed=6)
    assert a.evaluations == 96 and len(a.history) == 12 and a.stop_reason == "budget"
    assert np.array_equal(a.best_offsets, b.best_offsets)
    assert not np.array_equal(a.best_offsets, c.best_offsets)


def test_time_limit():
    def slow(x):
        time.sleep(0.05)
        return bowl(x)

    run = search(slow, SearchSpace(), budget=10_000, population=8, time_limit=0.5)
    assert run.stop_reason == "time-limit"
    assert run.wall_seconds < 0.5 + 0.2 and 3 <= len(run.history) <= 10


def test_ctrl_c_keeps_the_best_so_far():
    calls = []

    def interrupted(x):
        calls.append(1)
        if len(calls) == 6:  # the base, then 4 generations, then Ctrl-C
            raise KeyboardInterrupt
        return bowl(x)

    run = search(interrupted, SearchSpace(), budget=1000, population=8, seed=2)
    assert run.stopped_early and len(run.history) == 4 and run.evaluations == 32
    assert run.best_value == min(r["best"] for r in run.history) < run.base_value


@pytest.mark.parametrize("kwargs, match", [
    ({"budget": 0}, "--budget"), ({"budget": 7, "population": 8}, "less than one generation"),
    ({"population": 2}, "--population"), ({"time_limit": 0.0}, "--time-limit"),
    ({"seed": 0}, "--seed"),
])
def test_refused_settings(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        search(bowl, SearchSpace(), **kwargs)


def test_a_search_that_converges_says_why():
    """A smooth bowl inside the box: CMA-ES's own tests stop it long before the budget, and
    the stop reason names them; the best is the bowl's bottom."""
    space = SearchSpace(sample_period=1e-4)
    target = np.full(7, 0.3)
    run = search(lambda x: np.sum((np.atleast_2d(x) - target) ** 2, axis=1), space,
                 budget=100_000, population=8, seed=3)
    assert run.evaluations < 100_000 and run.stop_reason not in ("budget", "time-limit")
    assert all(name.startswith("tol") for name in run.stop_reason.split(","))
    np.testing.assert_allclose(run.best_offsets, target, atol=1e-3)


def test_the_history_counts_generations_and_time():
    """One row per generation, numbered from 1, its evaluations a population each, its
    elapsed time growing and within the search's; SIGTERM (Terminated) is its own reason."""
    from imekf.errors import Terminated

    space = SearchSpace(sample_period=1e-4)
    run = search(bowl, space, budget=40, population=8, seed=2)
    assert [r["generation"] for r in run.history] == [1, 2, 3, 4, 5]
    assert [r["evaluations"] for r in run.history] == [8, 16, 24, 32, 40]
    elapsed = [r["elapsed_s"] for r in run.history]
    assert elapsed == sorted(elapsed) and 0 < elapsed[-1] <= run.wall_seconds
    calls = []

    def terminated(x):
        calls.append(1)
        if len(calls) == 3:
            raise Terminated
        return bowl(x)

    stopped = search(terminated, space, budget=80, population=8, seed=2)
    assert stopped.stop_reason == "terminated" and stopped.stopped_early
    assert len(stopped.history) == 1
