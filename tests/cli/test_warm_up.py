"""The build's warm-up (imekf.cli.warm_up) compiles the first commands' loops into the
folder it is given, in two processes at once, marks them warm (no first-run notice after)
and keeps nothing of other versions there."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from imekf import precompiled
from imekf.cli import warm_up


def test_the_processes_run_every_step_once():
    """The columns of PROCESSES hold every step once; the first starts with the run that
    compiles the shared part of the closed loop (the paper's EKF's), the second with the
    steps that need none of it."""
    columns = warm_up.PROCESSES
    assert sorted(label for column in columns for label in column) == sorted(warm_up.STEPS)
    assert len(columns) == 2 and columns[0][0] == "load-step, ekf"
    assert columns[1][:2] == ("CSV formatter", warm_up.RECORD_LOOP)
    assert list(warm_up.steps()) == list(warm_up.STEPS)


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"),
                    reason="no compiled code under NUMBA_DISABLE_JIT=1")
def test_the_warm_up_fills_and_marks_the_folder_it_is_given(tmp_path):
    # the suite's own cache gets these loops first (later tests use them), so that the
    # copy the warm-up starts from holds them and the test times loading, not compiling
    for step in warm_up.steps().values():
        step()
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
    *lines, last = done.stderr.splitlines()  # the two processes' lines, interleaved
    assert last.startswith("imekf warm-up: done in ") and " s and " in last
    assert sorted(line.split(" in ")[0] for line in lines) == sorted(
        f"imekf warm-up: {label}" for label in warm_up.STEPS)
    assert [p.name for p in base.iterdir()] == [present.name]
    assert sorted(p.name for p in (base / present.name / "warm").iterdir()) == [
        "drive-ekf", "drive-flux", "drive-sat", "drive-variants"]
    assert list((base / present.name / "imekf" / "simulation").glob("drive_loop.*.nbc"))
    assert list((base / present.name / "imekf" / "estimators").glob("ekf_kernel.run_sequence*"))
