"""Running a study: chunks of runs on local threads or processes, or on a Dask cluster,
with each finished chunk written at once so that an interrupted study resumes.

Output folder::

    DIR/study.json          name, hash, size, axes, metrics and units of the study
    DIR/study.toml          the study file as given (shipped studies: its text)
    DIR/parts/runs-FIRST-LAST.parquet   one file per finished chunk (written atomically)
    DIR/results.parquet     every finished run, sorted by run (rewritten at the end)

The parts folder is itself one Parquet dataset (``pyarrow.dataset.dataset(DIR /
"parts")``); ``results.parquet`` is the same rows in one file. A resumed study
(``resume=True``) reads the parts, checks that they carry the same study hash,
and runs only the runs that are missing.

Chunks: :func:`chunk_runs` sizes them at about :data:`CHUNK_TARGET_STEPS` sample
periods of simulation (about a second of one core's work), so that the cost of
sending a chunk and writing its part is a small share of the work, and so that
there are at least :data:`MIN_CHUNKS_PER_WORKER` chunks per worker for balance.
Every chunk runs the same pure function (:func:`imekf.sweep.runs.run_chunk`)
wherever it runs, so the rows do not depend on where or in which order they ran.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from imekf.errors import InputDataError, ParameterError
from imekf.io.atomic import atomic_write, atomic_write_text
from imekf.scenarios.batch import default_workers
from imekf.sweep.runs import ChunkTask, chunk_task, run_chunk
from imekf.sweep.study import Study

CHUNK_TARGET_STEPS = 400_000
"""Sample periods of simulation per chunk: about 1 s of one core's work at the
drive loop's measured 0.4 to 0.5 million steps per second (docs/sweep.md), so a
Dask round trip of a few milliseconds is well under 5 % of a chunk."""
MIN_CHUNKS_PER_WORKER = 4
"""Chunks per worker at least (smaller chunks for small studies), so that the
last chunks do not leave workers idle for long."""
MODES = ("threads", "processes")
"""Local execution: threads over the compiled loop (it releases the GIL) or processes."""
AXIS_UNITS = {"speed": "rpm", "load": "rated torque", "drive.current_noise": "A",
              "noise": "A", "drive.sample_period": "s", "sample_period": "s"}
"""Units of the axes for the table's metadata (``estimator.``/``plant.``: percent)."""
CONNECT_TIMEOUT = 30.0
"""s to wait for a Dask scheduler to answer before giving up."""
PROGRESS_TYPE = Callable[[int, int, int], None]


@dataclass(frozen=True)
class SweepOutcome:
    """A finished (or limited) sweep.

    Attributes
    ----------
    table : pyarrow.Table
        Every finished run of the study (this session's and earlier ones'), by run.
    ran : int
        Runs computed in this session.
    wall_seconds : float
        Wall time of this session's runs, s (set-up excluded).
    compute_seconds : float
        Sum over chunks of the time spent inside the runs, s.
    workers : int
        Parallel workers (threads, processes or Dask worker threads).
    where : str
        ``threads``, ``processes`` or the scheduler's address.
    chunk_runs : int
        Runs per chunk.
    """

    table: pa.Table
    ran: int
    wall_seconds: float
    compute_seconds: float
    workers: int
    where: str
    chunk_runs: int

    @property
    def runs_per_second(self) -> float:
        """This session's runs per wall second."""
        return self.ran / self.wall_seconds if self.wall_seconds > 0 else math.nan

    @property
    def overhead_share(self) -> float:
        """Share of the workers' time not spent in runs: 1 - compute / (wall x workers)."""
        if self.wall_seconds <= 0:
            return math.nan
        return 1.0 - self.compute_seconds / (self.wall_seconds * self.workers)


def chunk_runs(study: Study, runs: int, workers: int) -> int:
    """Runs per chunk: about CHUNK_TARGET_STEPS sample periods, at least
    MIN_CHUNKS_PER_WORKER chunks per worker."""
    by_work = max(1, round(CHUNK_TARGET_STEPS / study.steps_per_run))
    by_balance = max(1, math.ceil(runs / (MIN_CHUNKS_PER_WORKER * max(1, workers))))
    return int(min(by_work, by_balance))


def _axis_type(values) -> pa.DataType:
    kinds = {type(v) for v in values}
    if kinds <= {bool}:
        return pa.bool_()
    if kinds <= {str}:
        return pa.string()
    if kinds <= {int}:
        return pa.int64()
    return pa.float64()


