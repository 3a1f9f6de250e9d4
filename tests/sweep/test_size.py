"""A study's size: estimated from its file, capped, the cap lifted by allow_large; draws of
a study run in part; scheduler addresses by form; folders a killed creation left."""

import numpy as np
import pytest
from study_data import STUDY, write_study

from imekf.errors import InputDataError, ParameterError
from imekf.sweep import load_study
from imekf.sweep.execute import ResultFolder, check_scheduler_address
from imekf.sweep.size import (
    MAX_STUDY_DISK_BYTES,
    MAX_STUDY_MEMORY_BYTES,
    MAX_STUDY_RUNS,
    check_size,
    estimate_size,
)
from imekf.sweep.study import Distribution, MonteCarlo

BIG = STUDY.replace("count = 2", f"count = {2 * MAX_STUDY_RUNS}")


def test_the_largest_measured_study_is_well_inside_the_caps():
    # the 58 x 58 x 3 = 10,092-run version of detuning-rr-lm (benchmarks/bench_sweep.py),
    # every closed-loop metric, 3-s runs at 10 kHz
    size = estimate_size(58 * 58 * 3, 3, 14, 30_000, 400_000, 2)
    assert size.runs < MAX_STUDY_RUNS / 5
    assert size.memory_bytes < MAX_STUDY_MEMORY_BYTES / 20
    assert size.disk_bytes < MAX_STUDY_DISK_BYTES / 20
    check_size(size, [("[axes] estimator.Rr", 58)], "x.toml", limited=False)


def test_the_widest_study_at_the_run_cap_is_inside_the_memory_and_disk_caps():
    size = estimate_size(MAX_STUDY_RUNS, 50, 14, 30_000, 400_000, 2)  # every axis, metric
    assert size.memory_bytes < MAX_STUDY_MEMORY_BYTES and size.disk_bytes < MAX_STUDY_DISK_BYTES


def test_a_study_over_the_cap_is_refused_before_its_runs_exist(tmp_path):
    path = write_study(tmp_path, BIG)
    with pytest.raises(InputDataError, match=r"\[monte_carlo\] count: the study's 1,200,000 "
                                             r"runs are more than MAX_STUDY_RUNS"):
        load_study(path)


def test_limit_under_the_cap_or_allow_large_lets_it_run(tmp_path):
    path = write_study(tmp_path, BIG)
    study = load_study(path, limit=5)
    assert study.size == 6 * 2 * MAX_STUDY_RUNS
    runs = study.runs(5)
    assert [r["run"] for r in runs] == [0, 1, 2, 3, 4]
    with pytest.raises(InputDataError, match="first 200,000 runs"):
        load_study(path, limit=2 * MAX_STUDY_RUNS)
    assert load_study(path, allow_large=True, limit=3).size == study.size


@pytest.mark.parametrize("dist", [Distribution("uniform", (-1.0, 2.0)),
                                  Distribution("normal", (0.0, 3.0)),
                                  Distribution("integers", (0, 1000)),
                                  Distribution("integers", (0, 2**40))])
def test_draws_of_the_first_runs_are_the_full_study_s(dist):
    mc = MonteCarlo(count=1001, seed=11, axes={"a": dist, "b": Distribution("normal", (1, 2))})
    full = mc.draws()
    for limit in (1, 7, 1000, 1001, 5000):
        part = mc.draws(limit)
        assert part == {k: v[:limit] for k, v in full.items()}


def test_skipping_large_counts_needs_no_memory_for_them():
    dist = Distribution("uniform", (0.0, 1.0))
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    dist.skip(rng_a, 3 * 2**20 + 5)
    rng_b.uniform(0.0, 1.0, 3 * 2**20 + 5)
    assert rng_a.uniform() == rng_b.uniform()


@pytest.mark.parametrize("address", ["tcp://10.0.0.5:8786", "tls://[::1]:8786",
                                     "ws://scheduler.example.org:80", "tcp://localhost:1",
                                     "inproc://10.0.0.1/4711/3", "ucx://node_1:13337"])
def test_scheduler_addresses_of_every_scheme_are_taken(address):
    assert check_scheduler_address(address) == address


@pytest.mark.parametrize("address", ["", "foo", "localhost:8786", "tcp://", "tcp://h:",
                                     "tcp://-h:1", "tcp://[::1]", "tcp://h:65536", None])
def test_scheduler_addresses_of_no_form_are_refused(address):
    with pytest.raises(ParameterError, match="SCHEME://HOST:PORT"):
        check_scheduler_address(address)


def test_a_creation_cut_short_is_started_anew_but_a_user_s_file_is_not(tmp_path):
    study = load_study(write_study(tmp_path))
    cut = tmp_path / "cut"
    (cut / "parts").mkdir(parents=True)
    (cut / "study.toml").write_text(STUDY)           # renamed before study.json was
    (cut / ".study.tmp-999999999-0123abcd.json").write_text("{")
    ResultFolder(cut, study, resume=True)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "study.toml").write_text(STUDY)          # someone's study file alone
    with pytest.raises(InputDataError, match="not empty and holds no study"):
        ResultFolder(mine, study, resume=True)


def test_estimate_size_is_the_documented_sum():
    """The figures of imekf.sweep.size by hand: per run 64 bytes a value of its inputs
    (axes + run, draw), 70 a value of its row, 24 a value in the tables, 150 its message;
    on disk every row twice at 10 bytes a value plus its message, and 400 bytes a column
    for each part (one part per 400,000 / steps runs, at least 4 per worker)."""
    runs, axes, metrics = 1000, 3, 5
    values = axes + metrics + 4
    size = estimate_size(runs, axes, metrics, steps_per_run=30_000, chunk_steps=400_000,
                         workers=2)
    per_run = (axes + 2) * 64 + values * 70 + values * 24 + 150
    assert size.runs == runs and size.memory_bytes == runs * per_run
    parts = -(-runs // (400_000 // 30_000))  # 13 runs a part
    assert size.disk_bytes == runs * 2 * (values * 10 + 150) + parts * values * 400
    # few runs: a part per run at most, and at least 4 per worker while runs allow
    few = estimate_size(6, axes, metrics, 30_000, 400_000, 2)
    assert few.disk_bytes == 6 * 2 * (values * 10 + 150) + 6 * values * 400
    long_runs = estimate_size(100, axes, metrics, 10**6, 400_000, 2)  # a part per run
    assert long_runs.disk_bytes == 100 * 2 * (values * 10 + 150) + 100 * values * 400
