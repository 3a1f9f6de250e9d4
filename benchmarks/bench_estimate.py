"""Throughput of `imekf estimate` on a long log (default: ten minutes at 10 kHz, 6 million rows).

    python benchmarks/bench_estimate.py [--minutes 10] [--keep DIR] [--json out.json]

Writes the log once (the plant of the self-consistent 2.2 kW motor at rated
load on a sinusoidal supply, 12-bit ADC and 0.02 A noise on the currents), then runs
`imekf estimate` as a separate process twice (the first run may compile and fill the
numba cache) and reports wall time and peak memory of each, and the time spent in
reading, filtering and writing as the command reports it.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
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


def make_log(path: Path, minutes: float, T: float = 1e-4) -> int:
    motor = load_motor("motulator-2.2kw")
    n = int(round(minutes * 60 / T))
    voltage = sinusoidal_voltage(math.sqrt(2) * motor.rated.phase_voltage, 50.0, n, T)
    plant = simulate_open_loop(motor, voltage, T, load_torque=motor.rated_torque)
    current = measured_alpha_beta(plant.stator_current[:n], np.random.default_rng(0))
    write_table(path, {
        "t": np.arange(n) * T, "u_alpha": voltage[:, 0], "u_beta": voltage[:, 1],
        "i_alpha": current[:, 0], "i_beta": current[:, 1],
        "speed_rpm": plant.speed_rpm[:n],
    })
    return n


def run_once(log: Path, out: Path) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "imekf.cli.main", "estimate", str(log), "--motor",
         "motulator-2.2kw", "--out", str(out), "--no-progress"],
        capture_output=True, text=True,
    )
    wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if proc.returncode != 0:
        raise SystemExit(proc.stderr)
    return {"wall_s": wall, "peak_rss_mb": max(peak, before) / 1024, "stdout": proc.stdout}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--keep", help="folder to keep the log and estimates in")
    parser.add_argument("--json", help="write the figures as JSON")
    args = parser.parse_args()
    folder = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="imekf-bench-"))
    folder.mkdir(parents=True, exist_ok=True)
    log = folder / "log.csv"
    t0 = time.perf_counter()
    rows = make_log(log, args.minutes)
    print(f"log: {rows} rows, {log.stat().st_size / 1e6:.0f} MB, made in "
          f"{time.perf_counter() - t0:.1f} s")
    runs = [run_once(log, folder / "est.csv") for _ in range(2)]
    for k, r in enumerate(runs, 1):
        print(f"run {k}: {r['wall_s']:.2f} s wall, peak memory {r['peak_rss_mb']:.0f} MB")
    print(runs[-1]["stdout"])
    if args.json:
        Path(args.json).write_text(json.dumps(
            {"rows": rows, "runs": [{k: v for k, v in r.items() if k != "stdout"}
                                    for r in runs]}, indent=2))


if __name__ == "__main__":
    main()