def table_schema(study: Study) -> pa.Schema:
    """Columns of the results: run, draw, axes, status, message, metrics."""
    columns = [pa.field("run", pa.int64()), pa.field("draw", pa.int64())]
    for name, values in study.grid.items():
        columns.append(pa.field(name, _axis_type(values)))
    for name, dist in study.monte_carlo.axes.items():
        columns.append(pa.field(name, pa.int64() if dist.kind == "integers" else pa.float64()))
    columns += [pa.field("status", pa.string()), pa.field("message", pa.string())]
    columns += [pa.field(m, pa.float64()) for m in study.metrics]
    units = {name: ("percent" if name.startswith(("estimator.", "plant.")) else
                    AXIS_UNITS.get(name, "")) for name in study.axis_names}
    metadata = {"imekf.study": study.name, "imekf.study_hash": study.source_hash,
                "imekf.axis_units": json.dumps(units)}
    return pa.schema(columns, metadata=metadata)


def _rows_table(rows: list[dict], schema: pa.Schema) -> pa.Table:
    return pa.Table.from_pylist(rows, schema=schema)


class ResultFolder:
    """The output folder of a study (layout in the module docstring)."""

    def __init__(self, path: str | Path, study: Study, resume: bool, study_text: str = ""):
        self.path = Path(path)
        self.study = study
        self.schema = table_schema(study)
        self.parts = self.path / "parts"
        self._check(resume)
        self.study_text = study_text

    def _check(self, resume: bool) -> None:
        path = self.path
        manifest = path / "study.json"
        if path.exists() and not path.is_dir():
            raise InputDataError(f"{path}: exists and is not a folder")
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text(encoding="utf-8"))
                old_hash = old["hash"]
            except (OSError, ValueError, KeyError):
                raise InputDataError(f"{manifest}: unreadable study record; choose another "
                                     "--out") from None
            if not resume:
                raise InputDataError(f"{path}: holds results of study '{old.get('name')}' "
                                     f"(hash {old_hash}); use --resume to continue it or "
                                     "choose another --out")
            if old_hash != self.study.source_hash:
                raise InputDataError(f"{path}: holds results of another study (hash "
                                     f"{old_hash}, this one {self.study.source_hash}); "
                                     "results of two studies are never mixed: choose "
                                     "another --out")
        elif path.is_dir() and any(path.iterdir()):
            raise InputDataError(f"{path}: folder is not empty and holds no study; choose "
                                 "another --out")
        parent = path.parent if not path.exists() else path
        while not parent.exists():
            parent = parent.parent
        if not os.access(parent, os.W_OK):
            raise InputDataError(f"{path}: cannot write there (permission denied)")

    def open(self) -> None:
        """Create the folder and write the study record (first session only)."""
        self.parts.mkdir(parents=True, exist_ok=True)
        manifest = self.path / "study.json"
        if not manifest.exists():
            study = self.study
            from imekf import __version__

            record = {
                "name": study.name, "description": study.description,
                "imekf_version": __version__,
                "hash": study.source_hash, "runs": study.size,
                "grid": {k: list(v) for k, v in study.grid.items()},
                "monte_carlo": {"count": study.monte_carlo.count,
                                "seed": study.monte_carlo.seed,
                                "axes": {k: {"distribution": d.kind,
                                             "parameters": list(d.parameters)}
                                         for k, d in study.monte_carlo.axes.items()}},
                "metrics": list(study.metrics), "main_axes": list(study.main_axes),
                "failure_tolerance_rpm": study.failure_tolerance_rpm,
                "units": json.loads(self.schema.metadata[b"imekf.axis_units"]),
            }
            if self.study_text:
                atomic_write_text(self.path / "study.toml", self.study_text)
            atomic_write_text(manifest, json.dumps(record, indent=2) + "\n")

    def done(self) -> pa.Table:
        """Every run in the parts (an empty table when there are none)."""
        tables = []
        if self.parts.is_dir():
            for part in sorted(self.parts.glob("runs-*.parquet")):
                table = pq.read_table(part)
                meta = table.schema.metadata or {}
                if meta.get(b"imekf.study_hash", b"").decode() != self.study.source_hash:
                    raise InputDataError(f"{part}: belongs to another study; choose another "
                                         "--out")
                tables.append(table.cast(self.schema))
        if not tables:
            return self.schema.empty_table()
        table = pa.concat_tables(tables)
        return table.sort_by("run")

    def write_part(self, rows: list[dict]) -> None:
        """Write a finished chunk (atomically)."""
        table = _rows_table(rows, self.schema)
        runs = [r["run"] for r in rows]
        path = self.parts / f"runs-{min(runs):07d}-{max(runs):07d}.parquet"
        with atomic_write(path) as tmp:
            pq.write_table(table, tmp)

    def write_results(self, table: pa.Table) -> Path:
        """All finished runs in one file."""
        path = self.path / "results.parquet"
        with atomic_write(path) as tmp:
            pq.write_table(table, tmp)
        return path


