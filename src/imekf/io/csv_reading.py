"""The CSV readers of :mod:`imekf.io` (pyarrow), their errors located for messages.

Data row ``r`` is the ``r``-th row after the header, from 1, as pyarrow counts them
(blank lines skipped), with its line in the file when found: ``data row 17 (line 18)``.
"""

from __future__ import annotations

import csv
import os
import re
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from imekf.errors import InputDataError

_HEADER_LIMIT = 1 << 20  # bytes; a longer first line is not a header
_CHUNK = 1 << 20  # bytes per read when scanning a file
_SHOWN = 40  # characters of a bad value quoted in a message
_TAIL = 1 << 16  # bytes kept of a file's end to find its last line
STREAM_BLOCK = 4 << 20  # bytes per block of the readers (about 40,000 rows of a log)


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


def _chunks(path: Path, label: str | None, size: int = _CHUNK) -> Iterator[bytes]:
    """The file's bytes, decompressed by suffix; an error is an InputDataError naming
    ``label`` (with None, the chunks just end)."""
    try:
        with pa.input_stream(str(path), compression="detect") as stream:
            while chunk := stream.read(size):
                yield chunk
    except (OSError, pa.ArrowException) as exc:
        if label is not None:
            raise InputDataError(f"{label}: cannot read the file: {exc}") from None


def _line_lengths(path: Path) -> Iterator[tuple[int, bool]]:
    """(Bytes, blank) of each line; blank: empty or a lone carriage return (no row)."""
    length = first = 0
    for chunk in _chunks(path, None):
        start = 0
        while True:
            end = chunk.find(b"\n", start)
            if length == 0 and len(chunk) > start:
                first = chunk[start]
            length += (len(chunk) if end < 0 else end) - start
            if end < 0:
                break
            yield length, length == 0 or (length == 1 and first == 13)
            length, start = 0, end + 1
    yield length, length == 0 or (length == 1 and first == 13)


def read_header(path: Path, label: str) -> list[str]:
    """The column names of the header row, stripped; InputDataError if there is none."""
    data = b""
    for chunk in _chunks(path, label):
        data += chunk
        if b"\n" in chunk or len(data) > _HEADER_LIMIT:
            break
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
    """A hint when a one-column header looks like another separator was used."""
    if len(names) != 1:
        return ""
    for sep, word in ((";", "semicolons"), ("\t", "tabs")):
        if sep in names[0]:
            return f"; the header seems to be separated by {word}, but only commas are supported"
    return ""


def where_data_row(path: Path, data_row: int) -> str:
    """A 1-based data row for a message, with its line number when found."""
    seen = 0
    for number, (_, blank) in enumerate(_line_lengths(path), start=1):
        seen += number > 1 and not blank
        if seen == data_row:
            return f"data row {data_row} (line {number})"
    return f"data row {data_row}"


def first_unparsable(values: pa.Array) -> int | None:
    """The index of the first string that is not a number (whitespace aside), or None."""
    def parses(part: pa.Array) -> bool:
        try:
            pc.cast(pc.utf8_trim_whitespace(part.cast(pa.string())), pa.float64())
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
            return False
        return True

    if parses(values):
        return None
    good, bad = 0, len(values)  # values[:good] parse, values[:bad] do not
    while bad - good > 1:
        middle = (good + bad) // 2
        good, bad = (middle, bad) if parses(values.slice(0, middle)) else (good, middle)
    return good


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


def duplicated(names: Sequence[str], wanted: Iterable[str]) -> str | None:
    """A message part about the first ``wanted`` name appearing twice, else None."""
    for name in wanted:
        positions = [i + 1 for i, n in enumerate(names) if n == name]
        if len(positions) > 1:
            listed = ", ".join(str(p) for p in positions)
            return f"column {name!r} appears {len(positions)} times (columns {listed})"
    return None


def _options(header: Sequence[str], include: Sequence[int] | None, types: dict[int, pa.DataType],
             strict: bool, threads: bool) -> tuple[pacsv.ReadOptions, pacsv.ConvertOptions]:
    names = generated_names(len(header))
    convert = pacsv.ConvertOptions(column_types={names[i]: kind for i, kind in types.items()})
    if include is not None:
        convert.include_columns = [names[i] for i in include]
    if strict:  # an empty field or "NA" in a float column is not a number
        convert.null_values, convert.strings_can_be_null = [], False
    read = pacsv.ReadOptions(column_names=names, skip_rows=1, block_size=STREAM_BLOCK,
                             use_threads=threads)
    return read, convert


