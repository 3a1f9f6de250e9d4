"""Self-contained interactive pages (``report.html``) of run folders, with plotly.

``write_run_page`` (reproduce, simulate), ``write_compare_page`` (compare),
``write_estimate_page`` (estimate --plot) and :func:`rebuild_report`, which
builds the page of a run or compare folder from its files (``imekf report``).
See docs/reports.md.
"""

from __future__ import annotations

import os
from pathlib import Path

from imekf.errors import InputDataError

__all__ = ["folder_kind", "rebuild_report"]


def folder_kind(folder: Path) -> str:
    """``"run"`` (metrics.json) or ``"compare"`` (comparison.json)."""
    if (folder / "comparison.json").exists():
        return "compare"
    if (folder / "metrics.json").exists():
        return "run"
    raise InputDataError(f"{folder}: neither metrics.json (a reproduce or simulate folder) "
                         "nor comparison.json (a compare folder)")


def rebuild_report(folder: str | Path, max_points: int | None = None) -> Path:
    """(Re)write ``FOLDER/report.html`` from the folder's files.

    Parameters
    ----------
    folder : str or Path
        A folder written by ``imekf reproduce``, ``simulate`` or ``compare``.
    max_points : int, optional
        Drawn points per trace (default :data:`envelope.DEFAULT_MAX_POINTS` for
        a run, :data:`envelope.COMPARE_MAX_POINTS` for a compare folder).

    Raises
    ------
    InputDataError
        Not such a folder, unreadable or malformed files, or no write access.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputDataError(f"{folder}: no such folder")
    kind = folder_kind(folder)
    if max_points is not None and max_points < 2:
        raise InputDataError(f"--max-points must be at least 2, got {max_points}")
    target = folder / "report.html"
    if not os.access(folder, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        raise InputDataError(f"{target}: cannot write here")
    if kind == "compare":
        from imekf.reports.html.compare_page import write_compare_page
        from imekf.reports.html.envelope import COMPARE_MAX_POINTS

        return write_compare_page(folder, max_points or COMPARE_MAX_POINTS)
    from imekf.reports.html.envelope import DEFAULT_MAX_POINTS
    from imekf.reports.html.run_page import read_run_folder, write_run_page

    columns, document = read_run_folder(folder)
    return write_run_page(folder, columns, document, max_points or DEFAULT_MAX_POINTS)
