"""The phases of `imekf estimate` timed in one process: imports, reading, the compiled
code's loading, the estimator alone, and estimating with writing CSV (8 digits and
exact) and Parquet.

    python benchmarks/phases_estimate.py LOG.csv     # e.g. a log of bench_estimate.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    t0 = time.perf_counter()
    import imekf.cli.main  # noqa: F401
    from imekf.estimators.ekf import EkfConfig
    from imekf.estimators.record import estimate_in_batches
    from imekf.io.logs import read_log
    from imekf.io.tables import write_table_batches
    from imekf.motor.motor_file import load_motor
    from imekf.reports.estimate_report import EstimateSummary, estimate_columns, rounded_columns
    t1 = time.perf_counter()
    log = read_log(sys.argv[1])
    t2 = time.perf_counter()
    motor = load_motor("motulator-2.2kw")
    config = EkfConfig().at_sample_period(log.sample_period, "the log")
    v, i, t = log.stator_voltage, log.stator_current, log.time
    for _ in estimate_in_batches(motor, v[:16], i[:16], "ekf", config, time=t[:16]):
        pass
    t3 = time.perf_counter()

    def batches(digits):
        summary = EstimateSummary(len(t), log.measured_speed_rpm)
        for part in estimate_in_batches(motor, v, i, "ekf", config, time=t):
            columns = estimate_columns(part)
            summary.add(columns)
            yield rounded_columns(columns, digits)

    start = time.perf_counter()
    for _ in estimate_in_batches(motor, v, i, "ekf", config, time=t):
        pass
    alone = time.perf_counter() - start
    folder = Path(tempfile.mkdtemp(prefix="imekf-phases-"))
    times = {}
    for name, digits in (("est8.csv", 8), ("est17.csv", None), ("est.parquet", None)):
        start = time.perf_counter()
        write_table_batches(folder / name, batches(digits))
        times[name] = time.perf_counter() - start
        (folder / name).unlink()
    folder.rmdir()
    print(f"imports {t1 - t0:.2f} s, read_log {t2 - t1:.2f} s, load compiled code "
          f"{t3 - t2:.2f} s, estimator in batches alone {alone:.2f} s, estimate + columns "
          f"+ write CSV 8 digits {times['est8.csv']:.2f} s, CSV exact {times['est17.csv']:.2f} "
          f"s, Parquet {times['est.parquet']:.2f} s")


if __name__ == "__main__":
    main()
