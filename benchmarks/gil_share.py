"""How much of a sweep run holds the GIL: the Amdahl ceiling of threads, measured in ways
that do not depend on what else the machine runs.

    python benchmarks/gil_share.py [--runs 60] [--seconds 20] [--rounds 3] [--py-spy PATH]
                                   [--no-py-spy] [--json out.json]

Runs of the shipped ``detuning-rr-lm`` study (3-s closed-loop runs), as the sweep runs
them (:func:`imekf.sweep.runs.run_chunk`):

1. **bound** (no tool needed): on one thread, the CPU time (``time.thread_time``) spent
   inside the compiled, GIL-free drive loop (``drive_loop.run_drive_logged``) against
   the whole run. Everything outside it is counted as holding the GIL, so the share
   ``f_bound`` is an upper bound (NumPy releases the GIL inside its larger array
   operations, e.g. drawing the noise); per-phase CPU times are printed too. CPU time of
   one thread is what the run costs that thread, whatever else runs on the machine.
2. **sampled** (needs py-spy, ``pip install py-spy``; found on PATH or given with
   ``--py-spy``): one worker thread runs for ``--seconds``; two py-spy samplers attach
   at the same time, one counting every sample of the worker, one (``--gil``) only the
   samples where it holds the GIL: ``f`` = their ratio. Then two worker threads, and
   the share of each one's samples it spends waiting (idle: blocked on the GIL; a
   thread that waits for a CPU held by another process is not idle).

3. **corrected speedup** (Linux scheduler statistics, :func:`corrected`): one thread
   and two threads take turns on ``--runs`` / 2 runs per thread; each thread's wall
   time less the time it waited for a CPU (runnable, not running) gives the speedup
   two threads would have with two CPUs of their own.

Amdahl's ceiling for two threads is 2 / (1 + f): a run is f serial, 1 - f parallel.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter, defaultdict
from pathlib import Path

STUDY = "detuning-rr-lm"


def _runs(count: int):
    from imekf.sweep import load_study
    from imekf.sweep import runs as sweep_runs

    study = load_study(STUDY)
    values = list(study.runs())[:count]
    sweep_runs.run_chunk(sweep_runs.chunk_task(study, values[:2]))  # compile or load once
    return study, values


def bound(count: int) -> dict:
    """CPU time inside the GIL-free loop against the whole run, one thread."""
    from imekf.simulation import drive as drive_module
    from imekf.sweep import runs as sweep_runs

    study, values = _runs(count)
    spent: dict[str, float] = defaultdict(float)

    def timed(owner, name, label):
        original = getattr(owner, name)

        def wrapper(*args, **kwargs):
            start = time.thread_time()
            try:
                return original(*args, **kwargs)
            finally:
                spent[label] += time.thread_time() - start
        setattr(owner, name, wrapper)
        return owner, name, original

    patches = [timed(drive_module.loop, "run_drive_logged", "compiled loop (GIL released)"),
               timed(sweep_runs, "drive_run", "run set-up (study values to inputs)"),
               timed(sweep_runs, "simulate_drive", "simulate_drive (incl. the loop)"),
               timed(sweep_runs, "drive_metrics", "metrics")]
    try:
        start = time.thread_time()
        sweep_runs.run_chunk(sweep_runs.chunk_task(study, values))
        total = time.thread_time() - start
    finally:
        for owner, name, original in patches:
            setattr(owner, name, original)
    inside = spent["compiled loop (GIL released)"]
    f = 1.0 - inside / total
    return {"runs": count, "cpu_ms_per_run": round(1e3 * total / count, 3),
            "phases_ms_per_run": {k: round(1e3 * v / count, 3) for k, v in spent.items()},
            "f_bound": round(f, 4), "ceiling_2_threads_bound": round(2.0 / (1.0 + f), 3)}


def _schedstat() -> tuple[float, float]:
    """(s on a CPU, s waiting for a CPU while runnable) of the calling thread so far."""
    on_cpu, waiting, _ = open("/proc/thread-self/schedstat").read().split()
    return int(on_cpu) * 1e-9, int(waiting) * 1e-9


def corrected(count: int, rounds: int) -> dict:
    """Two threads against one with the time spent waiting for a CPU taken out.

    Each worker thread reads its scheduler statistics (``/proc/thread-self/schedstat``:
    time on a CPU, time runnable but waiting for one) around its runs. Its wall time
    minus the time it waited for a CPU is what its runs would have taken with a CPU of
    its own: on a quiet machine that wait is zero. What is left of the two threads'
    slowdown against one thread is their effect on each other: the GIL (a thread blocked
    on it is not runnable, so that time stays in) and shared caches and memory. The
    estimate errs low on a loaded machine: a thread that holds the GIL while it waits
    for a CPU makes the other one wait for the GIL too. The one- and two-thread phases
    take turns, ``rounds`` times, on ``count`` runs per thread.
    """
    from imekf.sweep import runs as sweep_runs

    study, values = _runs(2 * count)

    def worker(part, out, i):
        cpu0, wait0 = _schedstat()
        start = time.perf_counter()
        for k in range(0, len(part), 10):
            sweep_runs.run_chunk(sweep_runs.chunk_task(study, part[k:k + 10]))
        wall = time.perf_counter() - start
        cpu1, wait1 = _schedstat()
        out[i] = {"wall": wall, "cpu": cpu1 - cpu0, "cpu_wait": wait1 - wait0}

    def phase(threads):
        out: dict[int, dict] = {}
        pool = [threading.Thread(target=worker, args=(values[i * count:(i + 1) * count], out, i))
                for i in range(threads)]
        for t in pool:
            t.start()
        for t in pool:
            t.join()
        return [out[i] for i in range(threads)]

    result = []
    for _ in range(rounds):
        one = phase(1)[0]
        two = phase(2)
        t1 = (one["wall"] - one["cpu_wait"]) / count
        t2 = sum(w["wall"] - w["cpu_wait"] for w in two) / (2 * count)
        result.append({
            "one_thread_ms_per_run": {"wall": round(1e3 * one["wall"] / count, 2),
                                      "without_cpu_wait": round(1e3 * t1, 2),
                                      "on_cpu": round(1e3 * one["cpu"] / count, 2)},
            "two_threads_ms_per_run_per_thread": {
                "wall": round(1e3 * sum(w["wall"] for w in two) / (2 * count), 2),
                "without_cpu_wait": round(1e3 * t2, 2),
                "on_cpu": round(1e3 * sum(w["cpu"] for w in two) / (2 * count), 2)},
            "raw_speedup": round(2.0 * one["wall"] / max(w["wall"] for w in two), 3),
            "corrected_speedup": round(2.0 * t1 / t2, 3)})
        print(json.dumps(result[-1]), flush=True)
    speedups = sorted(r["corrected_speedup"] for r in result)
    return {"runs_per_thread": count, "rounds": result,
            "corrected_speedup_median": speedups[len(speedups) // 2]}


def workload(threads: int, seconds: float, ready: Path) -> None:
    """``threads`` workers running sweep runs for ``seconds`` (for the samplers)."""
    from imekf.sweep import runs as sweep_runs

    study, values = _runs(60)
    done: dict[int, int] = {}

    def worker(i: int) -> None:
        end = time.perf_counter() + seconds
        n = 0
        while time.perf_counter() < end:
            first = (n + 30 * i) % 60
            sweep_runs.run_chunk(sweep_runs.chunk_task(study, values[first:first + 10]))
            n += 10
        done[i] = n

    ready.write_text(str(os.getpid()))
    pool = [threading.Thread(target=worker, args=(i,), name=f"sweep-worker-{i}")
            for i in range(threads)]
    for t in pool:
        t.start()
    for t in pool:
        t.join()
    print(json.dumps(done))


def _samples(path: Path) -> Counter:
    """Samples per worker thread in a py-spy raw file (``--threads``)."""
    counts: Counter = Counter()
    for line in path.read_text().splitlines():
        if "sweep-worker-" not in line:
            continue
        stack, n = line.rsplit(" ", 1)
        counts[stack.split(";")[0]] += int(n)
    return counts


def sampled(py_spy: str, threads: int, seconds: float) -> dict:
    """py-spy samples: share holding the GIL and share idle, per worker thread."""
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        ready = folder / "ready"
        proc = subprocess.Popen([sys.executable, __file__, "--workload", str(threads),
                                 "--seconds", str(seconds + 12), "--ready", str(ready)],
                                stdout=subprocess.PIPE, text=True)
        try:
            while not ready.exists():
                if proc.poll() is not None:
                    raise RuntimeError("the workload ended before it was ready")
                time.sleep(0.2)
            time.sleep(1.0)
            pid = ready.read_text()
            kinds = {"all": ["--idle"], "active": [], "gil": ["--gil"]}
            samplers = {kind: subprocess.Popen(
                [py_spy, "record", "--nonblocking", "--threads", "--rate", "200",
                 "--duration", str(int(seconds)), "--format", "raw",
                 "-o", str(folder / f"{kind}.txt"), "--pid", pid, *flags],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                for kind, flags in kinds.items()}
            for sampler in samplers.values():
                sampler.wait()
            proc.wait()
        finally:
            if proc.poll() is None:
                proc.kill()
        counts = {kind: _samples(folder / f"{kind}.txt") for kind in kinds}
    rows = []
    for thread, total in sorted(counts["all"].items()):
        rows.append({"thread": thread, "samples": total,
                     "holding_gil": round(counts["gil"][thread] / total, 4),
                     "waiting": round(1.0 - counts["active"][thread] / total, 4)})
    return {"threads": threads, "seconds": seconds, "workers": rows}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=60)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--py-spy", dest="py_spy", default=shutil.which("py-spy"))
    parser.add_argument("--rounds", type=int, default=3,
                        help="rounds of the CPU-wait-corrected speedup (0: none)")
    parser.add_argument("--no-py-spy", action="store_true")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--workload", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--ready", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.workload:
        workload(args.workload, args.seconds, args.ready)
        return
    result = {"load_before": os.getloadavg(), "bound": bound(args.runs)}
    print(json.dumps({"bound": result["bound"]}, indent=2), flush=True)
    if args.rounds:
        result["corrected"] = corrected(args.runs // 2 or 1, args.rounds)
    if args.py_spy and not args.no_py_spy:
        one = sampled(args.py_spy, 1, args.seconds)
        f = one["workers"][0]["holding_gil"]
        result["sampled_one_thread"] = one
        result["f_sampled"] = f
        result["ceiling_2_threads_sampled"] = round(2.0 / (1.0 + f), 3)
        result["sampled_two_threads"] = sampled(args.py_spy, 2, args.seconds)
    else:
        result["sampled"] = "py-spy not found (pip install py-spy, or --py-spy PATH)"
    result["load_after"] = os.getloadavg()
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
