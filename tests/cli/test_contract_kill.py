"""Interrupted runs: SIGTERM and SIGINT during the write of a large output leave no
temporary file and the previous output intact; SIGKILL's leftover is swept at the
next write. The CLI runs as a subprocess (signals are what a user or a batch
system sends)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from contract_check import error_lines

from imekf.io.tables import write_table

ROWS = 200_000  # about 40 MB of estimates as CSV: the write takes a while


@pytest.fixture(scope="module")
def big_log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("kill")
    t = np.arange(ROWS) * 1e-4
    w = 2 * np.pi * 48.0
    write_table(folder / "log.parquet", {
        "t": t, "u_alpha": 300 * np.cos(w * t), "u_beta": 300 * np.sin(w * t),
        "i_alpha": 4 * np.cos(w * t - 0.5), "i_beta": 4 * np.sin(w * t - 0.5)})
    return folder / "log.parquet"


def temporaries(folder) -> list[str]:
    return sorted(name for name in os.listdir(folder) if ".tmp-" in name)


def start(log, out) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "imekf.cli.main", "estimate", str(log), "--motor",
         "motulator-2.2kw", "--out", str(out), "--no-progress"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        # a shell's background job inherits SIGINT ignored, and Python then keeps it so
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def signal_during_write(process, folder, signum, timeout=120.0) -> None:
    """Send ``signum`` as soon as the output's temporary file exists (the write has begun)."""
    deadline = time.monotonic() + timeout
    while not temporaries(folder):
        if process.poll() is not None:
            pytest.fail(f"the run ended before its write began: {process.stderr.read()}")
        if time.monotonic() > deadline:
            process.kill()
            pytest.fail("the write did not begin in time")
        time.sleep(0.001)
    process.send_signal(signum)


ATTEMPTS = 5
"""Runs tried for one signal: on a busy machine the test may send it only after the
write has ended (the run then exits 0 with its output complete, a late signal and no
failure of the code); the code is judged on the first run the signal reaches in time."""


@pytest.mark.parametrize("signum, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_during_the_write_keeps_the_previous_output(tmp_path, big_log, signum, status):
    out = tmp_path / "est.csv"
    for _ in range(ATTEMPTS):
        out.write_text("previous estimates\n")
        process = start(big_log, out)
        signal_during_write(process, tmp_path, signum)
        _, err = process.communicate(timeout=120)
        if process.returncode != 0:
            break
        assert out.read_text().startswith("t,"), "exit 0 without the estimates written"
    assert process.returncode == status, err
    lines = error_lines(err)  # a first run's build is said before the work: not an error
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    assert out.read_text() == "previous estimates\n"
    assert temporaries(tmp_path) == []


def test_sigkill_leftover_is_swept_at_the_next_write(tmp_path, big_log):
    out = tmp_path / "est.csv"
    out.write_text("previous estimates\n")
    process = start(big_log, out)
    signal_during_write(process, tmp_path, signal.SIGKILL)
    process.communicate(timeout=60)
    assert process.returncode == -signal.SIGKILL
    assert out.read_text() == "previous estimates\n"
    assert len(temporaries(tmp_path)) == 1  # a killed run cannot clean up ...
    from imekf.io.atomic import atomic_write_text

    atomic_write_text(tmp_path / "other.txt", "x")  # ... the next write into the folder does
    assert temporaries(tmp_path) == []
    assert out.read_text() == "previous estimates\n"
