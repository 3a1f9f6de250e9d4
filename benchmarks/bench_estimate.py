"""`imekf estimate` as a user runs it: the whole process against the kernel's own time.

    python benchmarks/bench_estimate.py [--rows 1250000,6000000] [--keep DIR] [--json out.json]
    python benchmarks/bench_estimate.py --first-run      # first and second runs, fresh cache
    python benchmarks/bench_estimate.py --src /tmp/old/src   # also an older tree, alternating

Writes each log once (the plant of the self-consistent 2.2 kW motor at rated load
on a sinusoidal supply, 12-bit ADC and 0.02 A noise on the currents; kept in
``--keep``), then, in one run of this script:

- the kernel's own time on the same data: ``ekf_kernel.run_sequence`` over the
  log's arrays (read in this process) into result arrays allocated and touched
  once, best of 3;
- ``imekf estimate LOG --out est.csv`` (and ``est.parquet``) as separate
  processes, twice each: wall time and the process's own peak memory (``wait4``);
- the ratio whole process / kernel.

``--first-run`` measures the first run after an install (an empty numba cache
folder: everything compiles) and the second run, of ``imekf estimate`` on the
first log and of ``imekf reproduce``.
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

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from sim_data import measured_alpha_beta  # noqa: E402

from imekf.io.tables import write_table  # noqa: E402
from imekf.motor.motor_file import load_motor  # noqa: E402
from imekf.motor.plant import simulate_open_loop, sinusoidal_voltage  # noqa: E402

T = 1e-4


def make_log(path: Path, rows: int) -> None:
    """The benchmark log of ``rows`` rows (rated load, sinusoidal supply)."""
    motor = load_motor("motulator-2.2kw")
    voltage = sinusoidal_voltage(math.sqrt(2) * motor.rated.phase_voltage, 50.0, rows, T)
    plant = simulate_open_loop(motor, voltage, T, load_torque=motor.rated_torque)
    current = measured_alpha_beta(plant.stator_current[:rows], np.random.default_rng(0))
    write_table(path, {
        "t": np.arange(rows) * T, "u_alpha": voltage[:, 0], "u_beta": voltage[:, 1],
        "i_alpha": current[:, 0], "i_beta": current[:, 1],
        "speed_rpm": plant.speed_rpm[:rows],
    })


def tiled_log(path: Path, source: Path, rows: int) -> None:
    """A log of ``rows`` rows made of ``source``'s voltages, currents and speeds repeated
    (time continued), written batch by batch (``write_table_batches``: bounded memory).
    For size only: the currents jump where a copy ends (the plant restarts)."""
    from imekf.io.tables import read_table, write_table_batches

    base = read_table(source)
    m = len(base["t"])

    def batches():
        for first in range(0, rows, m):
            count = min(m, rows - first)
            batch = {k: v[:count] for k, v in base.items()}
            batch["t"] = (first + np.arange(count)) * T
            yield batch

    write_table_batches(path, batches(), durable=False)


def kernel_time(log: Path) -> float:
    """:func:`kernel_time_here` in a process of its own (so that this one stays small:
    a child's peak memory counts its parent's at the fork)."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import bench_estimate as b; "
            "print(b.kernel_time_here(b.Path(sys.argv[2])))")
    out = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent), str(log)],
                         check=True, capture_output=True, text=True).stdout
    return float(out.split()[-1])


def kernel_time_here(log: Path) -> float:
    """Best of 3 of the compiled record loop alone over the log, s."""
    from imekf.estimators import ekf_kernel as kernel
    from imekf.estimators.ekf import EkfConfig
    from imekf.logs.reading import read_log

    data = read_log(log)
    motor = load_motor("motulator-2.2kw")
    config = EkfConfig().at_sample_period(data.sample_period, "the log")
    v, i = data.stator_voltage, data.stator_current
    n = len(data.time)
    out = [np.zeros((n, 5)), np.zeros((n, 5)), np.zeros((n, 2)), config.zoh_reuse_tolerance,
           np.zeros(n), np.zeros(n)]
    best = math.inf
    for _ in range(3):
        x = np.array(config.initial_state)
        P = config.initial_covariance_matrix
        start = time.perf_counter()
        kernel.run_sequence(x, P, v, i, config.process_noise, config.measurement_covariance,
                            motor.pack(), data.sample_period, config.discretization_code,
                            0, n, *out)
        best = min(best, time.perf_counter() - start)
    return best


def _run_tracked(args: list[str], env=None, cwd=None) -> dict:
    """run_process with the peak memory of this child alone (wait4 before reaping)."""
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "imekf.cli.main", *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, cwd=cwd)
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(err.decode())
    return {"wall_s": wall, "peak_rss_mb": usage.ru_maxrss / 1024, "stderr": err.decode()}


def source_env(src: str | None) -> dict | None:
    """The environment running ``imekf`` from the source tree ``src`` (None: as installed),
    with its precompiled library in a folder of its own (a build deletes the builds of
    other sources in its folder: alternating trees would build at every run)."""
    if src is None:
        return None
    src = Path(src).resolve()
    return dict(os.environ, PYTHONPATH=str(src),
                IMEKF_PRECOMPILED_DIR=str(src.parent / "imekf-precompiled"))


