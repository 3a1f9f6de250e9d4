"""A drive's logs: what their columns hold and how they are read and checked.

:func:`~imekf.logs.reading.read_log` / :func:`~imekf.logs.reading.open_log` read a
logged drive record (CSV or Parquet), whole or batch by batch, into
:class:`~imekf.logs.reading.LoggedData`: its voltage and current layouts (alpha-beta,
phases, duty cycles), time units, and the checks that name the file, the column and the
row. :mod:`imekf.logs.log_format` maps a drive's own columns and scaling (ADC counts,
per unit, timer counts) to those quantities. These names are also imported here on
first use, so that ``import imekf.logs`` stays cheap.
"""

from __future__ import annotations

from imekf.lazy import lazy_names

_LAZY = {
    "LoggedData": "imekf.logs.reading",
    "LogStream": "imekf.logs.reading",
    "open_log": "imekf.logs.reading",
    "read_log": "imekf.logs.reading",
    "LogFormat": "imekf.logs.log_format",
    "read_log_format": "imekf.logs.log_format",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
