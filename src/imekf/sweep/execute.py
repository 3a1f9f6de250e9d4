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
and runs only the runs that are missing; a part that cannot be read (empty,
truncated, garbage) is removed with a note and its runs are run again. The folder,
``parts/``, ``study.toml`` and ``study.json`` are created together or not at all
(:class:`imekf.io.atomic.FileSet`), so that a failure at any point (a full disk
included) leaves a folder that is either absent or continued by ``resume``.

Chunks: :func:`chunk_runs` sizes them at about :data:`CHUNK_TARGET_STEPS` sample
periods of simulation (about a second of one core's work), so that the cost of
sending a chunk and writing its part is a small share of the work, and so that
there are at least :data:`MIN_CHUNKS_PER_WORKER` chunks per worker for balance.
Every chunk runs the same pure function (:func:`imekf.sweep.runs.run_chunk`)
wherever it runs, so the rows do not depend on where or in which order they ran.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
import re
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from imekf.errors import InputDataError, ParameterError
from imekf.io.atomic import FileSet, atomic_write, process_alive, temporary_writer
from imekf.precompiled import compile_seconds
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
AXIS_UNITS = {"speed": "rpm", "load": "rated torque", "drive.sensing.current_noise": "A",
              "noise": "A", "drive.sample_period": "s", "sample_period": "s"}
"""Units of the axes for the table's metadata (``estimator.``/``plant.``: percent)."""
CONNECT_TIMEOUT = 30.0
"""s to wait for a Dask scheduler to answer before giving up."""
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
"""Address schemes of ``dask.distributed`` (its ``distributed.comm`` backends)."""
PROGRESS_TYPE = Callable[[int, int, int], None]
NOTE_TYPE = Callable[[str], None]
_HOST = re.compile(r"^(\[[0-9A-Fa-f:.%a-z]+\]|[A-Za-z0-9_]([A-Za-z0-9._-]*[A-Za-z0-9_])?)$")


def check_scheduler_address(address, label: str = "scheduler") -> str:
    """``address`` if it has the form of a Dask scheduler's address, else ParameterError.

    ``SCHEME://HOST:PORT`` with a scheme of :data:`SCHEDULER_SCHEMES` (``tcp://10.0.0.5:8786``,
    ``tls://[::1]:8786``), or ``inproc://HOST/PID/N``; checked before anything connects
    (``distributed`` would take ``foo`` as ``tcp://foo`` and fail in its own words).
    """
    def refuse(why: str) -> ParameterError:
        return ParameterError(
            f"{label} {address!r}: {why}; give SCHEME://HOST:PORT with SCHEME one of "
            f"{', '.join(SCHEDULER_SCHEMES)}, e.g. tcp://10.0.0.5:8786")

    if not isinstance(address, str) or not address.strip():
        raise refuse("empty address")
    if address != address.strip() or any(c.isspace() for c in address):
        raise refuse("spaces in the address")
    scheme, sep, loc = address.partition("://")
    if not sep:
        raise refuse("not an address (no SCHEME://)")
    if scheme not in SCHEDULER_SCHEMES:
        raise refuse(f"unknown scheme {scheme!r}")
    if scheme == "inproc":
        if not re.fullmatch(r"[^/]+/\d+/\d+", loc):
            raise refuse("an inproc address is inproc://HOST/PID/N")
        return address
    if loc.startswith("["):
        host, bracket, port = loc.partition("]")
        host += bracket
        if not port.startswith(":"):
            raise refuse("no port")
        port = port[1:]
    else:
        host, colon, port = loc.rpartition(":")
        if not colon:
            raise refuse("no port")
    if not host:
        raise refuse("no host")
    if not _HOST.match(host):
        raise refuse(f"{host!r} is not a host name or IP address")
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise refuse(f"port {port!r} is not a number 1 to 65535")
    return address


def _note(text: str) -> None:
    print(f"note: {text}", file=sys.stderr)


def finished_runs(path: str | Path) -> int:
    """Runs in the readable parts of the output folder ``path`` (0 if none)."""
    count = 0
    for part in sorted((Path(path) / "parts").glob("runs-*.parquet")):
        with contextlib.suppress(OSError, pa.ArrowException):
            count += pq.read_metadata(part).num_rows
    return count


@dataclass(frozen=True)
class SweepOutcome:
    """A finished (or limited) sweep.

    Attributes
    ----------
    table : pyarrow.Table
        Every finished run of the study (this call's and earlier calls'), by run.
    ran : int
        Runs computed in this call.
    wall_seconds : float
        Wall time of this call's runs, s (set-up and this process's time in Numba's
        compiler excluded; the first run runs here first, so that local workers load
        the compiled loop from the cache).
    compute_seconds : float
        Sum over chunks of the time spent inside the runs, s (the compiler's time
        excluded).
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
        """This call's runs per wall second."""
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
            except (OSError, ValueError, KeyError, TypeError):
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
            if os.path.lexists(self.parts) and not self.parts.is_dir():
                raise InputDataError(f"{self.parts}: is not a folder (the study's parts "
                                     "folder); choose another --out")
        elif path.is_dir() and not _unstarted(path):
            raise InputDataError(f"{path}: folder is not empty and holds no study; choose "
                                 "another --out")
        parent = path.parent if not path.exists() else path
        while not parent.exists():
            parent = parent.parent
        if not os.access(parent, os.W_OK):
            raise InputDataError(f"{path}: cannot write there (permission denied)")

    def open(self) -> None:
        """Create the folder, its parts folder and the study record, all or nothing (the
        study's first call only: a failure, a full disk included, leaves none of them)."""
        manifest = self.path / "study.json"
        if manifest.exists():
            self.parts.mkdir(exist_ok=True)
            return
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
        with FileSet() as files:
            files.folder(self.parts)
            if self.study_text:
                files.write_text(self.path / "study.toml", self.study_text)
            files.write_text(manifest, json.dumps(record, indent=2) + "\n")

    def scan(self) -> tuple[pa.Table, list[tuple[Path, str]]]:
        """Every run in the readable parts (sorted by run; an empty table when there are
        none), and the parts that cannot be read, with why.

        A part that is not a Parquet table of this study's columns (empty, truncated,
        garbage) is *damaged*: the command writes each part atomically, so it was damaged
        afterwards (a disk fault, a copy cut short). A readable part of another study is
        an error: that file is not this study's.
        """
        tables = []
        damaged = []
        if self.parts.is_dir():
            for part in sorted(self.parts.glob("runs-*.parquet")):
                data = part.read_bytes()  # an OSError (permission, a folder) names the file
                try:
                    table = pq.read_table(pa.BufferReader(data))
                except (pa.ArrowException, OSError, ValueError) as exc:
                    damaged.append((part, _reason(exc)))
                    continue
                meta = table.schema.metadata or {}
                if meta.get(b"imekf.study_hash", b"").decode(errors="replace") \
                        != self.study.source_hash:
                    raise InputDataError(f"{part}: belongs to another study; choose another "
                                         "--out")
                try:
                    tables.append(table.select(self.schema.names).cast(self.schema))
                except (pa.ArrowException, KeyError, ValueError) as exc:
                    damaged.append((part, _reason(exc)))
        if not tables:
            return self.schema.empty_table(), damaged
        return pa.concat_tables(tables).sort_by("run"), damaged

    def done(self) -> pa.Table:
        """Every run in the readable parts (an empty table when there are none)."""
        return self.scan()[0]

    def remove_damaged(self, damaged: list[tuple[Path, str]], note: NOTE_TYPE) -> None:
        """Delete damaged parts (:meth:`scan`), one note each: their runs run again.

        Deleted rather than refused: a part is the command's own file, and its runs are
        a pure function of the study (the same rows bit for bit when run again), so
        nothing is lost but their time; refusing would only make the user delete the
        file by hand. The note names the file, so the damage is not hidden.
        """
        for part, reason in damaged:
            part.unlink(missing_ok=True)
            note(f"{part}: unreadable ({reason}); removed, its runs are run again")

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


def _unstarted(path: Path) -> bool:
    """Whether a folder without a study record holds nothing of anyone's: nothing but a
    killed writer's temporaries, or what a process killed (SIGKILL) amid the few renames
    that create a study's folder leaves (``study.toml`` and an empty ``parts``)."""
    names = set()
    for entry in path.iterdir():
        writer = temporary_writer(entry.name)
        if writer is not None:
            if process_alive(writer):
                return False  # another process is writing there
        elif entry.name == "parts" and entry.is_dir() and not entry.is_symlink():
            if any(entry.iterdir()):
                return False
            names.add("parts")
        elif entry.name == "study.toml" and entry.is_file():
            names.add("study.toml")
        else:
            return False
    # a study.toml alone may be anyone's; with the empty parts folder beside it, it is
    # the copy of a creation cut short (the parts folder is made first)
    return "study.toml" not in names or "parts" in names


def _reason(exc: BaseException) -> str:
    """The first line of a reader's error, without pyarrow's "Could not open ...: "."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    text = re.sub(r"^Could not open Parquet input source '[^']*': ", "", text)
    return text.split(". ")[0].rstrip(".")[:120]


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
              progress: PROGRESS_TYPE | None = None, study_text: str = "",
              note: NOTE_TYPE | None = None) -> SweepOutcome:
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
        Continue the study in ``out`` (refused if ``out`` holds another study). A part
        that cannot be read is removed (a ``note``) and its runs are run again.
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
        runs, including earlier calls' when resuming).
    study_text : str
        The study file's text, copied into ``out``.
    note : callable, optional
        Called with the text of a note (a damaged part removed); default: a ``note:``
        line on stderr.

    Returns
    -------
    SweepOutcome

    Notes
    -----
    Each finished chunk is written at once. On any exception (a full disk, Ctrl-C,
    SIGTERM) the chunks written so far stay, ``results.parquet`` is brought up to date
    if it can be, and the folder can be continued with ``resume=True``.
    """
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int)
                              or limit < 1):
        raise ParameterError(f"limit must be a positive integer, got {limit!r}")
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int)
                              or chunk < 1):
        raise ParameterError(f"chunk must be a positive integer, got {chunk!r}")
    if resume and out is None:
        raise ParameterError("resume needs an output folder")
    if scheduler is not None:
        check_scheduler_address(scheduler)
    note = _note if note is None else note
    local_workers = _check_local(workers, mode)
    folder = ResultFolder(out, study, resume, study_text) if out is not None else None
    wanted = study.runs(limit)
    previous, damaged = (folder.scan() if folder is not None
                         else (table_schema(study).empty_table(), []))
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
    try:
        if folder is not None:
            folder.open()
            folder.remove_damaged(damaged, note)
    except BaseException:
        if client is not None:
            client.close()
        raise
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

    start, compiled = time.perf_counter(), compile_seconds()
    try:
        if progress is not None:
            progress(counter["done"], total, counter["failures"])
        if not tasks:
            pass
        elif client is not None:
            _run_dask(client, tasks, finished)
        elif mode == "threads":
            _run_threads(tasks, local_workers, finished)
        else:
            _run_processes(tasks, local_workers, finished)
    except BaseException:
        # the parts written are the study's record; the table is brought up to date if
        # the disk allows (a resume rebuilds it anyway), without hiding the first error
        if client is not None:
            with contextlib.suppress(Exception):
                client.close()
        if folder is not None and new_rows:
            with contextlib.suppress(OSError, pa.ArrowException):
                folder.write_results(folder.done())
        raise
    wall = time.perf_counter() - start - (compile_seconds() - compiled)
    if client is not None:
        client.close()
    if folder is not None:
        table = folder.done()
        folder.write_results(table)
    else:
        table = _rows_table(new_rows, schema).sort_by("run") if new_rows else schema.empty_table()
    return SweepOutcome(table, len(new_rows), wall, counter["compute"], n_workers, where, size)