def _check_local(workers: int | None, mode: str) -> int:
    if mode not in MODES:
        raise ParameterError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    if workers is None:
        return default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(f"workers must be a positive integer, got {workers!r}")
    return workers


def _chunks(todo: list[dict], size: int) -> list[list[dict]]:
    return [todo[k:k + size] for k in range(0, len(todo), size)]


def run_study(study: Study, out: str | Path | None = None, *, limit: int | None = None,
              resume: bool = False, scheduler: str | None = None, workers: int | None = None,
              mode: str = "threads", chunk: int | None = None,
              progress: PROGRESS_TYPE | None = None, study_text: str = "") -> SweepOutcome:
    """Run a study (or its first ``limit`` runs) and return its table.

    Parameters
    ----------
    study : Study
        From :func:`imekf.sweep.load_study`.
    out : path, optional
        Output folder (layout in the module docstring); None keeps the results in
        memory only (no resume).
    limit : int, optional
        Run only the first ``limit`` runs of the study (a quick look; a later
        ``resume`` with a larger limit or none continues).
    resume : bool
        Continue the study in ``out`` (refused if ``out`` holds another study).
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``); None: this
        machine.
    workers : int, optional
        Local threads or processes (default one per core); ignored with a scheduler.
    mode : str
        ``threads`` (default) or ``processes`` (:data:`MODES`).
    chunk : int, optional
        Runs per chunk (default :func:`chunk_runs`).
    progress : callable, optional
        Called as ``progress(done, total, failures)`` after each chunk (counts of
        runs, including earlier sessions' when resuming).
    study_text : str
        The study file's text, copied into ``out``.

    Returns
    -------
    SweepOutcome
    """
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int)
                              or limit < 1):
        raise ParameterError(f"limit must be a positive integer, got {limit!r}")
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int)
                              or chunk < 1):
        raise ParameterError(f"chunk must be a positive integer, got {chunk!r}")
    if resume and out is None:
        raise ParameterError("resume needs an output folder")
    local_workers = _check_local(workers, mode)
    folder = ResultFolder(out, study, resume, study_text) if out is not None else None
    all_runs = study.runs()
    wanted = all_runs if limit is None else all_runs[:limit]
    previous = folder.done() if folder is not None else table_schema(study).empty_table()
    done_ids = set(previous.column("run").to_pylist())
    todo = [r for r in wanted if r["run"] not in done_ids]
    failures = sum(1 for s in previous.column("status").to_pylist() if s != "ok")
    total = len(wanted)
    already = len([r for r in wanted if r["run"] in done_ids])
    if scheduler is not None:
        client = _dask_client(scheduler)  # before anything is written: it may fail
        n_workers = max(1, sum(client.nthreads().values()))
        where = scheduler
    else:
        client = None
        n_workers = local_workers
        where = mode
    if folder is not None:
        folder.open()
    size = chunk if chunk is not None else chunk_runs(study, len(todo), n_workers)
    chunks = _chunks(todo, size)
    tasks = [chunk_task(study, c) for c in chunks]
    new_rows: list[dict] = []
    counter = {"done": already, "failures": failures, "compute": 0.0}
    schema = table_schema(study)

    def finished(rows: list[dict], seconds: float) -> None:
        if folder is not None:
            folder.write_part(rows)
        new_rows.extend(rows)
        counter["done"] += len(rows)
        counter["failures"] += sum(1 for r in rows if r["status"] != "ok")
        counter["compute"] += seconds
        if progress is not None:
            progress(counter["done"], total, counter["failures"])

    if progress is not None:
        progress(counter["done"], total, counter["failures"])
    start = time.perf_counter()
    try:
        if not tasks:
            pass
        elif client is not None:
            _run_dask(client, tasks, finished)
        elif mode == "threads":
            _run_threads(tasks, local_workers, finished)
        else:
            _run_processes(tasks, local_workers, finished)
    finally:
        wall = time.perf_counter() - start
        if client is not None:
            client.close()
        if folder is not None and (new_rows or not (folder.path / "results.parquet").exists()):
            table = folder.done()
            folder.write_results(table)
    if folder is not None:
        table = folder.done()
    else:
        table = _rows_table(new_rows, schema).sort_by("run") if new_rows else schema.empty_table()
    return SweepOutcome(table, len(new_rows), wall, counter["compute"], n_workers, where, size)


