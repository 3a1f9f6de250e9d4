"""A real Dask cluster on 127.0.0.1: one scheduler and two workers as subprocesses (the
``dask`` command), a study through ``imekf sweep --scheduler``, compared row by row with
the local run. The cluster is torn down whatever happens."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from imekf.cli.main import main
from imekf.sweep import load_study, run_study

if os.environ.get("CI") == "true":  # CI installs the test extra, which includes dask
    import distributed
else:
    distributed = pytest.importorskip("distributed",
                                      reason="dask distributed is not installed")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask_command() -> list[str]:
    exe = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    return [exe] if exe else [sys.executable, "-m", "dask"]


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is not None:
        return
    try:
        os.killpg(process.pid, signal.SIGTERM)
        process.wait(timeout=15)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        process.wait(timeout=15)


@contextmanager
def cluster(workers: int, log_dir: Path):
    """A scheduler and ``workers`` one-thread workers; yields the scheduler's address."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    processes = []
    logs = []

    def start(args, name):
        log = open(log_dir / f"{name}.log", "w")  # noqa: SIM115 -- closed below
        logs.append(log)
        processes.append(subprocess.Popen(_dask_command() + args, stdout=log,
                                          stderr=subprocess.STDOUT, start_new_session=True))

    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
              "scheduler")
        for k in range(workers):
            start(["worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                   "--nworkers", "1", "--no-dashboard", "--name", f"w{k}"], f"worker{k}")
        client = None
        deadline = time.monotonic() + 120
        while True:
            try:
                client = distributed.Client(address, timeout=5, set_as_default=False)
                client.wait_for_workers(workers, timeout=max(1, deadline - time.monotonic()))
                break
            except (OSError, TimeoutError):
                if client is not None:
                    client.close()
                    client = None
                if time.monotonic() > deadline or any(p.poll() is not None
                                                      for p in processes):
                    text = "\n".join(p.read_text()[-2000:] for p in log_dir.glob("*.log"))
                    pytest.fail(f"the Dask cluster did not start:\n{text}")
                time.sleep(0.5)
        client.close()
        yield address
    finally:
        for process in reversed(processes):
            _stop(process)
        for log in logs:
            log.close()


def test_cluster_run_equals_local_run_row_by_row(tiny_study, tmp_path):
    study = load_study(tiny_study)
    local = run_study(study, workers=2).table
    out = tmp_path / "cluster"
    with cluster(2, tmp_path) as address:
        code = main(["sweep", str(tiny_study), "--out", str(out), "--scheduler", address,
                     "--chunk", "2", "--no-progress", "--no-figures"])
        assert code == 0
    remote = pq.read_table(out / "results.parquet")
    assert remote.num_rows == local.num_rows == study.size
    for a, b in zip(remote.to_pylist(), local.to_pylist(), strict=True):
        assert a == b or all(a[k] == b[k] or (a[k] != a[k] and b[k] != b[k]) for k in a), \
            (a, b)
    assert remote.equals(local.replace_schema_metadata(remote.schema.metadata))
