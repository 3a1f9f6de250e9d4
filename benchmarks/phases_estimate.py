"""The phases of `imekf estimate` timed in one process (wall and CPU seconds): imports,
opening the log (header, first batch, line count), loading the compiled code, reading
alone, the estimator alone, the writers alone (the compiled fixed-point formatter,
pyarrow's CSV writer, polars' if installed) and the whole streamed pipeline as the
command runs it (CSV at 8 digits, CSV exact, Parquet).

    python benchmarks/phases_estimate.py LOG.csv     # e.g. a log of bench_estimate.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path


class Clock:
    """Wall and process CPU time of the phases, printed as a table."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, float, float]] = []

    def __call__(self, name: str, work):
        wall, cpu = time.perf_counter(), time.process_time()
        result = work()
        self.rows.append((name, time.perf_counter() - wall, time.process_time() - cpu))
        return result

    def show(self) -> None:
        print("| phase | wall s | CPU s |\n|---|---|---|")
        for name, wall, cpu in self.rows:
            print(f"| {name} | {wall:.3f} | {cpu:.3f} |")


def main() -> None:
    from imekf.cli.main import no_huge_pages

    no_huge_pages()  # as in the imekf process
    clock = Clock()
    log_path = Path(sys.argv[1])

    def imports():
        import imekf.cli.main  # noqa: F401
        import imekf.estimators.record  # noqa: F401
        import imekf.io.tables  # noqa: F401
        import imekf.logs.reading  # noqa: F401
        import imekf.reports.estimate_report  # noqa: F401

    clock("imports (numpy, pyarrow, imekf; Numba deferred)", imports)
    import numpy as np

    from imekf.estimators.ekf import EkfConfig
    from imekf.estimators.record import estimate_in_batches, estimate_stream
    from imekf.io import csv_reading
    from imekf.io.tables import round_to_digits, write_table_batches
    from imekf.logs.reading import open_log, read_log
    from imekf.motor.motor_file import load_motor
    from imekf.reports.estimate_report import estimate_columns

    clock("counting the lines alone", lambda: csv_reading.count_lines(log_path, "log"))
    stream = clock("open_log (header, first batch, line count)", lambda: open_log(log_path))
    motor = load_motor("motulator-2.2kw")
    config = EkfConfig().at_sample_period(stream.sample_period, "the log")
    first = stream.first
    folder = Path(tempfile.mkdtemp(prefix="imekf-phases-"))

    def warm_up():
        parts = [(first.stator_voltage[:16], first.stator_current[:16], first.time[:16])]
        for part in estimate_stream(motor, parts, "ekf", config, rows=16):
            write_table_batches(folder / "w.csv", [estimate_columns(part)], digits=8,
                                exact=("t",))

    from imekf.cli.first_run import use_estimate_library

    # IMEKF_PRECOMPILED=0: the just-in-time code is loaded by the warm-up instead
    clock("loading the precompiled code (imekf.precompiled; built if missing)",
          lambda: use_estimate_library(quiet=True))
    clock("loading the compiled code (warm-up on 16 rows)", warm_up)
    clock("reading and checking alone (open_log, all batches)",
          lambda: sum(len(p.time) for p in open_log(log_path)))
    log = read_log(log_path)
    v, i, t = log.stator_voltage, log.stator_current, log.time

    def estimator():
        for _ in estimate_in_batches(motor, v, i, "ekf", config, time=t):
            pass

    clock("the estimator alone (estimate_in_batches, in memory)", estimator)
    tables = [{k: c.copy() for k, c in estimate_columns(part).items()}
              for part in estimate_in_batches(motor, v, i, "ekf", config, time=t)]
    rounded = [{k: (c if k == "t" else round_to_digits(c, 8)) for k, c in table.items()}
               for table in tables]
    clock("writing alone, CSV 8 digits, compiled formatter",
          lambda: write_table_batches(folder / "a.csv", tables, digits=8, exact=("t",)))
    clock("writing alone, the same values, pyarrow's CSV writer",
          lambda: write_table_batches(folder / "b.csv", rounded))
    try:
        import polars as pl
    except ImportError:
        pl = None
    if pl is not None:
        frames = [pl.DataFrame(table) for table in rounded]

        def polars_csv():
            with open(folder / "c.csv", "wb") as sink:
                for k, frame in enumerate(frames):
                    frame.write_csv(sink, include_header=k == 0)

        clock("writing alone, the same values, polars write_csv", polars_csv)


    def pipeline(name, digits):
        stream = open_log(log_path)
        parts = ((p.stator_voltage, p.stator_current, p.time) for p in stream)
        batches = (estimate_columns(e) for e in
                   estimate_stream(motor, parts, "ekf", config, rows=stream.rows))
        write_table_batches(folder / name, batches, digits=digits, exact=("t",))

    clock("whole pipeline: read, estimate, write CSV 8 digits", lambda: pipeline("p.csv", 8))
    clock("whole pipeline, CSV every float64 exactly (--digits 17)",
          lambda: pipeline("q.csv", None))
    clock("whole pipeline, Parquet", lambda: pipeline("r.parquet", None))
    for path in folder.iterdir():
        path.unlink()
    folder.rmdir()
    print(f"{log_path}: {stream.rows} rows; numpy {np.__version__}")
    clock.show()


if __name__ == "__main__":
    main()