def _run_threads(tasks: list[ChunkTask], workers: int, finished) -> None:
    # the first run alone first: it compiles (or loads) the loop before the threads start
    first = tasks[0]
    head = ChunkTask(first.scenario, first.log, first.metrics, first.failure_tolerance_rpm,
                     first.runs[:1])
    finished(*run_chunk(head))
    rest = [ChunkTask(first.scenario, first.log, first.metrics, first.failure_tolerance_rpm,
                      first.runs[1:])] if len(first.runs) > 1 else []
    _run_pool(ThreadPoolExecutor(max_workers=workers), rest + tasks[1:], finished)


def _run_processes(tasks: list[ChunkTask], workers: int, finished) -> None:
    import multiprocessing

    # forkserver: a clean server process (no threads of this one) imports the engine once
    # and forks the workers from it, instead of each worker importing numba and pyarrow
    # anew ("spawn"); plain "fork" of this process would copy its threads' locks
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["imekf.sweep.runs"])
    else:  # pragma: no cover - not on Linux
        context = multiprocessing.get_context("spawn")
    _run_pool(ProcessPoolExecutor(max_workers=workers, mp_context=context), tasks, finished)


def _run_pool(pool, tasks: list[ChunkTask], finished) -> None:
    """Keep the pool busy with at most 2 x workers chunks in flight; write them as they end."""
    pending = set()
    queue = list(reversed(tasks))
    limit = 2 * pool._max_workers  # noqa: SLF001 -- the executors' own size
    try:
        while queue or pending:
            while queue and len(pending) < limit:
                pending.add(pool.submit(run_chunk, queue.pop()))
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            # keep every chunk that finished before raising a failed one's error
            failed = [f for f in done if f.exception() is not None]
            for future in done:
                if future.exception() is None:
                    finished(*future.result())
            if failed:
                failed[0].result()
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _dask_client(address: str):
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - dask is a dependency
        raise ParameterError("--scheduler needs the dask and distributed packages "
                             "(pip install 'imekf[dask]')") from None
    try:
        return Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputDataError(f"scheduler {address}: cannot connect ({exc})") from None


def _run_dask(client, tasks: list[ChunkTask], finished) -> None:
    from distributed import as_completed

    futures = [client.submit(run_chunk, task, pure=False) for task in tasks]
    try:
        with client.as_current():
            for future in as_completed(futures):
                finished(*future.result())
    except BaseException:
        client.cancel(futures)
        raise


def run_tasks(tasks: list[ChunkTask], *, scheduler: str | None = None,
              workers: int | None = None, mode: str = "threads") -> list[dict]:
    """Run chunk tasks (any runs, not a study's grid) here or on Dask; rows in task order.

    The engine of :func:`run_study` without its output folder: what ``imekf tune
    --scenarios`` scores a generation of candidates with.

    Parameters
    ----------
    tasks : list of ChunkTask
        Each with its base scenario, metrics and runs (value dicts with a ``run`` key).
    scheduler, workers, mode
        As :func:`run_study`.

    Returns
    -------
    list of dict
        One row per run (status, message, metrics), in the order of the tasks' runs.
    """
    order = [values["run"] for task in tasks for values in task.runs]
    rows: dict = {}

    def finished(chunk_rows, _seconds):
        for row in chunk_rows:
            rows[row["run"]] = row

    if not tasks:
        return []
    if scheduler is not None:
        client = _dask_client(scheduler)
        try:
            _run_dask(client, tasks, finished)
        finally:
            client.close()
    else:
        count = _check_local(workers, mode)
        if count == 1:
            for task in tasks:
                finished(*run_chunk(task))
        elif mode == "threads":
            _run_threads(tasks, count, finished)
        else:
            _run_processes(tasks, count, finished)
    return [rows[k] for k in order]
