"""Writing and reading column tables (CSV or Parquet, by suffix), written atomically."""

from __future__ import annotations

import contextlib
import csv
import io
import os
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from imekf.errors import InputDataError, ParameterError
from imekf.io import csv_reading
from imekf.io.atomic import atomic_write
from imekf.precompiled import fast

__all__ = ["TABLE_SUFFIXES", "read_table", "round_to_digits", "write_table",
           "write_table_batches"]

TABLE_SUFFIXES = (".csv", ".parquet", ".pq")
"""Accepted file suffixes (case-insensitive)."""

_CSV_OPTIONS = pacsv.WriteOptions(include_header=False, batch_size=8192)  # larger is slower
_ARROW_ERRORS = (pa.ArrowInvalid, pa.ArrowNotImplementedError, pa.ArrowTypeError)


def round_to_digits(values: npt.ArrayLike, digits: int, peak: float | None = None
                    ) -> np.ndarray:
    """Float values rounded to ``digits`` significant digits at the largest magnitude.

    Every value is rounded to the decimal place of the ``digits``-th significant digit of
    ``max |values|`` (one absolute resolution per column: 8 digits of a speed peaking at
    1444.6 rpm is 1e-4 rpm), to the float64 nearest that decimal, which the CSV writers
    write in at most about ``digits`` digits and read back exactly. The error is at most
    0.5 * 10**(1 - digits) of the largest magnitude.

    Parameters
    ----------
    values : array_like, 1-D
        Floats (non-finite values are kept as they are).
    digits : int
        Significant digits, 1 to 17.
    peak : float, optional
        The largest magnitude to take (of the whole column when ``values`` is a part of
        it); by default that of ``values``.

    Returns
    -------
    numpy.ndarray
        New array. All-zero, all-non-finite or integer input and peaks below about 1e-15
        or above 1e22 (a rounding place beyond 10**+-22) are returned unrounded.
    """
    array = np.asarray(values)
    decimals = _rounding_place(array, digits, peak)
    return array.copy() if decimals is None else np.round(array, decimals)


def _rounding_place(array: np.ndarray, digits: int, peak: float | None = None) -> int | None:
    """The decimal place :func:`round_to_digits` rounds to, or None: left as it is."""
    if not 1 <= digits <= 17:
        raise ParameterError(f"round_to_digits: digits must be 1 to 17, got {digits}")
    if array.dtype.kind != "f" or array.size == 0:
        return None
    if peak is None:
        finite = array[np.isfinite(array)]
        peak = float(np.max(np.abs(finite))) if finite.size else 0.0
    if peak == 0.0:
        return None
    decimals = digits - 1 - int(np.floor(np.log10(abs(peak))))
    if not -22 <= decimals <= 22:  # 10**decimals inexact: the result would not be the
        return None                 # float nearest the decimal (peaks below ~1e-15, > 1e22)
    return decimals