def estimate_args(log: Path, out: Path) -> list[str]:
    return ["estimate", str(log), "--motor", "motulator-2.2kw", "--out", str(out),
            "--no-progress"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default="1250000,6000000",
                        help="comma-separated row counts of the logs")
    parser.add_argument("--keep", help="folder to keep (and reuse) the logs in")
    parser.add_argument("--first-run", action="store_true",
                        help="first and second run in a fresh numba cache instead")
    parser.add_argument("--tiled", action="store_true",
                        help="make logs beyond 6,000,000 rows by repeating the 1,250,000-row "
                             "log (for the size: 50,000,000 rows take 5 GB of CSV)")
    parser.add_argument("--no-kernel", action="store_true",
                        help="skip the kernel-alone time (it holds the whole log in memory)")
    parser.add_argument("--json", help="write the figures as JSON")
    parser.add_argument("--src", help="also time `imekf estimate` from this source tree "
                                      "(e.g. an older commit's src, from `git archive`), "
                                      "alternating with this one, CSV out")
    args = parser.parse_args()
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="imekf-bench-"))
    folder.mkdir(parents=True, exist_ok=True)
    figures: dict = {"machine_load_1min": os.getloadavg()[0], "logs": []}
    for rows in (int(r) for r in args.rows.split(",")):
        log = folder / f"log-{rows}.csv"
        if not log.exists():
            t0 = time.perf_counter()
            if args.tiled and rows > 6_000_000:
                base = folder / "log-1250000.csv"
                if not base.exists():
                    make_log(base, 1_250_000)
                tiled_log(log, base, rows)
            else:
                make_log(log, rows)
            print(f"log: {rows} rows, {log.stat().st_size / 1e6:.0f} MB, made in "
                  f"{time.perf_counter() - t0:.1f} s")
        if args.first_run:
            cache = tempfile.mkdtemp(prefix="imekf-numba-")
            env = dict(os.environ, IMEKF_CACHE_DIR=cache)
            entry = {"rows": rows, "estimate": [], "reproduce": []}
            for k in (1, 2):
                (folder / "est.csv").unlink(missing_ok=True)
                r = _run_tracked(estimate_args(log, folder / "est.csv")[:-1], env)
                entry["estimate"].append(r)
                print(f"estimate run {k}: {r['wall_s']:.2f} s")
            for k in (1, 2):
                r = _run_tracked(["reproduce", "--out", str(folder / f"rp{k}"), "--no-html"],
                                 env)
                entry["reproduce"].append(r)
                print(f"reproduce run {k}: {r['wall_s']:.2f} s")
            print("".join(x for x in entry["estimate"][0]["stderr"].splitlines(True)
                          if x.startswith("note")), end="")
            figures["logs"].append(entry)
            break
        kernel = math.nan if args.no_kernel else kernel_time(log)
        entry = {"rows": rows, "kernel_s": kernel, "kernel_ns_per_row": kernel / rows * 1e9}
        for suffix in ("csv",) if args.no_kernel else ("csv", "parquet"):
            runs, other = [], []
            for _ in range(1 if args.no_kernel else 2):
                out = folder / f"est.{suffix}"
                out.unlink(missing_ok=True)
                runs.append(_run_tracked(estimate_args(log, out)))
                if args.src and suffix == "csv":
                    out.unlink(missing_ok=True)
                    other.append(_run_tracked(estimate_args(log, out), source_env(args.src)))
            if other:
                best = min(r["wall_s"] for r in other)
                entry["other_src"] = {"wall_s": [r["wall_s"] for r in other],
                                      "peak_rss_mb": max(r["peak_rss_mb"] for r in other)}
                print(f"{rows} rows, csv out, {args.src}: whole process {best:.2f} s (runs "
                      + ", ".join(f"{r['wall_s']:.2f}" for r in other)
                      + f"); peak memory {entry['other_src']['peak_rss_mb']:.0f} MB")
            best = min(r["wall_s"] for r in runs)
            entry[suffix] = {"wall_s": [r["wall_s"] for r in runs],
                             "peak_rss_mb": max(r["peak_rss_mb"] for r in runs),
                             "ratio_to_kernel": best / kernel}
            print(f"{rows} rows, {suffix} out: whole process {best:.2f} s (runs "
                  + ", ".join(f"{r['wall_s']:.2f}" for r in runs)
                  + f"), kernel {kernel:.3f} s ({kernel / rows * 1e9:.0f} ns/row): "
                  f"{best / kernel:.1f}x; peak memory {entry[suffix]['peak_rss_mb']:.0f} MB")
        figures["logs"].append(entry)
    figures["machine_load_1min_end"] = os.getloadavg()[0]
    print(f"load average (1 min) at start {figures['machine_load_1min']:.1f}, "
          f"at end {figures['machine_load_1min_end']:.1f} (2 cores)")
    if args.json:
        for entry in figures["logs"]:
            for value in entry.values():
                for r in value if isinstance(value, list) else []:
                    r.pop("stderr", None)
        Path(args.json).write_text(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
