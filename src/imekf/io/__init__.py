"""File input and output: logged drive data, result tables, atomic writing.

:func:`~imekf.io.logs.read_log` / :func:`~imekf.io.logs.open_log` read a logged drive
record, whole or batch by batch; :func:`~imekf.io.tables.write_table` /
:func:`~imekf.io.tables.read_table` column tables; :func:`~imekf.io.atomic.atomic_write`
writes a file completely or not at all. These names are also imported here on first
use, so that ``import imekf.io`` stays cheap.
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
