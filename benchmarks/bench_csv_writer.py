"""imekf's compiled CSV formatter against pyarrow's CSV writer, on estimate-like columns.

The table of ``imekf estimate``: a time column written exactly and 13 float columns
rounded to ``--digits`` significant digits of their peak (or all exact at 17).
"pyarrow" is the fastest library route measured: each batch's columns rounded with NumPy
(:func:`imekf.io.tables.round_to_digits`) in this thread while one
``pyarrow.csv.CSVWriter`` writes the batch before in a thread of its own (as imekf's
writer thread). Both files are checked byte for byte equal. Prints the wall time of
each, alternating, best of ``--repeats``::

    python benchmarks/bench_csv_writer.py                # 1.25 M rows, 8 digits and exact
    python benchmarks/bench_csv_writer.py --rows 250000 --repeats 5
"""

from __future__ import annotations

import argparse
import filecmp
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from imekf.io.tables import round_to_digits, write_table_batches

NAMES = ("t", "i_alpha_hat", "i_beta_hat", "psi_alpha_hat", "psi_beta_hat", "omega_r_hat",
         "speed_rpm_hat", "flux_magnitude_hat", "flux_angle_hat", "p_i", "p_psi",
         "p_omega", "innovation_alpha", "innovation_beta")
BATCH = 65536


def columns(rows: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(1)
    data = {name: rng.normal(size=rows) * 10 for name in NAMES}
    data["t"] = np.arange(rows) * 1e-4
    return data


def batches(data):
    rows = len(data["t"])
    for start in range(0, rows, BATCH):
        yield {k: v[start:start + BATCH] for k, v in data.items()}


def ours(data, path: Path, digits: int | None) -> None:
    write_table_batches(path, batches(data), digits=digits, exact=("t",))


def arrow(data, path: Path, digits: int | None) -> None:
    schema = pa.schema([(name, pa.float64()) for name in NAMES])
    options = pacsv.WriteOptions(include_header=False)
    with pa.OSFile(str(path), "wb") as sink, ThreadPoolExecutor(1) as behind:
        sink.write((",".join(NAMES) + "\n").encode())
        writing = None
        with pacsv.CSVWriter(sink, schema, write_options=options) as writer:
            for batch in batches(data):
                if digits is not None:
                    batch = {k: v if k == "t" else round_to_digits(v, digits)
                             for k, v in batch.items()}
                if writing is not None:
                    writing.result()
                writing = behind.submit(writer.write_batch, pa.record_batch(batch))
            writing.result()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=1_250_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    data = columns(args.rows)
    with tempfile.TemporaryDirectory() as folder:
        a, b = Path(folder) / "ours.csv", Path(folder) / "arrow.csv"
        for digits in (8, None):
            best = {"ours": float("inf"), "pyarrow": float("inf")}
            ours(data, a, digits)  # warm: compiled code loaded, pages touched
            for _ in range(args.repeats):
                for name, write, path in (("ours", ours, a), ("pyarrow", arrow, b)):
                    start = time.perf_counter()
                    write(data, path, digits)
                    best[name] = min(best[name], time.perf_counter() - start)
            same = filecmp.cmp(a, b, shallow=False)
            label = f"{digits} digits" if digits else "exact"
            print(f"{args.rows} rows x {len(NAMES)} columns, {label}: imekf {best['ours']:.2f} s, "
                  f"pyarrow {best['pyarrow']:.2f} s ({best['pyarrow'] / best['ours']:.2f} x); "
                  f"files {'identical' if same else 'DIFFERENT'}")


if __name__ == "__main__":
    main()
