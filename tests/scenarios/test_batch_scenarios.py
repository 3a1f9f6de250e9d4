"""Parallel runs give the same numbers as one at a time, in the order given."""

import numpy as np

from imekf.scenarios.batch import run_scenarios
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario


def test_parallel_runs_equal_serial_runs():
    base = load_scenario("load-step").shortened(0.6)
    runs = [base.with_drive(seed=k) for k in range(3)] + [base.with_drive(estimator={
        "name": "mras"})]
    seen = []
    parallel = run_scenarios(runs, workers=2, progress=seen.append)
    for scenario, result in zip(runs, parallel, strict=True):
        serial = run_scenario(scenario)
        np.testing.assert_array_equal(result.estimated_speed_rpm, serial.estimated_speed_rpm)
    assert seen[-1] == 1.0 and len(seen) == len(runs)
    assert not np.array_equal(parallel[0].sampled_current, parallel[1].sampled_current)
