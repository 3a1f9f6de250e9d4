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

__all__ = ["folder_kind", "page_after_results", "rebuild_report"]


def page_after_results(folder: Path, write) -> Path:
    """``write()`` the page of a folder whose results are already in place; return its
    path. A page that cannot be written (a full disk) is one error that says the results
    stand and how to build the page later."""
    try:
        return write()
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        raise InputDataError(f"{where}{exc.strerror or exc}; the results in {folder} are "
                             f"complete: imekf report {folder} builds the page") from None


def folder_kind(folder: Path) -> str:
    """``"compare"`` (comparison.json) or ``"run"`` (metrics.json); a link counts."""
    if os.path.lexists(folder / "comparison.json"):
        return "compare"
    if os.path.lexists(folder / "metrics.json"):
        return "run"
    raise InputDataError(f"{folder}: neither metrics.json (a reproduce or simulate folder) "
                         "nor comparison.json (a compare folder)")


def rebuild_report(folder: str | os.PathLike[str], max_points: int | None = None) -> Path:
    """(Re)write ``FOLDER/report.html`` from the folder's files.

    The page's path is checked first (:class:`imekf.io.output_paths.Outputs`: not a
    folder, not a link to one of the files read, a folder that can be written); then
    every file is read and checked (:mod:`imekf.reports.html.folder_files`); the page
    is written last, atomically.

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
        Not such a folder, unreadable or malformed files (naming the file, the
        key or column and the row), or a page that cannot be written there.
    """
    text = os.fspath(folder)
    if not text.strip():
        raise InputDataError("RUN_DIR: empty folder name")
    folder = Path(text)
    if not os.path.lexists(folder):
        raise InputDataError(f"{folder}: no such folder")
    if not folder.is_dir():
        raise InputDataError(f"{folder}: not a folder (give the folder a run or compare "
                             "wrote)")
    kind = folder_kind(folder)
    if max_points is not None and max_points < 2:
        raise InputDataError(f"--max-points must be at least 2, got {max_points}")
    from imekf.io.output_paths import Outputs

    if kind == "compare":
        from imekf.reports.html.compare_page import input_files

        inputs = input_files(folder)
    else:
        from imekf.reports.html.run_page import TRACES_FILES

        inputs = [folder / "metrics.json", *(folder / name for name in TRACES_FILES)]
    target = Outputs(inputs).file(folder / "report.html", "the page", (".html",))
    if os.path.lexists(target) and not os.access(target, os.W_OK):
        raise InputDataError(f"{target}: cannot write here (the file is read-only)")
    if kind == "compare":
        from imekf.reports.html.compare_page import compare_page, read_compare_folder
        from imekf.reports.html.envelope import COMPARE_MAX_POINTS

        rows, settings, traces = read_compare_folder(folder)
        page = compare_page(rows, settings, traces, max_points or COMPARE_MAX_POINTS)
    else:
        from imekf.reports.html.envelope import DEFAULT_MAX_POINTS
        from imekf.reports.html.run_page import read_run_folder, run_page

        columns, document = read_run_folder(folder)
        page = run_page(columns, document, folder, max_points or DEFAULT_MAX_POINTS)
    from imekf.io.atomic import FileSet

    with FileSet() as files:
        files.write_text(target, page)
    return target
