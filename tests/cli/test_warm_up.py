"""The build's warm-up (imekf.cli.warm_up) compiles the first commands' drive runs into
the folder it is given, marks them warm (no first-run notice after) and keeps nothing
of other versions there."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from imekf import precompiled
from imekf.cli import warm_up
from imekf.cli.first_run import WARM_UP_ROWS
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"),
                    reason="no compiled code under NUMBA_DISABLE_JIT=1")
def test_the_warm_up_fills_and_marks_the_folder_it_is_given(tmp_path):
    # the suite's own cache gets these loops first (later tests use them), so that the
    # copy the warm-up starts from holds them and the test times loading, not compiling
    for name, estimator in warm_up.RUNS:
        scenario = load_scenario(name)
        if estimator is not None:
            scenario = scenario.with_drive(estimator={"name": estimator})
        run_scenario(scenario.shortened(WARM_UP_ROWS * scenario.drive.sample_period),
                     raise_on_divergence=False)
    present = precompiled.compiled_folder()
    base = tmp_path / "compiled"
    shutil.copytree(present, base / present.name,
                    ignore=shutil.ignore_patterns("warm", "*.so", "*.failed", ".build-*"))
    (base / "compiled-0123456789abcdef" / "warm").mkdir(parents=True)
    env = {key: value for key, value in os.environ.items()
           if not key.startswith(("NUMBA_", "IMEKF_"))}
    done = subprocess.run([sys.executable, "-m", "imekf.cli.warm_up", str(base)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    assert [line.split(" in ")[0] for line in lines] == [
        "imekf warm-up: CSV formatter", "imekf warm-up: load-step, ekf",
        "imekf warm-up: load-step, mras", "imekf warm-up: paper-startup, ekf"]
    assert [p.name for p in base.iterdir()] == [present.name]
    assert sorted(p.name for p in (base / present.name / "warm").iterdir()) == [
        "drive-ekf", "drive-flux"]
    assert list((base / present.name / "imekf" / "simulation").glob("drive_loop.*.nbc"))
