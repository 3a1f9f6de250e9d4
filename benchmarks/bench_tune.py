"""Speed of ``imekf tune`` on a 40,000-sample log: population 32, 50 generations.

    python benchmarks/bench_tune.py [--log LOG.csv] [--repeat 3] [--cold] [--json out.json]

Writes the log first if it is missing (``benchmarks/tune_log.py``: a 4 s closed-loop
drive log at 10 kHz, 40,000 rows), then times the whole ``imekf tune`` process
(start of Python to exit; ``--repeat`` times, each into a fresh folder) with the
Numba cache as it is (``--cold``: an empty cache for the first run, i.e. the
compilation included). The search runs on the first 70 % of the rows: 32 x 50 =
1600 filters of 28,000 steps (45 million filter steps) plus the two validation runs.
Prints the wall times, the search time the command reports and the load average
(the machine may be shared).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", default=str(Path(tempfile.gettempdir()) / "imekf-tune-40k.csv"))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--cold", action="store_true")
    parser.add_argument("--json", help="write the rows and the load averages here")
    args = parser.parse_args()
    log = Path(args.log)
    if not log.exists():
        subprocess.run([sys.executable, str(HERE / "tune_log.py"), str(log), "4.0"],
                       check=True)
    env = dict(os.environ)
    if args.cold:
        env["IMEKF_CACHE_DIR"] = tempfile.mkdtemp(prefix="nb-cold-")
    load_before = os.getloadavg()
    print(f"load average before: {load_before}")
    rows = []
    for k in range(args.repeat):
        with tempfile.TemporaryDirectory() as folder:
            started = time.perf_counter()
            done = subprocess.run(
                [sys.executable, "-m", "imekf.cli.main", "tune", "--log", str(log), "--motor",
                 "motulator-2.2kw", "--out", str(Path(folder) / "out"), "--population", "32",
                 "--budget", "1600", "--no-progress"],
                env=env, capture_output=True, text=True, check=True)
            wall = time.perf_counter() - started
            summary = json.loads((Path(folder) / "out" / "summary.json").read_text())
        search = re.search(r"evaluations in ([0-9.]+) s", done.stdout)
        row = {"run": k + 1, "whole_process_s": round(wall, 2),
               "search_s": float(search.group(1)) if search else None,
               "generations": summary["generations"], "evaluations": summary["evaluations"],
               "rows": summary["rows"], "cold_cache": args.cold and k == 0}
        rows.append(row)
        print(json.dumps(row), flush=True)
    load_after = os.getloadavg()
    print(f"load average after: {load_after}")
    best = min(r["whole_process_s"] for r in rows)
    print(f"best whole process: {best:.2f} s (target: under 15 s)")
    if args.json:
        Path(args.json).write_text(json.dumps({"runs": rows, "best_whole_process_s": best,
                                               "load_before": load_before,
                                               "load_after": load_after}, indent=2))


if __name__ == "__main__":
    main()
