"""The I/O of `imekf estimate` phase by phase, against the kernel's time in the same run.

    python benchmarks/bench_log_io.py [LOG.csv] [--repeat 5] [--src /tmp/base/src] [--json out.json]
    python benchmarks/bench_log_io.py [LOG.csv] --whole 3 [--src /tmp/base/src]

LOG defaults to ``/tmp/logs14/log-1250000.csv`` (``bench_estimate.py --keep /tmp/logs14``
makes it). In a process of its own for each source tree (this one, and ``--src``, e.g.
an older commit's ``src`` from ``git archive``, alternating), best of ``--repeat``:

- **read+check**: ``open_log(LOG)`` iterated over all its batches (header, line count,
  pyarrow's streaming reader, the checks, the read-ahead thread), as the command does;
- **write CSV 8 digits** / **write CSV exact (--digits 17)** / **write Parquet**:
  ``write_table_batches`` of the estimate's 11 columns over all the rows, in the
  command's batches (262,144 rows), each batch a fresh copy (the estimator reuses its
  buffers), ``durable=False`` (no ``fsync``: the disk is not what is measured);
- **kernel**: ``ekf_kernel.run_sequence`` over the log's arrays into result arrays
  allocated and touched once (as ``bench_estimate.py``).

Wall and CPU seconds (CPU: the process's, all threads: it can exceed the wall time when
threads overlap); the ratios are to the kernel's wall time in the same process. The
estimate columns are computed once, by the estimator, before the timings.

``--whole N``: instead, ``imekf estimate LOG --out est.csv`` (``--digits 8``, the
default; ``--digits 17``; ``est.parquet``) as a user runs it, N rounds alternating the
trees (which one goes first alternating too), each run's wall time and CPU time (user
+ system, from ``wait4``): on a machine shared with other work the CPU time moves less
than the wall time.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_estimate import source_env  # noqa: E402

PHASES = ("read+check", "write CSV 8 digits", "write CSV exact", "write Parquet", "kernel")


def best_of(work, repeat: int, folder: Path) -> tuple[float, float]:
    """(wall s, CPU s) of the fastest of ``repeat`` runs of ``work()``, each after the
    files of ``folder`` were removed (replacing a file would time its removal too)."""
    best = (math.inf, math.inf)
    for _ in range(repeat):
        for path in folder.iterdir():
            path.unlink()
        wall, cpu = time.perf_counter(), time.process_time()
        work()
        best = min(best, (time.perf_counter() - wall, time.process_time() - cpu))
    return best


def measure_here(log: Path, repeat: int) -> dict[str, tuple[float, float]]:
    """The phases in this process (the ``imekf`` first on ``sys.path``)."""
    import numpy as np

    from imekf.estimators import ekf_kernel as kernel
    from imekf.estimators.ekf import EkfConfig
    from imekf.estimators.record import estimate_in_batches
    from imekf.io import _csv_format
    from imekf.io.tables import write_table_batches
    from imekf.logs.reading import open_log, read_log
    from imekf.motor.motor_file import load_motor
    from imekf.reports.estimate_report import estimate_columns

    data = read_log(log)
    motor = load_motor("motulator-2.2kw")
    config = EkfConfig().at_sample_period(data.sample_period, "the log")
    v, i = data.stator_voltage, data.stator_current
    tables = [{k: c.copy() for k, c in estimate_columns(part).items()}
              for part in estimate_in_batches(motor, v, i, "ekf", config, time=data.time)]
    _csv_format.warm_up()
    folder = Path(tempfile.mkdtemp(prefix="imekf-log-io-"))
    n = len(data.time)
    out = [np.zeros((n, 5)), np.zeros((n, 5)), np.zeros((n, 2)), np.zeros(n), np.zeros(n)]

    def run_kernel() -> None:
        x = np.array(config.initial_state)
        kernel.run_sequence(x, config.initial_covariance_matrix, v, i, config.process_noise,
                            config.measurement_covariance, motor.pack(), data.sample_period,
                            config.discretization_code, 0, n, *out[:3], 0.0, *out[3:])

    def batches():  # fresh copies, as the estimator hands out its reused buffers
        return ({k: c.copy() for k, c in table.items()} for table in tables)

    work = {
        "read+check": lambda: sum(len(p.time) for p in open_log(log)),
        "write CSV 8 digits": lambda: write_table_batches(
            folder / "a.csv", batches(), digits=8, exact=("t",), durable=False),
        "write CSV exact": lambda: write_table_batches(
            folder / "b.csv", batches(), exact=("t",), durable=False),
        "write Parquet": lambda: write_table_batches(folder / "c.parquet", batches(),
                                                     durable=False),
        "kernel": run_kernel,
    }
    run_kernel()
    times = {name: best_of(job, repeat, folder) for name, job in work.items()}
    for path in folder.iterdir():
        path.unlink()
    folder.rmdir()
    return times


def measure(log: Path, repeat: int, src: str | None) -> dict[str, tuple[float, float]]:
    """:func:`measure_here` in a child process running ``src`` (None: this tree)."""
    env = source_env(src)
    code = ("import sys, json; sys.path.insert(0, sys.argv[1]); import bench_log_io as b; "
            "print(json.dumps(b.measure_here(b.Path(sys.argv[2]), int(sys.argv[3]))))")
    done = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent), str(log),
                           str(repeat)], capture_output=True, text=True, env=env)
    if done.returncode:
        raise SystemExit(done.stderr)
    return {k: tuple(v) for k, v in json.loads(done.stdout.splitlines()[-1]).items()}


def whole_runs(log: Path, rounds: int, src: str | None) -> dict:
    """``imekf estimate`` as separate processes, alternating this tree and ``src``."""
    trees = {"this": None} | ({"src": src} if src else {})
    kinds = {"csv 8 digits": ("est.csv", []), "csv --digits 17": ("est.csv", ["--digits", "17"]),
             "parquet": ("est.parquet", [])}
    folder = Path(tempfile.mkdtemp(prefix="imekf-whole-"))
    runs: dict = {tree: {kind: [] for kind in kinds} for tree in trees}
    for k in range(rounds):
        for kind, (name, extra) in kinds.items():
            order = list(trees.items())
            for tree, path in order if k % 2 == 0 else order[::-1]:  # who goes first
                for old in folder.iterdir():  # no earlier output to replace
                    old.unlink()
                out = folder / name
                env = source_env(path)
                start = time.perf_counter()
                proc = subprocess.Popen(
                    [sys.executable, "-m", "imekf.cli.main", "estimate", str(log), "--motor",
                     "motulator-2.2kw", "--out", str(out), "--no-progress", *extra],
                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
                err = proc.stderr.read()
                _, status, usage = os.wait4(proc.pid, 0)
                if os.waitstatus_to_exitcode(status):
                    raise SystemExit(err.decode())
                runs[tree][kind].append((time.perf_counter() - start,
                                         usage.ru_utime + usage.ru_stime))
    for path in folder.iterdir():
        path.unlink()
    folder.rmdir()
    for tree in trees:
        print(f"\n{tree if tree == 'this' else src}: wall s / CPU s of each run")
        for kind, values in runs[tree].items():
            shown = ", ".join(f"{w:.2f}/{c:.2f}" for w, c in values)
            print(f"  {kind}: {shown}; best wall {min(w for w, _ in values):.2f} s, "
                  f"best CPU {min(c for _, c in values):.2f} s")
    return runs


def show(label: str, times: dict[str, tuple[float, float]]) -> None:
    kernel = times["kernel"][0]
    print(f"\n{label}")
    print("| phase | wall s | CPU s | wall / kernel |\n|---|---|---|---|")
    for name in PHASES:
        wall, cpu = times[name]
        print(f"| {name} | {wall:.3f} | {cpu:.3f} | {wall / kernel:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log", nargs="?", default="/tmp/logs14/log-1250000.csv")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each phase (best)")
    parser.add_argument("--rounds", type=int, default=1,
                        help="rounds of (this tree, --src tree) alternating")
    parser.add_argument("--src", help="also measure this source tree (e.g. an older commit)")
    parser.add_argument("--whole", type=int, default=0, metavar="N",
                        help="time N rounds of the whole `imekf estimate` instead")
    parser.add_argument("--json", help="write the figures as JSON")
    args = parser.parse_args()
    log = Path(args.log)
    if args.whole:
        print(f"load average at the start {os.getloadavg()[0]:.1f}")
        runs = whole_runs(log, args.whole, args.src)
        print(f"load average at the end {os.getloadavg()[0]:.1f}")
        if args.json:
            Path(args.json).write_text(json.dumps(runs, indent=1))
        return
    figures: dict = {"log": str(log), "load_1min": os.getloadavg()[0], "rounds": []}
    for k in range(args.rounds):
        entry = {"this": measure(log, args.repeat, None)}
        show(f"round {k + 1}: this tree (load {os.getloadavg()[0]:.1f})", entry["this"])
        if args.src:
            entry["src"] = measure(log, args.repeat, args.src)
            show(f"round {k + 1}: {args.src} (load {os.getloadavg()[0]:.1f})", entry["src"])
        figures["rounds"].append(entry)
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))


if __name__ == "__main__":
    main()