def read_csv(
    path: Path,
    label: str,
    header: Sequence[str],
    *,
    float_columns: Sequence[int] = (),
) -> pa.Table:
    """A whole CSV on pyarrow's threads, columns ``c0, c1, ...`` (real names may repeat),
    ``float_columns`` as float64 (empty fields and ``NA`` as nulls)."""
    types = {i: pa.float64() for i in float_columns}
    read, convert = _options(header, None, types, strict=False, threads=True)
    try:
        return pacsv.read_csv(str(path), read_options=read, convert_options=convert)
    except pa.ArrowInvalid as exc:  # pyarrow names the row when it reads on one thread
        for _ in stream_csv(path, label, header, include=None, types=types, strict=False):
            pass
        raise InputDataError(f"{label}: cannot read as CSV: {exc}") from None
    except (OSError, pa.ArrowException) as exc:
        raise InputDataError(f"{label}: cannot read the file: {exc}") from None


def stream_csv(
    path: Path,
    label: str,
    header: Sequence[str],
    *,
    include: Sequence[int] | None,
    types: dict[int, pa.DataType],
    strict: bool = True,
) -> Iterator[pa.RecordBatch]:
    """The CSV block by block on one thread: the columns at ``include`` (None: all), those
    at the keys of ``types`` read as that type; with ``strict`` an empty field or ``NA`` is
    not a number. Errors name the column, the data row and its line."""
    read, convert = _options(header, include, types, strict, threads=False)
    try:
        with pacsv.open_csv(str(path), read_options=read, convert_options=convert) as reader:
            yield from reader
    except pa.ArrowInvalid as exc:
        raise _explain(path, label, header, str(exc)) from None
    except (OSError, pa.ArrowException) as exc:
        raise InputDataError(f"{label}: cannot read the file: {exc}") from None


def _explain(path: Path, label: str, header: Sequence[str], message: str) -> InputDataError:
    """pyarrow's CSV error (on one thread it names the row) naming column, row and line."""
    row = re.search(r"Row #(\d+)", message)  # counts the header as row 1
    where = where_data_row(path, int(row.group(1)) - 1) if row else ""
    column = re.search(r"In CSV column #(\d+)", message)
    value = re.search(r"invalid value '(.*)'$", message, re.DOTALL)
    counts = re.search(r"Expected (\d+) columns, got (\d+)", message)
    straddles = "straddl" in message  # a row longer than a block, refused as such
    long = _first_long_line(path) if straddles or (row and not column) else None
    if long is not None and (straddles or long == where):
        return InputDataError(
            f"{label}: {long} is longer than {STREAM_BLOCK} bytes; a log row is a few "
            "hundred bytes (a missing line break or a binary file?)")
    if column and row and value:
        name = header[int(column.group(1))]
        return InputDataError(f"{label}: column {name!r}, {where}: "
                              f"{describe_bad_value(value.group(1))}")
    if counts and row:
        return InputDataError(f"{label}: {where}: {counts.group(2)} fields, but the header "
                              f"has {counts.group(1)} columns")
    if row:
        return InputDataError(f"{label}: {where}: cannot parse the row: {message}")
    return InputDataError(f"{label}: cannot read as CSV: {message}")


def _first_long_line(path: Path) -> str | None:
    """Where the first line longer than a block is, or None."""
    rows = 0
    for number, (length, blank) in enumerate(_line_lengths(path), start=1):
        if length > STREAM_BLOCK:
            return "the header line" if number == 1 else f"data row {rows + 1} (line {number})"
        rows += number > 1 and not blank
    return None


def count_lines(path: Path, label: str) -> tuple[int, bytes]:
    """The lines after the header (blank ones too) and the last non-blank line."""
    count = 0
    window = b""  # the file's last bytes
    for chunk in _chunks(path, label, 16 << 20):
        count += int(np.count_nonzero(np.frombuffer(chunk, np.uint8) == 10))
        window = (window + chunk[-_TAIL:])[-_TAIL:]
    pieces = window.split(b"\n")
    if len(window) == _TAIL:
        pieces = pieces[1:]  # the first piece may be the end of a longer line
    last = next((line.rstrip(b"\r") for line in reversed(pieces) if line.strip(b"\r \t")), b"")
    lines = count + (0 if window.endswith(b"\n") else 1)
    return max(lines - 1, 0), last
