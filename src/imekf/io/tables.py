"""Writing and reading column tables (CSV or Parquet) of simulation and estimator results.

The format follows the file suffix: ``.csv`` (comma separated, a header row,
floats written with the shortest text that reads back to the identical
float64) or ``.parquet`` / ``.pq`` (typed, compressed). Files are written
atomically: an interrupted or failing write never leaves a partial file.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import queue
import threading
from collections.abc import Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from imekf.errors import InputDataError, ParameterError
from imekf.io import _csv
from imekf.io.atomic import atomic_write
from imekf.precompiled import fast

__all__ = ["TABLE_SUFFIXES", "read_table", "round_to_digits", "write_table",
           "write_table_batches"]

TABLE_SUFFIXES = (".csv", ".parquet", ".pq")
"""Accepted file suffixes (case-insensitive)."""

_CSV_BATCH_ROWS = 8192  # rows per batch of pyarrow's CSV writer (larger is slower)
_CSV_SLICE_ROWS = 1 << 16  # rows formatted per task when several threads format
_CSV_MAX_WORKERS = 4


def round_to_digits(values: npt.ArrayLike, digits: int, peak: float | None = None
                    ) -> np.ndarray:
    """Float values rounded to ``digits`` significant digits at the largest magnitude.

    Every value is rounded to the same decimal place, that of the ``digits``-th
    significant digit of ``max |values|`` (so a column keeps one absolute
    resolution: with 8 digits, a speed column peaking at 1444.6 rpm is written to
    1e-4 rpm everywhere). The result is the float64 nearest that decimal, so the
    CSV writer (shortest round-trip text) writes at most about ``digits`` digits
    and reads back exactly what was rounded; the rounding error is at most half
    that resolution, 0.5 * 10**(1 - digits) of the largest magnitude.

    Parameters
    ----------
    values : array_like, 1-D
        Floats (non-finite values are kept as they are).
    digits : int
        Significant digits, 1 to 17.
    peak : float, optional
        The largest magnitude to take (of the whole column when ``values`` is a
        part of it); by default that of ``values``.

    Returns
    -------
    numpy.ndarray
        New array; ``values`` unchanged. All-zero or all-non-finite input,
        integer input and columns whose rounding place is beyond 10**-22 or
        10**22 (a peak below about 1e-15 or above 1e22) are returned as a copy,
        unrounded.
    """
    array = np.asarray(values)
    decimals = _rounding_place(array, digits, peak)
    return array.copy() if decimals is None else np.round(array, decimals)


def _rounding_place(array: np.ndarray, digits: int, peak: float | None = None) -> int | None:
    """The decimal place :func:`round_to_digits` rounds ``array`` to, or None when it
    leaves the values as they are."""
    if not 1 <= digits <= 17:
        raise ParameterError(f"round_to_digits: digits must be 1 to 17, got {digits}")
    if array.dtype.kind != "f" or array.size == 0:
        return None
    if peak is None:
        finite = array[np.isfinite(array)]
        largest = float(np.max(np.abs(finite))) if finite.size else 0.0
    else:
        largest = abs(float(peak))
    if largest == 0.0:
        return None
    decimals = digits - 1 - int(np.floor(np.log10(largest)))
    if not -22 <= decimals <= 22:  # 10**decimals inexact: the result would not be the
        return None                 # float nearest the decimal (peaks below ~1e-15, > 1e22)
    return decimals


def _format_of(path: Path) -> str:
    """Return "csv" or "parquet" from the suffix, or "" if it is not accepted."""
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return "csv"
    if suffix in (".parquet", ".pq"):
        return "parquet"
    return ""


def _accepted() -> str:
    return ", ".join(repr(s) for s in TABLE_SUFFIXES)


def write_table(
    path: str | os.PathLike[str],
    columns: Mapping[str, npt.ArrayLike],
    *,
    durable: bool = True,
) -> Path:
    """Write equal-length 1-D columns to a CSV or Parquet file, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; ``.csv`` writes CSV, ``.parquet`` or ``.pq`` writes Parquet.
        An existing file is replaced only once the new one is complete.
    columns : mapping of str to array_like
        Column name to 1-D values (numbers, booleans or strings), in the order
        they should appear. Units are the caller's (put them in the names, e.g.
        ``speed_rpm``). Names must be non-empty, without leading or trailing
        whitespace (readers strip it) and without line breaks.
    durable : bool, optional
        Flush the file to disk before it replaces ``path`` (default true).

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ParameterError
        Unknown suffix, no columns, a bad column name, a column that is not
        1-D, columns of different lengths, or values the format cannot store.

    Notes
    -----
    CSV floats are written with the shortest representation that parses back
    to the same float64 (``0.1``, ``0.3333333333333333``, ``1e-300``), so
    :func:`read_table` returns them bit for bit, ``nan``, ``inf`` and ``-0``
    included.
    """
    target = Path(path)
    kind = _format_of(target)
    if not kind:
        raise ParameterError(
            f"write_table: {os.fspath(path)}: unknown suffix {target.suffix!r}; "
            f"use one of {_accepted()}"
        )
    table = _to_arrow(columns, os.fspath(path))
    with atomic_write(target, durable=durable) as temp:
        try:
            if kind == "parquet":
                import pyarrow.parquet as pq  # loaded for Parquet only

                pq.write_table(table, temp)
            else:
                _write_csv(table, temp)
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError) as exc:
            raise ParameterError(
                f"write_table: {os.fspath(path)}: cannot write as {kind}: {exc}"
            ) from None
    return target


def _to_arrow(columns: Mapping[str, npt.ArrayLike], label: str, copy: bool = False
              ) -> pa.Table:
    """Validate the columns and build a pyarrow table (of copies of the values when
    ``copy``: pyarrow takes NumPy's memory as is, which a caller may reuse)."""
    arrays: dict[str, pa.Array] = {}
    for name, array in _checked_arrays(columns, label).items():
        try:
            arrays[name] = pa.array(array.copy() if copy else array)
        except (pa.ArrowException, TypeError, ValueError) as exc:
            raise ParameterError(
                f"write_table: {label}: column {name!r} (dtype {array.dtype}) cannot be "
                f"stored: {exc}"
            ) from None
    return pa.table(arrays)


def _checked_arrays(columns: Mapping[str, npt.ArrayLike], label: str) -> dict[str, np.ndarray]:
    """The columns as 1-D NumPy arrays of one length, their names checked."""
    if not isinstance(columns, Mapping) or not columns:
        raise ParameterError(f"write_table: {label}: columns must be a non-empty mapping")
    arrays: dict[str, np.ndarray] = {}
    length: int | None = None
    first = ""
    for name, values in columns.items():
        if not isinstance(name, str) or not name or name != name.strip():
            raise ParameterError(
                f"write_table: {label}: column name {name!r} must be a non-empty string "
                "without leading or trailing whitespace"
            )
        if "\n" in name or "\r" in name:
            raise ParameterError(f"write_table: {label}: column name {name!r} has a line break")
        array = np.asarray(values)
        if array.ndim != 1:
            raise ParameterError(
                f"write_table: {label}: column {name!r} has shape {array.shape}, expected 1-D"
            )
        if length is None:
            length, first = array.shape[0], name
        elif array.shape[0] != length:
            raise ParameterError(
                f"write_table: {label}: column {name!r} has {array.shape[0]} values but "
                f"column {first!r} has {length}"
            )
        arrays[name] = array
    return arrays


def _write_csv(table: pa.Table, path: Path) -> None:
    """Write ``table`` as CSV with a plain header row (names quoted only when needed)."""
    with pa.OSFile(str(path), "wb") as sink, _CsvRows(sink, table.column_names) as rows:
        rows.write(table)


class _CsvRows:
    """Rows of CSV appended to an open sink, after one header row.

    Tables are cut into slices that a few threads format into memory (pyarrow's
    writer, or the compiled formatter) while a thread of its own writes them out in
    order and this one goes on making the next table (at most ``2 * workers`` slices
    are held at a time). The rows are complete once the ``with`` block ends without an
    error.
    """

    def __init__(self, sink, names: list[str]) -> None:
        header = io.StringIO()
        csv.writer(header, lineterminator="\n").writerow(names)
        sink.write(header.getvalue().encode("utf-8"))
        self.sink = sink
        self.options = pacsv.WriteOptions(include_header=False, batch_size=_CSV_BATCH_ROWS)
        self.workers = min(_CSV_MAX_WORKERS, os.cpu_count() or 1)
        self.pool = ThreadPoolExecutor(max_workers=self.workers) if self.workers > 1 else None
        self.buffers = _Buffers(2 * self.workers + 2)
        self.behind = _InOrder(2 * self.workers) if self.pool is not None else None

    def __enter__(self) -> _CsvRows:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if self.pool is None:
            return
        try:
            self.behind.__exit__(kind, value, traceback)  # the rows written (or dropped)
        finally:
            self.pool.shutdown(wait=True, cancel_futures=True)

    def _later(self, work, *task) -> None:
        """Format ``task`` in the pool; write the result in order in the writer thread."""
        future = self.pool.submit(work, *task)
        self.behind.submit(lambda: self._write(future.result()))

    def _render(self, table: pa.Table) -> pa.Buffer:
        buffer = pa.BufferOutputStream()
        pacsv.write_csv(table, buffer, write_options=self.options)
        return buffer.getvalue()

    def write_numbers(self, arrays: dict[str, np.ndarray], digits: int | None,
                      exact: frozenset[str]) -> None:
        """Append the rows of ``arrays`` (numbers) by the compiled formatter: with
        ``digits``, the float columns but ``exact`` rounded to ``digits`` significant
        digits of their largest magnitude here; the others as pyarrow's CSV writer writes
        them (float64 by the compiled shortest round trip, other types as pyarrow's text).
        """
        from imekf.io import _csv_format

        names = list(arrays)
        n = len(arrays[names[0]])
        values = np.empty((len(names), n))  # a copy: the caller may reuse its arrays
        decimals = np.zeros(len(names), np.int64)
        exact_columns: dict[int, pa.Array | None] = {}  # None: float64, shortest here
        rounding = [c for c, name in enumerate(names)
                    if digits is not None and name not in exact
                    and arrays[name].dtype.kind == "f" and n]
        for c in rounding:
            values[c] = arrays[names[c]]
        peaks = np.zeros(len(names))
        nonfinite = np.zeros(len(names), np.int64)
        if rounding:
            fast(_csv_format.scan_columns)(values, peaks, nonfinite)
        for c, name in enumerate(names):
            array = arrays[name]
            place = None
            if c in rounding:
                place = _rounding_place(values[c], digits, peaks[c])
                fixed = (place is not None and nonfinite[c] == 0
                         and 0 <= place <= _csv_format.MAX_DECIMALS
                         and peaks[c] * 10.0**place < _csv_format.EXACT_INTEGER)
                if fixed:  # every |value| * 10**place below 2**53 (monotone rounding)
                    decimals[c] = place
                    continue
                if place is not None:
                    array = np.round(array, place)
            # as pyarrow writes it (exact, or rounded but not fixed-point)
            if array.dtype == np.float64:
                values[c] = array
                exact_columns[c] = None
            else:
                exact_columns[c] = pa.array(array.copy() if place is None else array)
        for start in range(0, n, _CSV_SLICE_ROWS):
            stop = min(start + _CSV_SLICE_ROWS, n)
            task = (values, start, stop, decimals,
                    {c: None if column is None else column[start:stop]
                     for c, column in exact_columns.items()})
            if self.pool is None:
                self._write(_formatted(*task, self.buffers))
                continue
            self._later(_formatted, *task, self.buffers)

    def _write(self, done: pa.Buffer | tuple[memoryview, np.ndarray]) -> None:
        """Write a slice's text (and give its buffer back for the next slices)."""
        if isinstance(done, tuple):
            self.sink.write(done[0])
            self.buffers.give(done[1])
        else:
            self.sink.write(done)

    def write(self, table: pa.Table) -> None:
        """Append the rows of ``table`` (the header's columns, in order)."""
        if self.pool is None:
            pacsv.write_csv(table, self.sink, write_options=self.options)
            return
        for start in range(0, table.num_rows, _CSV_SLICE_ROWS):
            self._later(self._render, table.slice(start, _CSV_SLICE_ROWS))


class _InOrder:
    """Jobs run one after the other in a thread of their own, at most ``depth`` waiting
    (:meth:`submit` blocks beyond); the first error is raised by the next
    :meth:`submit` or by leaving the ``with`` block, and the jobs after it are dropped."""

    def __init__(self, depth: int) -> None:
        self.jobs: queue.Queue = queue.Queue(maxsize=depth)
        self.error: BaseException | None = None
        self.dropping = False
        self.thread = threading.Thread(target=self._run, name="imekf-writer", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while (job := self.jobs.get()) is not None:
            if self.error is None and not self.dropping:
                try:
                    job()
                except BaseException as exc:  # noqa: BLE001 -- raised in the caller's thread
                    self.error = exc

    def _raise(self) -> None:
        if self.error is not None:
            error, self.error = self.error, None
            self.dropping = True
            raise error

    def submit(self, job) -> None:
        self._raise()
        self.jobs.put(job)

    def __enter__(self) -> _InOrder:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is not None:
            self.dropping = True  # an error elsewhere: what is left is not written
        if self.thread.is_alive():
            self.jobs.put(None)
            self.thread.join()
        if kind is None:
            self._raise()


class _Buffers:
    """Output buffers of the formatter, reused from slice to slice (fresh memory for each
    slice cost a page fault every 4 kB, in the formatting threads at once)."""

    def __init__(self, keep: int) -> None:
        self.lock = threading.Lock()
        self.free: list[np.ndarray] = []
        self.keep = keep

    def take(self, size: int) -> np.ndarray:
        with self.lock:
            for i, buffer in enumerate(self.free):
                if len(buffer) >= size:
                    return self.free.pop(i)
        return np.empty(size, np.uint8)

    def give(self, buffer: np.ndarray) -> None:
        with self.lock:
            self.free.append(buffer)
            if len(self.free) > self.keep:
                self.free.pop(min(range(len(self.free)), key=lambda i: len(self.free[i])))


def _formatted(values: np.ndarray, first: int, stop: int, decimals: np.ndarray,
               exact: dict[int, pa.Array | None], buffers: _Buffers | None = None
               ) -> tuple[memoryview, np.ndarray]:
    """Rows ``first`` to ``stop`` of CSV of ``values`` (columns x rows) by the compiled
    formatter: fixed-point at ``decimals``, but the ``exact`` columns as pyarrow's CSV
    writer writes them: given as a pyarrow array of these rows (written as its text), or
    None for the float64 of ``values`` (the compiled shortest round trip, the values it
    leaves written as pyarrow's text). Returns the text and the buffer that holds it
    (from ``buffers``, to be given back once written)."""
    from imekf.io import _csv_format

    columns, rows = values.shape[0], stop - first
    text_index = np.full(columns, -1, np.int64)
    short_digits = _scratch("digits", (len(exact), rows))  # set where used
    short_places = _scratch("places", (len(exact), rows))
    offsets = _scratch("offsets", (len(exact), rows + 1))
    pieces = []
    base = 0
    bound = 1 + columns  # separators and the line end, per row
    for j, (c, column) in enumerate(exact.items()):
        text_index[c] = j
        if column is None:
            misses = fast(_csv_format.shortest_digits)(values[c], first, stop,
                                                       short_digits[j], short_places[j])
            longest = _csv_format.SHORTEST_BYTES
            if not misses:
                offsets[j] = base  # no text
                bound += longest
                continue
            where = np.flatnonzero(short_places[j] < 0)
            column = pa.array(values[c, first:stop][where])
        else:
            where = None
            longest = 0
        data, start = _string_buffers(pc.cast(column, pa.string()))
        lengths = np.diff(start)
        if where is not None:
            spread = np.zeros(rows, np.int64)
            spread[where] = lengths
            lengths = spread
        offsets[j, 0] = 0
        offsets[j, 1:] = np.cumsum(lengths)
        offsets[j] += base
        pieces.append(data)
        base += len(data)
        bound += max(longest, int(np.max(lengths)) if rows else 0)
    bound += int(np.sum(np.where(text_index >= 0, 0, decimals + 22)))
    joined = np.concatenate(pieces) if pieces else np.zeros(1, np.uint8)
    size = rows * bound
    out = np.empty(size, np.uint8) if buffers is None else buffers.take(size)
    used = fast(_csv_format.format_rows)(values, first, stop, decimals, text_index,
                                         short_digits, short_places, joined, offsets, out)
    return memoryview(out[:used]), out


_THREAD = threading.local()


def _scratch(name: str, shape: tuple[int, int]) -> np.ndarray:
    """An int64 array of ``shape``, uninitialised, kept by the calling thread for its next
    slices (fresh arrays of megabytes for every slice, freed in several threads at once,
    cost more system time than the formatting: 0.4 to 3 s for the 1.25 M rows at
    ``--digits 17``)."""
    size = shape[0] * shape[1]
    kept = getattr(_THREAD, name, None)
    if kept is None or kept.size < size:
        kept = np.empty(max(size, 1), np.int64)
        setattr(_THREAD, name, kept)
    return kept[:size].reshape(shape)


def _string_buffers(strings: pa.Array) -> tuple[np.ndarray, np.ndarray]:
    """The bytes of a string array and where each value starts (rows + 1 offsets, from 0)."""
    _, offset_buffer, data_buffer = strings.buffers()
    offsets = np.frombuffer(offset_buffer, np.int32)[strings.offset:
                                                    strings.offset + len(strings) + 1]
    offsets = offsets.astype(np.int64)
    data = np.frombuffer(data_buffer, np.uint8) if data_buffer is not None else np.zeros(
        0, np.uint8)
    first = int(offsets[0])
    return data[first:int(offsets[-1])], offsets - first


def write_table_batches(
    path: str | os.PathLike[str],
    batches: Iterable[Mapping[str, npt.ArrayLike]],
    *,
    durable: bool = True,
    digits: int | None = None,
    exact: Iterable[str] = (),
) -> Path:
    """Write a table given as consecutive batches of rows, atomically, holding one
    batch at a time (:func:`write_table` for a table made piece by piece).

    Parameters
    ----------
    path : str or os.PathLike
        Output file, ``.csv``, ``.parquet`` or ``.pq`` (as :func:`write_table`).
    batches : iterable of mappings of str to array_like
        Each batch as :func:`write_table`'s ``columns``: the same names in the same
        order in every batch; at least one batch. The next batch is asked for only
        when the previous one has been written.
    durable : bool, optional
        Flush the file to disk before it replaces ``path`` (default true).
    digits : int, optional
        For CSV: every float column not named in ``exact`` rounded to this many
        significant digits of its largest magnitude in the batch (the values of
        :func:`round_to_digits`, read back bit for bit), written by a compiled
        fixed-point formatter (``imekf.io._csv_format``). None (default): every value
        exactly. Parquet files hold the values as given.
    exact : iterable of str, optional
        Columns written exactly when ``digits`` is given (e.g. the time).

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ParameterError
        As :func:`write_table`; also for no batch, or a batch whose column names
        or types differ from the first one's. Nothing is left at ``path`` then.
    """
    if digits is not None and not (isinstance(digits, int) and 1 <= digits <= 17):
        raise ParameterError(f"write_table: digits must be 1 to 17, got {digits!r}")
    exact = frozenset(exact)
    target = Path(path)
    kind = _format_of(target)
    label = os.fspath(path)
    if not kind:
        raise ParameterError(
            f"write_table: {label}: unknown suffix {target.suffix!r}; use one of {_accepted()}"
        )
    with atomic_write(target, durable=durable) as temp, contextlib.ExitStack() as stack:
        writer = None
        schema = None
        for number, batch in enumerate(batches, start=1):
            arrays = _checked_arrays(batch, label)
            numbers = kind == "csv" and all(array.dtype.kind in "fiu"
                                            for array in arrays.values())
            if numbers:  # no pyarrow table: the compiled formatter reads the arrays
                table = None
                batch_schema = pa.schema([(name, pa.from_numpy_dtype(array.dtype))
                                          for name, array in arrays.items()])
            else:
                # copied: the rows are formatted by other threads after the next batch
                # is asked for, which may reuse the memory of this one
                table = _to_arrow(arrays, label, copy=True)
                batch_schema = table.schema
            if schema is None:
                schema = batch_schema
                if kind == "parquet":
                    import pyarrow.parquet as pq  # loaded for Parquet only

                    # no dictionary for float columns: their values hardly repeat, and
                    # trying one took 70 % of the writing (docs/performance.md)
                    coded = [field.name for field in schema
                             if not pa.types.is_floating(field.type)]
                    writer = stack.enter_context(pq.ParquetWriter(
                        temp, schema, use_dictionary=coded or False))
                    # encoded and written in a thread of its own while the next batch is
                    # made (closed before the writer: the rows written, in order)
                    behind = stack.enter_context(_InOrder(1))
                else:
                    sink = stack.enter_context(pa.OSFile(str(temp), "wb"))
                    writer = stack.enter_context(_CsvRows(sink, list(arrays)))
            elif not batch_schema.equals(schema):
                raise ParameterError(
                    f"write_table: {label}: batch {number} has columns "
                    f"{batch_schema.names} ({', '.join(map(str, batch_schema.types))}), "
                    f"the first had {schema.names} ({', '.join(map(str, schema.types))})"
                )
            try:
                if kind == "parquet":
                    behind.submit(lambda writer=writer, table=table: writer.write_table(table))
                elif numbers:
                    writer.write_numbers(arrays, digits, exact)
                else:
                    writer.write(table)
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError) as exc:
                raise ParameterError(
                    f"write_table: {label}: cannot write as {kind}: {exc}"
                ) from None
        if schema is None:
            raise ParameterError(f"write_table: {label}: no rows given (no batch)")
        try:  # the rows handed to other threads written, their errors raised here
            stack.close()
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError) as exc:
            raise ParameterError(f"write_table: {label}: cannot write as {kind}: {exc}"
                                 ) from None
    return target