def _format_of(path: str | os.PathLike[str], error: type[Exception], prefix: str = "") -> str:
    """"csv" or "parquet" from the suffix; ``error`` for another suffix."""
    suffix = Path(path).suffix
    if suffix.lower() not in TABLE_SUFFIXES:
        accepted = ", ".join(repr(s) for s in TABLE_SUFFIXES)
        raise error(f"{prefix}{os.fspath(path)}: unknown suffix {suffix!r}; use one of {accepted}")
    return "csv" if suffix.lower() == ".csv" else "parquet"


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
        Output file: ``.csv``, or ``.parquet`` / ``.pq``. An existing file is replaced
        only once the new one is complete.
    columns : mapping of str to array_like
        Column name to 1-D values (numbers, booleans or strings), in file order; units
        in the names (e.g. ``speed_rpm``). Names non-empty, without surrounding
        whitespace or line breaks.
    durable : bool, optional
        Flush the file to disk before it replaces ``path`` (default true).

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ParameterError
        Unknown suffix, no columns, a bad name, a column not 1-D, columns of different
        lengths, or values the format cannot store.

    Notes
    -----
    CSV floats are written in the shortest text that parses back to the same float64,
    so :func:`read_table` returns them bit for bit (``nan``, ``inf``, ``-0`` included).
    """
    label = os.fspath(path)
    kind = _format_of(path, ParameterError, "write_table: ")
    table = _to_arrow(_checked_arrays(columns, label), label)
    with atomic_write(path, durable=durable) as temp, _storing(label, kind):
        if kind == "parquet":
            import pyarrow.parquet as pq  # loaded for Parquet only

            pq.write_table(table, temp)
        else:
            with pa.OSFile(str(temp), "wb") as sink:
                _write_header(sink, table.column_names)
                pacsv.write_csv(table, sink, write_options=_CSV_OPTIONS)
    return Path(path)


@contextlib.contextmanager
def _storing(label: str, kind: str) -> Iterator[None]:
    """pyarrow's refusal of a value as the ParameterError of the table's file."""
    try:
        yield
    except _ARROW_ERRORS as exc:
        raise ParameterError(f"write_table: {label}: cannot write as {kind}: {exc}") from None


def _to_arrow(arrays: dict[str, np.ndarray], label: str) -> pa.Table:
    """A pyarrow table of the checked columns (it takes NumPy's memory as is)."""
    columns: dict[str, pa.Array] = {}
    for name, array in arrays.items():
        try:
            columns[name] = pa.array(array)
        except (pa.ArrowException, TypeError, ValueError) as exc:
            raise ParameterError(
                f"write_table: {label}: column {name!r} (dtype {array.dtype}) cannot be "
                f"stored: {exc}"
            ) from None
    return pa.table(columns)


def _checked_arrays(columns: Mapping[str, npt.ArrayLike], label: str) -> dict[str, np.ndarray]:
    """The columns as 1-D NumPy arrays of one length, their names checked."""
    if not isinstance(columns, Mapping) or not columns:
        raise ParameterError(f"write_table: {label}: columns must be a non-empty mapping")
    arrays: dict[str, np.ndarray] = {}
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
        arrays[name] = array
        first = next(iter(arrays))
        if len(array) != len(arrays[first]):
            raise ParameterError(
                f"write_table: {label}: column {name!r} has {len(array)} values but "
                f"column {first!r} has {len(arrays[first])}"
            )
    return arrays


def _write_header(sink, names: list[str]) -> None:
    """One plain CSV header row (names quoted only when needed)."""
    header = io.StringIO()
    csv.writer(header, lineterminator="\n").writerow(names)
    sink.write(header.getvalue().encode("utf-8"))


class _FixedPoint:
    """CSV rows of numeric columns by the compiled formatter (``imekf.io._csv_format``),
    its arrays kept from batch to batch (fresh ones cost page faults)."""

    def __init__(self, digits: int, exact: frozenset[str]) -> None:
        self.digits, self.exact = digits, exact
        self.kept: dict[str, np.ndarray] = {}

    def _array(self, name: str, shape: tuple[int, ...], dtype: type) -> np.ndarray:
        size = int(np.prod(shape))
        kept = self.kept.get(name)
        if kept is None or kept.size < size:
            kept = self.kept[name] = np.empty(max(size, 1), dtype)
        return kept[:size].reshape(shape)

    def text(self, arrays: dict[str, np.ndarray]) -> memoryview:
        """The rows of ``arrays``, float columns but ``exact`` rounded to ``digits`` (fixed
        point when finite and below 2**53 scaled, else ``np.round`` and pyarrow's text)."""
        from imekf.io import _csv_format as fmt

        names = list(arrays)
        columns, rows = len(names), len(arrays[names[0]])
        values = self._array("values", (columns, rows), np.float64)
        decimals = np.zeros(columns, np.int64)
        text_index = np.full(columns, -1, np.int64)
        texts: list[tuple[np.ndarray, np.ndarray]] = []
        for c, name in enumerate(names):
            array = arrays[name]
            if name not in self.exact and array.dtype.kind == "f":
                finite = bool(np.isfinite(array).all())
                peak = float(np.max(np.abs(array), initial=0.0)) if finite else None
                place = _rounding_place(array, self.digits, peak)
                if finite and place is not None and 0 <= place <= fmt.MAX_DECIMALS and \
                        peak * 10.0**place < fmt.EXACT_INTEGER:  # monotone rounding
                    values[c], decimals[c] = array, place
                    continue
                if place is not None:
                    array = np.round(array, place)
            text_index[c] = len(texts)
            texts.append(_string_buffers(pc.cast(pa.array(array), pa.string())))
        offsets = self._array("offsets", (len(texts), rows + 1), np.int64)
        base = bound = 0  # bound: bytes of a row at most
        for j, (data, start) in enumerate(texts):
            offsets[j] = start + base
            base += len(data)
            bound += int(np.max(np.diff(start), initial=0))
        bound += 1 + columns + int(np.sum(np.where(text_index >= 0, 0, decimals + 22)))
        joined = np.concatenate([data for data, _ in texts] or [np.zeros(1, np.uint8)])
        out = self._array("out", (rows * bound,), np.uint8)
        used = fast(fmt.format_rows)(values, decimals, text_index, joined, offsets, out)
        return memoryview(out[:used])


def _string_buffers(strings: pa.Array) -> tuple[np.ndarray, np.ndarray]:
    """The bytes of a string array and its rows + 1 offsets, from 0."""
    _, offset_buffer, data_buffer = strings.buffers()
    offsets = np.frombuffer(offset_buffer, np.int32)[strings.offset:
                                                    strings.offset + len(strings) + 1]
    offsets = offsets.astype(np.int64)
    data = np.zeros(0, np.uint8) if data_buffer is None else np.frombuffer(data_buffer, np.uint8)
    return data[offsets[0]:offsets[-1]], offsets - offsets[0]


def _writer(kind: str, temp: Path, schema: pa.Schema, stack: contextlib.ExitStack,
            digits: int | None, exact: frozenset[str]
            ) -> Callable[[pa.Table, dict[str, np.ndarray]], None]:
    """What writes a batch (as a table and as arrays) to ``temp``, closed by ``stack``."""
    if kind == "parquet":
        import pyarrow.parquet as pq  # loaded for Parquet only

        # no dictionary for float columns: their values hardly repeat, and trying one took
        # 70 % of the writing (docs/performance.md)
        coded = [field.name for field in schema if not pa.types.is_floating(field.type)]
        writer = stack.enter_context(pq.ParquetWriter(temp, schema, use_dictionary=coded or False))
        return lambda table, arrays: writer.write_table(table)
    sink = stack.enter_context(pa.OSFile(str(temp), "wb"))
    _write_header(sink, schema.names)
    fixed = None if digits is None else _FixedPoint(digits, exact)

    def write(table: pa.Table, arrays: dict[str, np.ndarray]) -> None:
        if fixed is not None and all(array.dtype.kind in "fiu" for array in arrays.values()):
            sink.write(fixed.text(arrays))
        else:
            pacsv.write_csv(table, sink, write_options=_CSV_OPTIONS)
    return write


def write_table_batches(
    path: str | os.PathLike[str],
    batches: Iterable[Mapping[str, npt.ArrayLike]],
    *,
    durable: bool = True,
    digits: int | None = None,
    exact: Iterable[str] = (),
) -> Path:
    """Write a table given as consecutive batches of rows, atomically, holding one batch
    at a time.

    Parameters
    ----------
    path, durable
        As :func:`write_table`.
    batches : iterable of mappings of str to array_like
        Each as :func:`write_table`'s ``columns``, the same names and types in every
        batch; at least one. Each is copied, then written in a thread while the next one
        is asked for.
    digits : int, optional
        For CSV: every float column not in ``exact`` rounded to this many significant
        digits of its largest magnitude in the batch (:func:`round_to_digits`, read back
        bit for bit). None (default): exact. Parquet holds the values as given.
    exact : iterable of str, optional
        Columns written exactly when ``digits`` is given (e.g. the time).

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ParameterError
        As :func:`write_table`; also for no batch, or a batch whose names or types
        differ from the first one's. Nothing is left at ``path`` then.
    """
    if digits is not None and not (isinstance(digits, int) and 1 <= digits <= 17):
        raise ParameterError(f"write_table: digits must be 1 to 17, got {digits!r}")
    label = os.fspath(path)
    kind = _format_of(path, ParameterError, "write_table: ")
    with atomic_write(path, durable=durable) as temp, _storing(label, kind), \
            contextlib.ExitStack() as stack:
        schema = writing = None
        for number, batch in enumerate(batches, start=1):
            # copied: written by the thread after the next batch, which may reuse the memory
            arrays = {k: v.copy() for k, v in _checked_arrays(batch, label).items()}
            table = _to_arrow(arrays, label)
            if schema is None:
                schema = table.schema
                write = _writer(kind, temp, schema, stack, digits, frozenset(exact))
                behind = stack.enter_context(ThreadPoolExecutor(1, "imekf-writer"))
            elif not table.schema.equals(schema):
                raise ParameterError(
                    f"write_table: {label}: batch {number} has columns "
                    f"{table.schema.names} ({', '.join(map(str, table.schema.types))}), "
                    f"the first had {schema.names} ({', '.join(map(str, schema.types))})")
            if writing is not None:
                writing.result()  # the batch before written (or its error raised)
            writing = behind.submit(write, table, arrays)
        if schema is None:
            raise ParameterError(f"write_table: {label}: no rows given (no batch)")
        writing.result()
    return Path(path)


def read_table(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read a CSV or Parquet table into a dict of column name to 1-D array.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.csv`` (with a header row; names stripped), ``.parquet`` or ``.pq`` file.

    Returns
    -------
    dict of str to ndarray
        Columns in file order. Parquet keeps its types. From CSV, numeric columns come
        as float64 (as :func:`write_table` wrote them; integers beyond 2**53 rounded),
        ``true`` / ``false`` as bool, others as object arrays of str; empty fields and
        ``NA``-like words in a numeric column as NaN.

    Raises
    ------
    InputDataError
        Unknown suffix, missing or unreadable file, malformed content (naming the data
        row and line), or a column name that appears twice.
    """
    label = os.fspath(path)
    file = Path(path)
    kind = _format_of(path, InputDataError)
    csv_reading.check_file(file, label)
    if kind == "parquet":
        try:
            import pyarrow.parquet as pq  # loaded for Parquet only

            table = pq.read_table(file)
        except (OSError, pa.ArrowException) as exc:
            raise InputDataError(f"{label}: cannot read as Parquet: {exc}") from None
        names = [name.strip() for name in table.column_names]
    else:
        names = csv_reading.read_header(file, label)
    repeated = csv_reading.duplicated(names, names)
    if repeated is not None:
        raise InputDataError(f"{label}: {repeated}")
    if kind == "csv":
        table = _read_csv_typed(file, label, names)
    return {name: _to_numpy(table.column(i), csv=kind == "csv") for i, name in enumerate(names)}


def _read_csv_typed(path: Path, label: str, names: list[str]) -> pa.Table:
    """A CSV, the columns numeric in the first block as float64 (not int64: ``-0`` stays
    exact); with pyarrow's own inference if a later row breaks the guess."""
    numeric: list[int] = []
    read = pacsv.ReadOptions(column_names=csv_reading.generated_names(len(names)), skip_rows=1)
    with contextlib.suppress(OSError, pa.ArrowException):  # reported by the read below
        with pacsv.open_csv(str(path), read_options=read) as reader:
            numeric = [i for i, field in enumerate(reader.schema)
                       if pa.types.is_integer(field.type) or pa.types.is_floating(field.type)
                       or pa.types.is_null(field.type)]
    if numeric:
        with contextlib.suppress(InputDataError):
            return csv_reading.read_csv(path, label, names, float_columns=numeric)
    return csv_reading.read_csv(path, label, names)


def _to_numpy(column: pa.ChunkedArray, *, csv: bool) -> np.ndarray:
    """A column as a writable array, nulls as NaN (from CSV, integers as float64)."""
    if pa.types.is_null(column.type):
        return np.full(len(column), np.nan)
    if csv and pa.types.is_integer(column.type):
        column = column.cast(pa.float64())
    array = column.to_numpy()
    return array if array.flags.writeable else array.copy()
