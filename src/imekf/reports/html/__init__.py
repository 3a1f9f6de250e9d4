"""Self-contained interactive pages of the folders the commands write, with plotly.

``write_run_page`` (reproduce, simulate), ``write_compare_page`` (compare),
``write_sweep_page`` (sweep), ``write_tune_page`` (tune), ``write_identify_page``
(identify: ``MOTOR.html`` beside the motor file), ``write_estimate_page`` (estimate
--plot) and :func:`rebuild_report`, which builds the page of a folder (or of an
identification's motor file) from its files (``imekf report``). See docs/reports.md.
"""

from __future__ import annotations

import os
from pathlib import Path

from imekf.errors import InputDataError

__all__ = ["FOLDER_KINDS", "folder_kind", "page_after_results", "rebuild_report"]

FOLDER_KINDS = (
    ("run", "metrics.json", "reproduce, simulate"),
    ("compare", "comparison.json", "compare"),
    ("sweep", "study.json", "sweep"),
    ("tune", "ekf.toml", "tune"),
)
"""Each kind of folder, the file by which its command knows a folder it wrote, and the
commands that write it; looked for in this order."""


def page_after_results(folder: Path, write, report: Path | None = None) -> Path:
    """``write()`` the page of a folder whose results are already in place; return its
    path. A page that cannot be written (a full disk) is one error that says the results
    stand and how to build the page later (``imekf report REPORT``, default the folder)."""
    try:
        return write()
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        raise InputDataError(f"{where}{exc.strerror or exc}; the results in {folder} are "
                             f"complete: imekf report {report or folder} builds the page"
                             ) from None


def folder_kind(folder: Path) -> str:
    """The kind of a folder (:data:`FOLDER_KINDS`) by the file its command knows it by
    (a link counts)."""
    for kind, name, _ in FOLDER_KINDS:
        if os.path.lexists(Path(folder) / name):
            return kind
    files = ", ".join(f"{name} ({commands})" for _, name, commands in FOLDER_KINDS[:-1])
    last = FOLDER_KINDS[-1]
    raise InputDataError(f"{folder}: neither {files} nor {last[1]} ({last[2]}): not a folder "
                         "an imekf command writes (the page of imekf identify: imekf report "
                         "MOTOR.toml)")


def _page_of(path: Path, kind: str):
    """The input files, the page's path and the builder ``build(max_points) -> html`` of a
    folder (or, ``identify``, a motor file) of ``kind``."""
    if kind == "compare":
        from imekf.reports.html import compare_page as module
        from imekf.reports.html.envelope import COMPARE_MAX_POINTS

        def build(max_points):
            rows, settings, traces = module.read_compare_folder(path)
            return module.compare_page(rows, settings, traces, max_points or COMPARE_MAX_POINTS)

        return module.input_files(path), path / "report.html", build
    if kind == "run":
        from imekf.reports.html import run_page as module
        from imekf.reports.html.envelope import DEFAULT_MAX_POINTS

        def build(max_points):
            columns, document = module.read_run_folder(path)
            return module.run_page(columns, document, path, max_points or DEFAULT_MAX_POINTS)

        inputs = [path / "metrics.json", *(path / name for name in module.TRACES_FILES)]
        return inputs, path / "report.html", build
    if kind == "sweep":
        from imekf.reports.html import sweep_page as module

        return (module.input_files(path), path / "report.html",
                lambda _: module.sweep_page(module.read_sweep_folder(path), path))
    if kind == "tune":
        from imekf.reports.html import tune_page as module

        return (module.input_files(path), path / "report.html",
                lambda _: module.tune_page(module.read_tune_folder(path), path))
    from imekf.reports.html import identify_page as module
    from imekf.reports.identify_report import page_path

    def build(max_points):
        return module.identify_page(module.read_identify_files(path), path,
                                    max_points or module.IDENTIFY_MAX_POINTS)

    return module.input_files(path), page_path(path), build


TRACED = ("run", "compare", "identify")
"""The kinds whose pages draw traces (``--max-points``)."""


def rebuild_report(folder: str | os.PathLike[str], max_points: int | None = None) -> Path:
    """(Re)write the page of a folder from its files: ``FOLDER/report.html``, or, for a
    motor file of ``imekf identify``, ``MOTOR.html`` beside it.

    The page's path is checked first (:class:`imekf.io.output_paths.Outputs`: not a
    folder, not a link to one of the files read, a folder that can be written); then
    every file is read and checked (:mod:`imekf.reports.html.folder_files`,
    :mod:`imekf.reports.html.result_files`); the page is written last, atomically.

    Parameters
    ----------
    folder : str or Path
        A folder written by ``imekf reproduce``, ``simulate``, ``compare``, ``sweep`` or
        ``tune`` (:data:`FOLDER_KINDS`), or the motor file (``.toml``) written by
        ``imekf identify``.
    max_points : int, optional
        Drawn points per trace of a page with traces (default
        :data:`envelope.DEFAULT_MAX_POINTS` for a run,
        :data:`envelope.COMPARE_MAX_POINTS` for a compare folder,
        :data:`identify_page.IDENTIFY_MAX_POINTS` for an identification); refused for
        the pages without traces (sweep, tune).

    Raises
    ------
    InputDataError
        Not such a folder or file, unreadable or malformed files (naming the file, the
        key or column and the row), or a page that cannot be written there.
    """
    text = os.fspath(folder)
    if not text.strip():
        raise InputDataError("RUN_DIR: empty folder name")
    path = Path(text)
    if not os.path.lexists(path):
        raise InputDataError(f"{path}: no such folder")
    if path.is_dir():
        kind = folder_kind(path)
    elif path.suffix.lower() == ".toml" and path.is_file():
        kind = "identify"
    else:
        raise InputDataError(f"{path}: not a folder (give the folder a command wrote, or the "
                             "motor file .toml of imekf identify)")
    if max_points is not None and max_points < 2:
        raise InputDataError(f"--max-points must be at least 2, got {max_points}")
    if max_points is not None and kind not in TRACED:
        raise InputDataError(f"--max-points {max_points}: the page of a {kind} folder draws no "
                             "traces (it is for run, compare and identify pages)")
    from imekf.io.output_paths import Outputs

    inputs, page, build = _page_of(path, kind)
    target = Outputs(inputs).file(page, "the page", (".html",))
    if os.path.lexists(target) and not os.access(target, os.W_OK):
        raise InputDataError(f"{target}: cannot write here (the file is read-only)")
    html = build(max_points)
    from imekf.io.atomic import FileSet

    with FileSet() as files:
        files.write_text(target, html)
    return target