def _first_run_alone(tasks: list[ChunkTask], finished) -> list[ChunkTask]:
    """Run the first run in this process and return the tasks left: it compiles the loop
    (or loads it from the cache) once, here, before the workers start, so that they load
    it from the cache and the compiler's time is this process's
    (:func:`imekf.precompiled.compile_seconds`)."""
    first = tasks[0]
    head = ChunkTask(first.scenario, first.log, first.metrics, first.failure_tolerance_rpm,
                     first.runs[:1])
    finished(*run_chunk(head))
    rest = [ChunkTask(first.scenario, first.log, first.metrics, first.failure_tolerance_rpm,
                      first.runs[1:])] if len(first.runs) > 1 else []
    return rest + tasks[1:]


def _run_threads(tasks: list[ChunkTask], workers: int, finished) -> None:
    _run_pool(ThreadPoolExecutor(max_workers=workers), _first_run_alone(tasks, finished),
              finished)


def _run_processes(tasks: list[ChunkTask], workers: int, finished) -> None:
    import multiprocessing

    tasks = _first_run_alone(tasks, finished)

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
    order: dict = {}
    submitted = itertools.count()  # each future's place (len(order) shrinks as they end)
    limit = 2 * pool._max_workers  # noqa: SLF001 -- the executors' own size
    try:
        while queue or pending:
            while queue and len(pending) < limit:
                future = pool.submit(run_chunk, queue.pop())
                order[future] = next(submitted)
                pending.add(future)
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            done = sorted(done, key=order.pop)  # chunks that finished together: in order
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
    check_scheduler_address(address)
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - dask is a dependency
        raise ParameterError("--scheduler needs the dask and distributed packages "
                             "(pip install 'imekf[dask]')") from None
    try:
        return Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 -- any failure of distributed's to connect
        reason = " ".join(str(exc).split()) or type(exc).__name__
        _drop_failed_client(exc, Client)
        raise InputDataError(f"scheduler {address}: cannot connect ({reason})") from None


def _drop_failed_client(exc: BaseException, client_type) -> None:
    """Close the Client that a failed ``Client(...)`` left half made, and free it.

    The constructor's frame (in the error's traceback) holds it; left there, it is
    garbage collected at some later time and its ``__del__`` waits for a scheduler that
    never answers, then prints a traceback ("Exception ignored in Client.__del__").
    """
    import traceback

    tb = exc.__traceback__
    while tb is not None:
        client = tb.tb_frame.f_locals.get("self")
        if isinstance(client, client_type):
            with contextlib.suppress(Exception):
                client.status = "closed"  # its close() (and __del__) now returns at once
                client._loop_runner.stop()  # noqa: SLF001 -- the loop thread it started
            break
        tb = tb.tb_next
    traceback.clear_frames(exc.__traceback__)
    exc.__traceback__ = None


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
