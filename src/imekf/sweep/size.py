"""How big a study is, estimated from its file before any run is built, and the caps.

A study's runs are the product of its axes' lengths times its Monte Carlo count: a
typo (``linspace = [-30, 30, 1000]`` on three axes) makes 10^9 runs, whose inputs
alone would fill the memory long before the first run starts. The size is therefore
computed from the lengths and counts the file gives (:func:`estimate_size`), before
any grid value or run is built, and a study larger than the caps below is refused
(:func:`check_size`), naming the axis (or ``[monte_carlo] count``) that makes it so.
``imekf sweep --allow-large`` (``allow_large=True`` of
:func:`imekf.sweep.load_study`) lifts the caps for a study meant to be that big;
``--limit N`` counts only the N runs it runs.

The memory and disk figures are estimates of what the sweep keeps for its runs (the
runs' values, their result rows, the table, the part files); one run's own simulation
memory is bounded apart (:data:`imekf.scenarios.scenario.MAX_RUN_SAMPLES`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from imekf.errors import InputDataError

MAX_STUDY_RUNS = 100_000
"""Most runs of a study without ``--allow-large``. Ten times the largest study
measured (the 58 x 58 x 3 = 10,092-run version of ``detuning-rr-lm``: 3.0 minutes on
both cores of the reference machine at 56 runs/s, docs/sweep.md); 100,000 runs of 3 s
take half an hour there and hours on a loaded machine. The shipped studies have 507
and 200 runs."""

MAX_STUDY_MEMORY_BYTES = 2 * 2**30
"""Most memory (bytes) the sweep's bookkeeping of a study may need without
``--allow-large`` (:func:`estimate_size`): 2 GiB, a quarter of an 8 GB machine. At
:data:`MAX_STUDY_RUNS` the widest possible study (all 50 axes, all 14 metrics) needs
about 1 GB and the shipped studies' shape (3 axes, 5 metrics) 0.16 GB, so this cap is
a second guard behind the run cap (for rows wider than those)."""

MAX_STUDY_DISK_BYTES = 2 * 2**30
"""Most disk space (bytes) a study's parts and table may need without
``--allow-large`` (:func:`estimate_size`): 2 GiB. At :data:`MAX_STUDY_RUNS` the
widest study needs about 0.4 GB at the default chunk size, the shipped studies' shape
0.09 GB: a second guard behind the run cap, as the memory cap."""

BYTES_PER_RUN_VALUE = 64
"""Memory of one value of a run's inputs (a dict entry and its float), bytes: 297
bytes per run of 5 values and 745 of 12, measured with ``tracemalloc`` (Python 3.11)."""

BYTES_PER_ROW_VALUE = 70
"""Memory of one value of a result row (a dict entry and its float), bytes: 431 to
1,895 bytes per row of 9 to 28 values, measured as above."""

BYTES_PER_TABLE_VALUE = 24
"""Memory of one value in the Arrow tables built from the parts (8 bytes a column a
row, the parts' table and the sorted one, and the columns read back for the figures)."""

BYTES_PER_MESSAGE = 150
"""A run's message (a failed run's "lost control: steady speed ..." is about 120
characters), in memory and on disk."""

DISK_BYTES_PER_VALUE = 10
"""Parquet bytes of one value of a row: 56 bytes per row of 9 columns of random
floats and 245 of 28 columns (measured with pyarrow, Snappy), and each row is written
twice (its part and ``results.parquet``)."""

DISK_BYTES_PER_PART = 400
"""Parquet bytes of a part file besides its rows, per column (the footer and page
headers): 2,635 bytes for a one-row part of 9 columns, 7,950 of 28."""

PARTS_PER_WORKER = 4
"""Parts at least per worker in the estimate (:data:`imekf.sweep.execute.
MIN_CHUNKS_PER_WORKER`)."""


@dataclass(frozen=True)
class StudySize:
    """Runs of a study and what they need.

    Attributes
    ----------
    runs : int
        Runs counted (the study's, or the first ``limit`` of them).
    memory_bytes : int
        Estimated memory of the sweep's bookkeeping of those runs.
    disk_bytes : int
        Estimated disk space of their part files and ``results.parquet``.
    """

    runs: int
    memory_bytes: int
    disk_bytes: int


def estimate_size(runs: int, axes: int, metrics: int, steps_per_run: int,
                  chunk_steps: int, workers: int) -> StudySize:
    """The size of ``runs`` runs with ``axes`` axes and ``metrics`` metrics each.

    Parameters
    ----------
    runs : int
        Runs to count.
    axes, metrics : int
        Columns of the table besides run, draw, status and message.
    steps_per_run : int
        Sample periods of a run (for the number of parts at the default chunk size).
    chunk_steps : int
        Sample periods per chunk (:data:`imekf.sweep.execute.CHUNK_TARGET_STEPS`).
    workers : int
        Workers of this machine.
    """
    values = axes + metrics + 4
    memory = runs * ((axes + 2) * BYTES_PER_RUN_VALUE + values * BYTES_PER_ROW_VALUE
                     + values * BYTES_PER_TABLE_VALUE + BYTES_PER_MESSAGE)
    per_chunk = max(1, chunk_steps // max(1, steps_per_run))
    parts = min(runs, max(math.ceil(runs / per_chunk), PARTS_PER_WORKER * workers))
    disk = runs * 2 * (values * DISK_BYTES_PER_VALUE + BYTES_PER_MESSAGE) \
        + parts * values * DISK_BYTES_PER_PART
    return StudySize(int(runs), int(memory), int(disk))


def _bytes(n: int) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n} bytes"


def check_size(size: StudySize, factors: list[tuple[str, int]], where: str,
               limited: bool) -> None:
    """Refuse a study above :data:`MAX_STUDY_RUNS`, :data:`MAX_STUDY_MEMORY_BYTES` or
    :data:`MAX_STUDY_DISK_BYTES`.

    Parameters
    ----------
    size : StudySize
        From :func:`estimate_size`.
    factors : list of (key, length)
        What multiplies to the runs: ``("[axes] speed", 3)``, ``("[monte_carlo] count",
        200)``; the largest is named as the key that makes the study so big.
    where : str
        The study file, for the message.
    limited : bool
        Whether ``size`` counts only the first ``--limit`` runs.

    Raises
    ------
    InputDataError
        Naming the file, the key, the size, the cap and the override.
    """
    runs = (f"the first {size.runs:,} runs (--limit)" if limited
            else f"the study's {size.runs:,} runs")
    if size.runs > MAX_STUDY_RUNS:
        what = f"{runs} are more than MAX_STUDY_RUNS = {MAX_STUDY_RUNS:,}"
    elif size.memory_bytes > MAX_STUDY_MEMORY_BYTES:
        what = (f"{runs} need about {_bytes(size.memory_bytes)} of memory, more than "
                f"MAX_STUDY_MEMORY_BYTES = {_bytes(MAX_STUDY_MEMORY_BYTES)}")
    elif size.disk_bytes > MAX_STUDY_DISK_BYTES:
        what = (f"{runs} need about {_bytes(size.disk_bytes)} of disk, more than "
                f"MAX_STUDY_DISK_BYTES = {_bytes(MAX_STUDY_DISK_BYTES)}")
    else:
        return
    key = max(factors, key=lambda f: f[1])[0] if factors else "[axes]"
    product = " x ".join(f"{n:,}" for _, n in factors) or "1"
    raise InputDataError(
        f"{where} {key}: {what} (imekf.sweep.size; runs: {product}); shorten {key}, run "
        "a part with --limit N, or pass --allow-large if the study is meant to be that big")
