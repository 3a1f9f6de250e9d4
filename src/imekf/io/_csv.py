"""Private helpers shared by the CSV readers of :mod:`imekf.io` (pyarrow based).

Row numbering used in messages
------------------------------
*data row* ``r`` is the ``r``-th row after the header, counting from 1, as
pyarrow counts them (blank lines are skipped). When it can be found, the line
number in the file is added: ``data row 17 (line 18)``.
"""

from __future__ import annotations

import csv
import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from imekf.errors import InputDataError

_HEADER_LIMIT = 1 << 20  # bytes; a longer first line is not a header
_READ_CHUNK = 1 << 20  # bytes per read when scanning a file for a line number
_BLOCK = 1 << 16  # values per cast when searching for an unparsable value
_SHOWN = 40  # characters of a bad value quoted in a message
_TAIL = 1 << 16  # bytes kept of a file's end to find its last line


def check_file(path: Path, label: str) -> None:
    """Raise InputDataError unless ``path`` is an existing, non-empty regular file."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise InputDataError(f"{label}: file not found") from None
    except OSError as exc:
        raise InputDataError(f"{label}: cannot read the file: {exc.strerror or exc}") from None
    if path.is_dir():
        raise InputDataError(f"{label}: is a directory, not a file")
    if info.st_size == 0:
        raise InputDataError(f"{label}: file is empty")
    if not os.access(path, os.R_OK):
        raise InputDataError(f"{label}: cannot read the file: permission denied")


def _open_stream(path: Path, label: str) -> pa.NativeFile:
    """Open ``path`` for reading, decompressing by suffix (``.gz``, ``.bz2``, ``.zst``...)."""
    try:
        return pa.input_stream(str(path), compression="detect")
    except (OSError, pa.ArrowException) as exc:
        raise InputDataError(f"{label}: cannot read the file: {exc}") from None


def read_header(path: Path, label: str) -> list[str]:
    """Return the column names of the header row (line 1), whitespace stripped.

    Raises
    ------
    InputDataError
        The file is empty, not text, or its first line is blank.
    """
    data = b""
    try:
        with _open_stream(path, label) as stream:
            while b"\n" not in data and len(data) <= _HEADER_LIMIT:
                chunk = stream.read(_READ_CHUNK)
                if not chunk:
                    break
                data += chunk
    except (OSError, pa.ArrowException) as exc:
        raise InputDataError(f"{label}: cannot read the file: {exc}") from None
    if not data.strip():
        raise InputDataError(f"{label}: file is empty")
    line = data.split(b"\n", 1)[0]
    if len(line) > _HEADER_LIMIT or b"\x00" in line:
        raise InputDataError(f"{label}: line 1: does not look like a CSV header (binary data?)")
    try:
        text = line.decode("utf-8-sig").rstrip("\r")
    except UnicodeDecodeError as exc:
        raise InputDataError(
            f"{label}: line 1: the header is not UTF-8 text (byte {exc.start + 1}); "
            "is this a CSV file?"
        ) from None
    if not text.strip():
        raise InputDataError(f"{label}: line 1: the header row is empty; it must name the columns")
    return [name.strip() for name in next(csv.reader([text]))]


def separator_hint(names: Sequence[str]) -> str:
    """Return a hint when a one-column header looks like another separator was used."""
    if len(names) != 1:
        return ""
    for sep, word in ((";", "semicolons"), ("\t", "tabs")):
        if sep in names[0]:
            return f"; the header seems to be separated by {word}, but only commas are supported"
    return ""


def line_of_data_row(path: Path, data_row: int) -> int | None:
    """Return the 1-based line number of 1-based ``data_row`` (None if not found).

    Blank lines (empty or a lone carriage return) are not rows, as in pyarrow.
    """
    seen = 0
    line_no = 0
    tail = b""
    try:
        with pa.input_stream(str(path), compression="detect") as stream:
            while True:
                chunk = stream.read(_READ_CHUNK)
                lines = (tail + chunk).split(b"\n")
                tail = lines.pop() if chunk else b""
                for line in lines:
                    line_no += 1
                    if line_no > 1 and line not in (b"", b"\r"):
                        seen += 1
                        if seen == data_row:
                            return line_no
                if not chunk:
                    return None
    except (OSError, pa.ArrowException):
        return None


def where_data_row(path: Path, data_row: int) -> str:
    """Format a 1-based data row for a message, with its line number when known."""
    line = line_of_data_row(path, data_row)
    return f"data row {data_row}" if line is None else f"data row {data_row} (line {line})"


def _parses(values: pa.Array) -> bool:
    """Tell whether every (binary or string) value parses as a float64."""
    try:
        if pa.types.is_binary(values.type) or pa.types.is_large_binary(values.type):
            values = pc.cast(values, pa.string())
        pc.cast(pc.utf8_trim_whitespace(values), pa.float64())
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
        return False
    return True


def first_unparsable(values: pa.Array | pa.ChunkedArray) -> int | None:
    """Return the 0-based index of the first value that is not a number, or None.

    Casts blocks of values at once, then bisects inside the first failing block.
    Leading and trailing whitespace is accepted, as pyarrow's CSV reader does.
    """
    chunks = values.chunks if isinstance(values, pa.ChunkedArray) else [values]
    offset = 0
    for chunk in chunks:
        for start in range(0, len(chunk), _BLOCK):
            block = chunk.slice(start, _BLOCK)
            if _parses(block):
                continue
            lo, hi = 0, len(block) - 1  # the first bad index lies in [lo, hi]
            while lo < hi:
                mid = (lo + hi) // 2
                if _parses(block.slice(0, mid + 1)):
                    lo = mid + 1
                else:
                    hi = mid
            return offset + start + lo
        offset += len(chunk)
    return None


def describe_bad_value(value: object) -> str:
    """Phrase why ``value`` (bytes, str or None) is not a number."""
    if value is None:
        return "value is missing (null)"
    if isinstance(value, bytes):
        value = value.decode("utf-8", errors="replace")
    text = str(value)
    if not text.strip():
        return "value is empty"
    if len(text) > _SHOWN:
        text = text[:_SHOWN] + "..."
    return f"{text!r} is not a number"


def generated_names(count: int) -> list[str]:
    """Unique stand-in column names given to pyarrow (real names may repeat)."""
    return [f"c{i}" for i in range(count)]


def read_csv(
    path: Path,
    label: str,
    header: Sequence[str],
    *,
    include: Sequence[int] | None = None,
    float_columns: Sequence[int] = (),
    strict_numbers: bool = True,
) -> pa.Table:
    """Read a CSV with pyarrow, turning its errors into located InputDataErrors.

    Parameters
    ----------
    path : pathlib.Path
        The CSV file; its first line is the header.
    label : str
        The file name used in messages.
    header : sequence of str
        Names from :func:`read_header`; columns are returned as ``c0, c1, ...``
        (their 0-based position) because real names may repeat.
    include : sequence of int, optional
        Positions of the columns to return (all by default).
    float_columns : sequence of int, optional
        Positions of columns converted to float64; a value that is not a number
        raises InputDataError naming the column, the data row and the value.
    strict_numbers : bool, optional
        When true, empty fields and ``NA``-like words are not read as nulls, so
        in a float column they are reported as not numbers (``nan``/``inf`` are
        still parsed and left to the caller to judge).

    Returns
    -------
    pyarrow.Table
    """
    names = generated_names(len(header))
    convert_kwargs: dict[str, object] = {
        "column_types": {names[i]: pa.float64() for i in float_columns},
    }
    if include is not None:
        convert_kwargs["include_columns"] = [names[i] for i in include]
    if strict_numbers:
        convert_kwargs["null_values"] = []
        convert_kwargs["strings_can_be_null"] = False
    convert = pacsv.ConvertOptions(**convert_kwargs)
    read = pacsv.ReadOptions(column_names=names, skip_rows=1, block_size=4 << 20)
    try:
        return pacsv.read_csv(str(path), read_options=read, convert_options=convert)
    except pa.ArrowInvalid as exc:
        raise _explain(path, label, header, exc, read, convert) from None
    except (OSError, pa.ArrowException) as exc:
        raise InputDataError(f"{label}: cannot read the file: {exc}") from None


def _explain(
    path: Path,
    label: str,
    header: Sequence[str],
    exc: Exception,
    read: pacsv.ReadOptions,
    convert: pacsv.ConvertOptions,
) -> InputDataError:
    """Turn a pyarrow CSV error into an InputDataError naming column and row."""
    message = str(exc)
    conversion = re.search(r"In CSV column #(\d+)", message)
    if conversion is not None:
        position = int(conversion.group(1))
        located = _locate_bad_number(path, label, header, position)
        if located is not None:
            return located
        name = header[position] if position < len(header) else f"#{position + 1}"
        return InputDataError(f"{label}: column {name!r}: {message}")
    if "CSV parse error" in message:
        row = re.search(r"Row #(\d+)", message)
        if row is None:  # pyarrow knows the row only when parsing single-threaded
            try:  # streamed: the memory of a block, whatever the file's length
                for _ in pacsv.open_csv(
                    str(path),
                    read_options=pacsv.ReadOptions(
                        column_names=read.column_names, skip_rows=1, use_threads=False,
                        block_size=read.block_size,
                    ),
                    convert_options=convert,
                ):
                    pass
            except pa.ArrowInvalid as again:
                message = str(again)
                row = re.search(r"Row #(\d+)", message)
        counts = re.search(r"Expected (\d+) columns, got (\d+)", message)
        if row is not None:
            # pyarrow's "Row #n" counts the header as row 1.
            where = where_data_row(path, int(row.group(1)) - 1)
            if _first_long_line(path, read.block_size) == f"{where} ":
                # a row longer than a block, which the whole-file reader refused as such
                return InputDataError(
                    f"{label}: {where} is longer than {read.block_size} bytes; a log row is "
                    "a few hundred bytes (a missing line break or a binary file?)"
                )
            if counts is not None:
                return InputDataError(
                    f"{label}: {where}: {counts.group(2)} fields, but the header has "
                    f"{counts.group(1)} columns"
                )
            return InputDataError(f"{label}: {where}: cannot parse the row: {message}")
    if "straddl" in message:  # a row longer than pyarrow's block
        where = _first_long_line(path, read.block_size)
        return InputDataError(
            f"{label}: {where}is longer than {read.block_size} bytes; a log row is a few "
            "hundred bytes (a missing line break or a binary file?)"
        )
    return InputDataError(f"{label}: cannot read as CSV: {message}")


def _first_long_line(path: Path, limit: int) -> str:
    """``"data row k (line n) "`` of the first line longer than ``limit`` bytes, or ``"a row "``."""
    line_no, length, data_rows = 1, 0, 0
    try:
        with pa.input_stream(str(path), compression="detect") as stream:
            while chunk := stream.read(_READ_CHUNK):
                start = 0
                while True:
                    end = chunk.find(b"\n", start)
                    length += (len(chunk) if end < 0 else end) - start
                    if length > limit:
                        if line_no == 1:
                            return "the header line "
                        return f"data row {data_rows + 1} (line {line_no}) "
                    if end < 0:
                        break
                    if line_no > 1 and length > 0:
                        data_rows += 1
                    line_no, length, start = line_no + 1, 0, end + 1
    except (OSError, pa.ArrowException):
        pass
    return "a row "


def _locate_bad_number(
    path: Path, label: str, header: Sequence[str], position: int
) -> InputDataError | None:
    """Re-read one column as raw bytes and report its first value that is not a number."""
    if position >= len(header):
        return None
    names = generated_names(len(header))
    convert = pacsv.ConvertOptions(
        include_columns=[names[position]],
        column_types={names[position]: pa.binary()},
        null_values=[],
        strings_can_be_null=False,
    )
    read = pacsv.ReadOptions(column_names=names, skip_rows=1, block_size=4 << 20)
    offset = 0
    try:  # streamed, block by block: the memory of a block, whatever the file's length
        for batch in pacsv.open_csv(str(path), read_options=read, convert_options=convert):
            column = batch.column(0)
            index = first_unparsable(column)
            if index is not None:
                break
            offset += len(column)
        else:
            return None
    except (OSError, pa.ArrowException):
        return None
    reason = describe_bad_value(column[index].as_py())
    where = where_data_row(path, offset + index + 1)
    return InputDataError(f"{label}: column {header[position]!r}, {where}: {reason}")


def duplicated(names: Sequence[str], wanted: Iterable[str]) -> str | None:
    """Return a message part about the first ``wanted`` name appearing twice, else None."""
    for name in wanted:
        positions = [i + 1 for i, n in enumerate(names) if n == name]
        if len(positions) > 1:
            listed = ", ".join(str(p) for p in positions)
            return f"column {name!r} appears {len(positions)} times (columns {listed})"
    return None


STREAM_BLOCK = 4 << 20
"""Bytes per block of the streaming CSV reader (:func:`stream_csv`): about 40,000 rows
of a log; one block at a time is parsed and held."""


def stream_csv(
    path: Path,
    label: str,
    header: Sequence[str],
    *,
    include: Sequence[int],
    float_columns: Sequence[int] = (),
    string_columns: Sequence[int] = (),
    block_size: int = STREAM_BLOCK,
    use_threads: bool = False,
) -> Iterable[pa.RecordBatch]:
    """:func:`read_csv` block by block (``strict_numbers``), with the same errors.

    Parameters
    ----------
    path, label, header
        As :func:`read_csv`.
    include : sequence of int
        Positions of the columns to return (as ``c0, c1, ...``).
    float_columns, string_columns : sequence of int
        Positions converted to float64 (a value that is not a number raises
        InputDataError naming the column, the data row counted from the start of the
        file and the value) or kept as text.
    block_size : int, optional
        Bytes per block (:data:`STREAM_BLOCK`).
    use_threads : bool, optional
        Let pyarrow parse blocks in its threads (default: one thread).

    Yields
    ------
    pyarrow.RecordBatch
        The next rows, in file order.
    """
    names = generated_names(len(header))
    types = {names[i]: pa.float64() for i in float_columns}
    types.update({names[i]: pa.string() for i in string_columns})
    convert = pacsv.ConvertOptions(column_types=types, include_columns=[names[i] for i in include],
                                   null_values=[], strings_can_be_null=False)
    # one thread: the caller reads ahead in a thread of its own (LogStream); pyarrow's
    # threads took half as much CPU again for the same blocks on 2 cores
    read = pacsv.ReadOptions(column_names=names, skip_rows=1, block_size=block_size,
                             use_threads=use_threads)
    try:
        reader = pacsv.open_csv(str(path), read_options=read, convert_options=convert)
        with reader:
            yield from reader
    except pa.ArrowInvalid as exc:
        raise _explain(path, label, header, exc, read, convert) from None
    except (OSError, pa.ArrowException) as exc:
        raise InputDataError(f"{label}: cannot read the file: {exc}") from None


def first_data_line(path: Path, label: str) -> bytes | None:
    """The first non-blank line after the header (without its line end), or None."""
    data = b""
    try:
        with _open_stream(path, label) as stream:
            while True:
                lines = data.split(b"\n")
                for line in lines[1:-1]:
                    if line.rstrip(b"\r"):
                        return line.rstrip(b"\r")
                chunk = stream.read(1 << 16)
                if not chunk or len(data) > _HEADER_LIMIT + _READ_CHUNK:
                    tail = lines[-1].rstrip(b"\r") if len(lines) > 1 else b""
                    return tail or None
                data += chunk
    except (OSError, pa.ArrowException):
        return None


def count_lines(path: Path, label: str) -> tuple[int, bytes]:
    """Data rows of a CSV counted as line breaks, and its last non-blank line.

    Returns
    -------
    rows : int
        Lines after the header, by counting ``\\n`` (NumPy, a few GB/s). Blank lines
        are counted too, unlike pyarrow's rows: a caller that needs the exact count
        compares it with the rows read (:class:`imekf.io.logs.LogStream` does).
    last : bytes
        The last line that is not blank, without its line end (``b""`` for none).
    """
    import numpy as np

    count = 0
    window = b""  # the file's last bytes
    try:
        with _open_stream(path, label) as stream:
            while chunk := stream.read(16 << 20):
                count += int(np.count_nonzero(np.frombuffer(chunk, np.uint8) == 10))
                window = (window + chunk[-_TAIL:])[-_TAIL:]
    except (OSError, pa.ArrowException) as exc:
        raise InputDataError(f"{label}: cannot read the file: {exc}") from None
    pieces = window.split(b"\n")
    if len(window) == _TAIL:
        pieces = pieces[1:]  # the first piece may be the end of a longer line
    last = next((line.rstrip(b"\r") for line in reversed(pieces) if line.strip(b"\r \t")), b"")
    lines = count + (0 if window.endswith(b"\n") else 1)
    return max(lines - 1, 0), last
