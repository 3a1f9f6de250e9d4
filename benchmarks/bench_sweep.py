"""Throughput of ``imekf sweep`` on the shipped detuning study (3-second runs).

    python benchmarks/bench_sweep.py [--json out.json] [--runs 200] [--growth 100,1000]
                                     [--repeat 3] [--no-growth] [--no-dask]

Measures, on the first ``--runs`` runs of ``detuning-rr-lm`` (in memory, no
figures):

1. runs per second on one core (one thread), on both cores with threads and with
   processes, and on a local Dask cluster of two one-thread worker processes
   (``distributed.LocalCluster``, the same client path as ``--scheduler``); with
   ``--repeat R`` each mode's best of R sessions, the local modes taking turns in each
   round (one core, threads, processes, then again) so that a load from other jobs that
   comes and goes falls on all of them;
2. the scheduling overhead share of each: 1 - (time inside the runs) / (wall
   time x workers);
3. that every mode gives the one-core rows bit for bit;
4. the growth of the wall time with the number of runs (``--growth``, on both
   cores with threads), on a 58 x 58 x 3 = 10,092-run version of the study
   (same base, finer grid), and the time a 10,000-run study would take at the
   largest measured pace.

The machine may be shared: the load average before and after is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from imekf.sweep import load_study, run_study
from imekf.sweep.study_file import study_from_mapping, study_path

HERE = Path(__file__).resolve().parent


def big_study():
    """The detuning study on a 58 x 58 x 3 grid (10,092 runs)."""
    import tomllib

    path = study_path("detuning-rr-lm")
    document = tomllib.loads(path.read_text())
    document["axes"]["estimator.Rr"] = {"linspace": [-30.0, 30.0, 58]}
    document["axes"]["estimator.Lm"] = {"linspace": [-30.0, 30.0, 58]}
    document["study"]["name"] = "detuning-rr-lm-10k"
    return study_from_mapping(document, "detuning-rr-lm-10k", path.parent)


REPEAT = 1


def _row(outcome, label) -> dict:
    return {"mode": label, "runs": outcome.ran, "wall_s": round(outcome.wall_seconds, 3),
            "runs_per_s": round(outcome.runs_per_second, 3),
            "overhead_share": round(outcome.overhead_share, 4),
            "workers": outcome.workers, "chunk_runs": outcome.chunk_runs}


def measure(study, label, limit, **options) -> tuple[dict, object]:
    """The best (shortest wall time) of REPEAT sessions: the machine may be shared."""
    outcome = min((run_study(study, limit=limit, **options) for _ in range(REPEAT)),
                  key=lambda o: o.wall_seconds)
    row = _row(outcome, label)
    print(json.dumps(row), flush=True)
    return row, outcome.table


def measure_rounds(study, modes, limit) -> list[tuple[dict, object]]:
    """The best of REPEAT sessions of each mode, the modes taking turns in each round (on
    a shared machine a load that comes and goes then falls on every mode alike)."""
    best: dict[str, object] = {}
    for _ in range(REPEAT):
        for label, options in modes:
            outcome = run_study(study, limit=limit, **options)
            if label not in best or outcome.wall_seconds < best[label].wall_seconds:
                best[label] = outcome
    results = []
    for label, _ in modes:
        row = _row(best[label], label)
        print(json.dumps(row), flush=True)
        results.append((row, best[label].table))
    return results


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--json", type=Path)
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--growth", default="100,1000")
    parser.add_argument("--no-dask", action="store_true")
    parser.add_argument("--repeat", type=int, default=1,
                        help="best of this many sessions (the modes take turns)")
    parser.add_argument("--no-growth", action="store_true")
    args = parser.parse_args()
    global REPEAT
    REPEAT = args.repeat
    result = {"load_before": os.getloadavg()}
    study = load_study("detuning-rr-lm")
    run_study(study, limit=2, workers=1)  # compile or load the loop once
    modes = [("one core (1 thread)", {"workers": 1}),
             ("both cores, threads", {"workers": 2, "mode": "threads"}),
             ("both cores, processes", {"workers": 2, "mode": "processes"})]
    measured = measure_rounds(study, modes, args.runs)
    (one, reference), rows = measured[0], [measured[0][0]]
    for row, table in measured[1:]:
        row["identical_to_one_core"] = table.equals(reference)
        row["speedup_vs_one_core"] = round(row["runs_per_s"] / one["runs_per_s"], 3)
        rows.append(row)
    if not args.no_dask:
        from distributed import LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=None, host="127.0.0.1") as cluster:
            run_study(study, limit=4, scheduler=cluster.scheduler_address, chunk=2)  # warm
            row, table = measure(study, "local Dask cluster, 2 workers", args.runs,
                                 scheduler=cluster.scheduler_address)
        row["identical_to_one_core"] = table.equals(reference)
        row["speedup_vs_one_core"] = round(row["runs_per_s"] / one["runs_per_s"], 3)
        rows.append(row)
    result["modes"] = rows
    if args.no_growth:
        result["load_after"] = os.getloadavg()
        print(json.dumps(result, indent=2))
        if args.json:
            args.json.write_text(json.dumps(result, indent=2) + "\n")
        return
    start = time.perf_counter()
    big = big_study()
    result["load_10k_study_s"] = round(time.perf_counter() - start, 2)
    growth = []
    for n in (int(v) for v in args.growth.split(",")):
        row, _ = measure(big, f"growth {n}", n, workers=2, mode="threads")
        growth.append(row)
    result["growth"] = growth
    pace = growth[-1]["runs_per_s"]
    result["extrapolated_10000_runs_min"] = round(10_000 / pace / 60.0, 2)
    result["load_after"] = os.getloadavg()
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
