"""File plumbing: column tables (CSV, Parquet), TOML files, atomic writing, output paths.

:func:`~imekf.io.tables.write_table` / :func:`~imekf.io.tables.read_table` column
tables; :func:`~imekf.io.atomic.atomic_write` writes a file completely or not at all;
:mod:`imekf.io.csv_reading` reads CSV text with messages naming the row. The names
below are also imported here on first use, so that ``import imekf.io`` stays cheap. A
drive's logs are read by :mod:`imekf.logs`.
"""

from __future__ import annotations

from imekf.lazy import lazy_names

_LAZY = {
    "read_table": "imekf.io.tables",
    "write_table": "imekf.io.tables",
    "write_table_batches": "imekf.io.tables",
    "atomic_open": "imekf.io.atomic",
    "atomic_write": "imekf.io.atomic",
    "atomic_write_bytes": "imekf.io.atomic",
    "atomic_write_text": "imekf.io.atomic",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
