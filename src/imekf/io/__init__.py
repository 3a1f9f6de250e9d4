"""File input and output: logged drive data, result tables, atomic writing.

Modules
-------
:mod:`imekf.io.logs`
    :func:`~imekf.io.logs.read_log` reads a logged drive record (CSV or
    Parquet) into :class:`~imekf.io.logs.LoggedData`;
    :func:`~imekf.io.logs.open_log` reads it batch by batch
    (:class:`~imekf.io.logs.LogStream`), in bounded memory.
:mod:`imekf.io.tables`
    :func:`~imekf.io.tables.write_table` / :func:`~imekf.io.tables.read_table`
    for column tables (CSV or Parquet).
:mod:`imekf.io.atomic`
    :func:`~imekf.io.atomic.atomic_write` and helpers: write a file completely
    or not at all.

The names above are also available from :mod:`imekf.io` itself; they are
imported on first use so that ``import imekf.io`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "LoggedData": "imekf.io.logs",
    "LogStream": "imekf.io.logs",
    "open_log": "imekf.io.logs",
    "read_log": "imekf.io.logs",
    "read_table": "imekf.io.tables",
    "write_table": "imekf.io.tables",
    "write_table_batches": "imekf.io.tables",
    "atomic_open": "imekf.io.atomic",
    "atomic_write": "imekf.io.atomic",
    "atomic_write_bytes": "imekf.io.atomic",
    "atomic_write_text": "imekf.io.atomic",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'imekf.io' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