def read_table(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a CSV or Parquet table into a dict of column name to 1-D array.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.csv``, ``.parquet`` or ``.pq`` file, e.g. one written by
        :func:`write_table`. CSV needs a header row; names are stripped of
        surrounding whitespace.

    Returns
    -------
    dict of str to ndarray
        Columns in file order. Parquet keeps its types. CSV carries no types:
        numeric columns are returned as float64 (exactly as written by
        :func:`write_table`; integers beyond 2**53 lose precision), ``true`` /
        ``false`` columns as bool, other columns as object arrays of str. Empty
        fields and ``NA``-like words in a numeric CSV column become NaN.

    Raises
    ------
    InputDataError
        Unknown suffix, missing or unreadable file, malformed content (naming
        the data row and line), or a column name that appears twice.
    """
    label = os.fspath(path)
    file = Path(path)
    kind = _format_of(file)
    if not kind:
        raise InputDataError(f"{label}: unknown suffix {file.suffix!r}; use one of {_accepted()}")
    _csv.check_file(file, label)
    if kind == "parquet":
        try:
            import pyarrow.parquet as pq  # loaded for Parquet only

            table = pq.read_table(file)
        except (OSError, pa.ArrowException) as exc:
            raise InputDataError(f"{label}: cannot read as Parquet: {exc}") from None
        names = [name.strip() for name in table.column_names]
    else:
        names = _csv.read_header(file, label)
    repeated = _csv.duplicated(names, names)
    if repeated is not None:
        raise InputDataError(f"{label}: {repeated}")
    if kind == "csv":
        table = _read_csv_typed(file, label, names)
    return {name: _to_numpy(table.column(i), csv=kind == "csv") for i, name in enumerate(names)}


def _read_csv_typed(path: Path, label: str, names: list[str]) -> pa.Table:
    """Read a CSV, converting the columns that look numeric straight to float64.

    Types are inferred from the first block; reading those columns as float64
    (rather than letting ``1`` become int64) keeps ``-0`` and integral floats
    exact. If a later row breaks the guess, pyarrow's own inference is used.
    """
    generated = _csv.generated_names(len(names))
    numeric: list[int] = []
    try:
        reader = pacsv.open_csv(
            str(path),
            read_options=pacsv.ReadOptions(column_names=generated, skip_rows=1),
        )
        schema = reader.schema
        reader.close()
    except (OSError, pa.ArrowException):
        schema = None  # let the full read below report the problem with its location
    if schema is not None:
        numeric = [
            i
            for i, field in enumerate(schema)
            if pa.types.is_integer(field.type)
            or pa.types.is_floating(field.type)
            or pa.types.is_null(field.type)
        ]
    try:
        return _csv.read_csv(path, label, names, float_columns=numeric, strict_numbers=False)
    except InputDataError:
        if not numeric:
            raise
    return _csv.read_csv(path, label, names, strict_numbers=False)


def _to_numpy(column: pa.ChunkedArray, *, csv: bool) -> np.ndarray:
    """Convert a column to a writable numpy array (nulls in numeric columns become NaN).

    For CSV, integer and all-null columns are returned as float64 (see :func:`read_table`).
    """
    if pa.types.is_null(column.type):
        return np.full(len(column), np.nan)
    if csv and pa.types.is_integer(column.type):
        column = column.cast(pa.float64())
    array = column.to_numpy()
    if not array.flags.writeable:
        array = array.copy()
    return array
