"""All benchmarks in one run: one table, one JSON file.

    python benchmarks/run_all.py [--json benchmarks-result.json] [--minutes 10]

Runs, each in its own process so that none sees another's warm caches:

1. ``bench_ekf.py``: EKF step of the project's kernel vs filterpy vs plain NumPy on
   the same data (estimates checked equal), and batches of N = 1,000 and 10,000;
2. ``bench_drive.py``: closed-loop sensorless drive, simulated seconds per wall
   second, averaged and switched inverter, and parallel runs;
3. ``bench_estimate.py``: ``imekf estimate`` whole process on 1.25- and 6-million-row CSVs
   (time, peak memory);
4. ``imekf reproduce`` whole process, first run (numba cache emptied: compiling)
   and second run.

Takes about three minutes on the 2-core machine. Speed is shown as ratios against
peers in the same run where there is a peer; the machine may be shared, so each
script reports the best of several repeats.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def run_script(name: str, *extra: str) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "out.json"
        proc = subprocess.run([sys.executable, str(HERE / name), "--json", str(out), *extra],
                              capture_output=True, text=True)
        print(proc.stdout)
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            raise SystemExit(f"{name} failed")
        return json.loads(out.read_text())


def clear_numba_cache() -> None:
    """Delete the present version's cache folder of compiled code (a first run follows)."""
    from imekf.precompiled import compiled_folder

    shutil.rmtree(compiled_folder(), ignore_errors=True)


def time_reproduce() -> dict:
    figures = {}
    folder = Path(tempfile.mkdtemp(prefix="imekf-reproduce-"))
    for label in ("first_run_compiling_s", "second_run_s"):
        if label.startswith("first"):
            clear_numba_cache()
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "imekf.cli.main", "reproduce", "--out",
                        str(folder), "--no-progress"], check=True, capture_output=True)
        figures[label] = time.perf_counter() - start
    shutil.rmtree(folder, ignore_errors=True)
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", default="benchmarks-result.json")
    parser.add_argument("--minutes", type=float, default=10.0,
                        help="length of the log for the estimate benchmark")
    args = parser.parse_args()
    results = {
        "ekf": run_script("bench_ekf.py"),
        "drive": run_script("bench_drive.py"),
        "estimate": run_script("bench_estimate.py", "--rows",
                               f"1250000,{int(round(args.minutes * 60 / 1e-4))}"),
        "reproduce": time_reproduce(),
    }
    print("imekf reproduce whole process: first run (compiling) "
          f"{results['reproduce']['first_run_compiling_s']:.1f} s, second run "
          f"{results['reproduce']['second_run_s']:.1f} s")
    Path(args.json).write_text(json.dumps(results, indent=2, default=str))
    print(f"figures: {args.json}")


if __name__ == "__main__":
    main()
