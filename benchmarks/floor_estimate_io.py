"""The floor of `imekf estimate`'s whole process set by the libraries alone: what a
process that only starts Python, reads the log and writes a table of the estimates'
shape with pyarrow (or polars, when installed) takes, against the kernel's own time
and `imekf estimate` itself, in one run.

    python benchmarks/floor_estimate_io.py LOG.csv [--repeat 3]   # a log of bench_estimate.py

Each part runs in a process of its own, best of ``--repeat``, with transparent huge
pages off as in the ``imekf`` process (``imekf.cli.main.no_huge_pages``):

- ``start``: ``python -c "import numpy, pyarrow.csv"``;
- ``read``: that, and ``pyarrow.csv.read_csv(LOG)`` (pyarrow's threads: its fastest);
- ``write``: that, and the estimates of ``imekf estimate LOG`` (read back from the CSV
  it wrote, so the same values at its 8 digits) written again as CSV by pyarrow's
  writer, and by polars' ``write_csv`` when polars is installed, timed in the process
  from the end of the read;
- ``imekf estimate LOG --out est.csv`` as a user runs it;
- the kernel alone (:func:`bench_estimate.kernel_time`).

The floor is start-up + read + the fastest library write: a pipeline built of these
libraries, with nothing else to do, needs at least that (less only as much as reading
and writing overlap on the machine's cores).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_estimate import estimate_args, kernel_time  # noqa: E402

_PRELUDE = """
import sys, time
from imekf.cli.main import no_huge_pages
no_huge_pages()
start = time.perf_counter()
import numpy, pyarrow.csv
"""

_READ = _PRELUDE + """
table = pyarrow.csv.read_csv(sys.argv[1])
"""

_WRITE = _PRELUDE + """
table = pyarrow.csv.read_csv(sys.argv[2])
begin = time.perf_counter()
if sys.argv[1] == "pyarrow":
    pyarrow.csv.write_csv(table, sys.argv[3])
else:
    import polars
    polars.from_arrow(table).write_csv(sys.argv[3])
print(time.perf_counter() - begin)
"""


def _wall(args: list[str]) -> tuple[float, str]:
    """Wall time of a child process and its standard output."""
    start = time.perf_counter()
    done = subprocess.run(args, check=True, capture_output=True, text=True)
    return time.perf_counter() - start, done.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("log", type=Path)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="imekf-floor-"))
    estimates = folder / "est.csv"
    py = sys.executable
    writers = ["pyarrow"]
    try:
        import polars  # noqa: F401

        writers.append("polars")
    except ImportError:
        pass
    best: dict[str, float] = {}

    def keep(name: str, value: float) -> None:
        best[name] = min(best.get(name, value), value)

    for _ in range(args.repeat):
        keep("start", _wall([py, "-c", _PRELUDE])[0])
        keep("read", _wall([py, "-c", _READ, str(args.log)])[0])
        estimates.unlink(missing_ok=True)
        keep("imekf estimate", _wall([py, "-m", "imekf.cli.main",
                                      *estimate_args(args.log, estimates)])[0])
        for writer in writers:
            target = folder / f"{writer}.csv"
            keep(f"write ({writer})",
                 float(_wall([py, "-c", _WRITE, writer, str(estimates), str(target)])[1]))
            target.unlink()
    kernel = kernel_time(args.log)
    write = min(v for k, v in best.items() if k.startswith("write"))
    floor = best["read"] + write
    size = estimates.stat().st_size / 1e6
    print(f"{args.log}: {args.log.stat().st_size / 1e6:.0f} MB in, estimates {size:.0f} MB "
          f"out; best of {args.repeat}; load average at the end "
          f"{os.getloadavg()[0]:.1f}")
    print("| part | s | / kernel |\n|---|---|---|")
    for name, value in [("kernel alone", kernel), *best.items(),
                        ("floor: read + fastest write", floor),
                        ("4 x the kernel (the target)", 4 * kernel)]:
        print(f"| {name} | {value:.3f} | {value / kernel:.1f} |")


if __name__ == "__main__":
    main()
