"""The contract for ``imekf report RUN_DIR``, table by table.

Every file a page is built from, of a run folder (``metrics.json``, ``traces.csv``
or ``traces.parquet``) and of a compare folder (``comparison.json``,
``settings.json``, ``traces/SCENARIO/ESTIMATOR.parquet``), broken in each way
(unreadable, a folder, not UTF-8, not JSON, of the wrong shape, a missing column,
text, NaN, no rows); folders no command wrote; a bad page path (``report.html``);
a full disk and Ctrl-C while the page is written: exit 2 (130 for Ctrl-C), one
``error:`` line naming the file (with its folder) and the key or column and row,
no file created or changed. The folders are small and made here (200 rows).
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from contract_check import CORPUS, assert_refused, error_lines, run_cli, snapshot

from imekf.io.tables import write_table
from imekf.reports.compare_report import COLUMNS
from imekf.reports.drive_report import TRACE_UNITS

ROWS = 200
T = 1e-4


def trace_columns(rows: int = ROWS) -> dict[str, np.ndarray]:
    """Every column of a run's traces: a start to 600 rpm, a flux, positive covariances."""
    t = np.arange(rows) * T
    columns = {name: np.sin(2 * np.pi * 20 * t + k) for k, name in enumerate(TRACE_UNITS)}
    columns["t"] = t
    columns["speed_rpm"] = 600 * t / t[-1]
    columns["speed_rpm_hat"] = columns["speed_rpm"] + 0.5
    for name in TRACE_UNITS:
        if name.startswith("p_"):
            columns[name] = np.full(rows, 1e-3)
    return columns


DOCUMENT = {
    "metrics": {"steady_speed_rpm": 600.0, "speed_error_rms_rpm_steady": 0.5,
                "electrical_frequency_hz": 20.0, "flux_angle_error_deg": float("nan")},
    "limits": {"speed_error_rms_rpm_steady": {"text": "< 1 rpm", "lower": None, "upper": 1.0,
                                              "met": True}},
    "assessment": {"verdict": "ok", "rule": "the rule"},
    "diverged": False, "divergence_message": None, "fault": None,
    "settings": {"scenario": "tiny", "motor": "motulator-2.2kw", "steady_window_s": 0.01,
                 "drive": {"sensorless": True, "estimator": "ekf"}},
    "assumptions": ["a made-up run"],
}


@pytest.fixture()
def run(tmp_path) -> Path:
    """A run folder (as ``imekf simulate`` writes it, small): run/metrics.json, traces.csv."""
    folder = tmp_path / "run"
    folder.mkdir()
    write_table(folder / "traces.csv", trace_columns())
    (folder / "metrics.json").write_text(json.dumps(DOCUMENT, indent=2))
    return folder


def compare_row(scenario: str, estimator: str) -> dict:
    row = {key: 1.0 for key, _, _ in COLUMNS}
    row.update(scenario=scenario, estimator=estimator, verdict="ok", extra_error="-",
               convergence_time_s=float("nan"), diverged=False)
    return row


def write_parquet(path: Path, columns: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(columns), path)


def compare_traces(rows: int = ROWS) -> dict:
    t = np.arange(rows) * T
    return {"t": t, "speed_rpm": np.linspace(0, 600, rows, dtype=np.float32),
            "speed_rpm_hat": np.linspace(1, 601, rows, dtype=np.float32),
            "speed_reference_rpm": np.full(rows, 600.0, dtype=np.float32)}


@pytest.fixture()
def cmp(tmp_path) -> Path:
    """A compare folder: cmp/comparison.json, settings.json, traces/a/{ekf,mras}.parquet."""
    folder = tmp_path / "cmp"
    folder.mkdir()
    rows = [compare_row("a", "ekf"), compare_row("a", "mras")]
    (folder / "comparison.json").write_text(json.dumps(rows, indent=2))
    (folder / "settings.json").write_text(json.dumps(
        {"estimators": ["ekf", "mras"], "scenarios": [
            {"scenario": "a", "description": "a made-up scenario", "motor": "m",
             "duration_s": 0.02}]}))
    write_parquet(folder / "traces" / "a" / "ekf.parquet", compare_traces())
    write_parquet(folder / "traces" / "a" / "mras.parquet", compare_traces(ROWS // 2))
    return folder


def report(folder: str = "run", *extra: str) -> list[str]:
    return ["report", folder, *extra]


def test_the_folders_here_give_pages(run, cmp):
    """The corpus breaks good folders: these."""
    for folder in (run, cmp):
        status, out, err = run_cli(["report", str(folder)])
        assert status == 0 and err == "", err
        assert (folder / "report.html").stat().st_size > 1e6
        assert not [p for p in os.listdir(folder) if ".tmp-" in p]


# --------------------------------------------------------------- breaking files

def _json(document):
    return lambda path: path.write_text(json.dumps(document))


def _with(change):
    """DOCUMENT changed by ``change(document)`` (in place), as JSON."""
    def write(path):
        document = json.loads(json.dumps(DOCUMENT))
        change(document)
        path.write_text(json.dumps(document))
    return write


def _bytes(data: bytes):
    return lambda path: path.write_bytes(data)


def _folder(path: Path) -> None:
    path.unlink()
    path.mkdir()


def _dangling(path: Path) -> None:
    path.unlink()
    path.symlink_to("gone")


def _fifo(path: Path) -> None:
    path.unlink()
    os.mkfifo(path)


COMMON = [
    # (id, change, words): what breaks any file
    ("empty", _bytes(b""), ["empty"]),
    ("a-folder", _folder, ["folder"]),
    ("dangling-link", _dangling, ["missing file"]),
    ("a-pipe", _fifo, ["not a regular file"]),
]
JSON_FILE = COMMON + [
    ("not-utf8", _bytes(b'{"metrics": "\xff"}'), ["UTF-8", "line 1"]),
    ("not-json", _bytes(b"{metrics: 1}"), ["not JSON", "line 1"]),
    ("truncated", _bytes(b'{"metrics": {"a": 1'), ["not JSON"]),
    ("nested-too-deeply", _bytes(b"[" * 100_000 + b"]" * 100_000), ["nested"]),
    ("nested-beyond-a-page", _bytes(b'{"a": ' + b"[" * 500 + b"]" * 500 + b"}"), ["nested"]),
]


def _set(key, value):
    def change(document):
        *path, last = key.split(".")
        node = document
        for part in path:
            node = node[part]
        node[last] = value
    return change


METRICS = JSON_FILE + [
    ("a-list", _json([1, 2]), ["expected an object"]),
    ("no-metrics", _json({"settings": {}}), ["'metrics'"]),
    ("metrics-a-list", _with(_set("metrics", [1.0])), ["'metrics'", "a list"]),
    ("metric-text", _with(_set("metrics.steady_speed_rpm", "600 rpm")),
     ["metrics.steady_speed_rpm", "text"]),
    ("metric-true", _with(_set("metrics.electrical_frequency_hz", True)),
     ["metrics.electrical_frequency_hz", "true/false"]),
    ("metric-object", _with(_set("metrics.steady_speed_rpm", {"value": 1})),
     ["metrics.steady_speed_rpm"]),
    ("limits-a-list", _with(_set("limits", ["< 1 rpm"])), ["'limits'"]),
    ("limit-text", _with(_set("limits.speed_error_rms_rpm_steady", "< 1 rpm")),
     ["limits.speed_error_rms_rpm_steady"]),
    ("limit-without-met", _with(lambda d: d["limits"]["speed_error_rms_rpm_steady"].pop("met")),
     ["limits.speed_error_rms_rpm_steady", "'met'"]),
    ("limit-met-text", _with(_set("limits.speed_error_rms_rpm_steady.met", "yes")),
     ["limits.speed_error_rms_rpm_steady.met"]),
    ("verdict-a-number", _with(_set("assessment.verdict", 1)), ["assessment.verdict"]),
    ("assessment-text", _with(_set("assessment", "ok")), ["'assessment'"]),
    ("settings-text", _with(_set("settings", "fast")), ["'settings'"]),
    ("drive-a-number", _with(_set("settings.drive", 5)), ["settings.drive"]),
    ("description-a-list", _with(_set("settings.description", ["x"])),
     ["settings.description"]),
    ("diverged-text", _with(_set("diverged", "no")), ["'diverged'"]),
    ("fault-a-number", _with(_set("fault", 3)), ["'fault'"]),
    ("assumptions-text", _with(_set("assumptions", "none")), ["'assumptions'"]),
    ("assumption-a-number", _with(_set("assumptions", ["a", 2])), ["assumptions item 2"]),
]


@pytest.mark.parametrize("case, change, words", METRICS, ids=[c[0] for c in METRICS])
def test_bad_metrics_json(run, case, change, words):
    change(run / "metrics.json")
    assert_refused(report(), run.parent, ["run/metrics.json", *words], "report: metrics.json")


def _cell(row: int, column: str, token: str):
    def change(path: Path):
        lines = path.read_text().splitlines(keepends=True)
        k = lines[0].rstrip("\n").split(",").index(column)
        cells = lines[row].rstrip("\n").split(",")
        cells[k] = token
        lines[row] = ",".join(cells) + "\n"
        path.write_text("".join(lines))
    return change


def _table(change):
    return lambda path: write_table(path, change(trace_columns()))


def _rows(count: int):
    def change(path: Path):
        lines = path.read_text().splitlines(keepends=True)
        path.write_text("".join(lines[:count + 1]))
    return change


def _uneven(columns):
    columns["t"] = columns["t"].copy()
    columns["t"][50:] += 0.5 * T
    return columns


TRACES = COMMON + [
    ("header-only", _rows(0), ["no data rows"]),
    ("one-row", _rows(1), ["1 data row"]),
    ("text", _cell(7, "speed_rpm_hat", "fast"), ["'speed_rpm_hat'", "row 7", "'fast'"]),
    ("empty-field", _cell(9, "psi_alpha", ""), ["'psi_alpha'", "row 9", "NaN"]),
    ("nan", _cell(3, "torque", "nan"), ["'torque'", "row 3", "NaN"]),
    ("inf", _cell(4, "i_q", "inf"), ["'i_q'", "row 4", "inf"]),
    ("beyond-float32", _cell(5, "u_alpha", "1e300"), ["'u_alpha'", "row 5", "beyond"]),
    ("true-false", _table(lambda c: {**c, "i_d": np.arange(ROWS) % 2 == 0}),
     ["'i_d'", "true/false"]),
    ("no-t", _table(lambda c: {k: v for k, v in c.items() if k != "t"}), ["'t'"]),
    ("nothing-drawn", _table(lambda c: {"t": c["t"], "x": c["t"]}), ["none of the columns"]),
    ("time-backwards", _cell(20, "t", "0"), ["'t'", "row 20"]),
    ("time-repeated", _cell(20, "t", "0.0018"), ["'t'", "row 20"]),
    ("time-uneven", _table(_uneven), ["'t'", "row 51", "evenly"]),
    ("text-time", _cell(2, "t", "noon"), ["'t'", "row 2", "'noon'"]),
    ("ragged-row", _cell(6, "i_d", "1,2"), ["row 6"]),
    ("repeated-column", lambda p: p.write_text(p.read_text().replace("i_q,", "i_d,", 1)),
     ["'i_d'"]),
    ("not-utf8", lambda p: p.write_bytes(p.read_bytes().replace(b"\n0.0005,", b"\n\xff,", 1)),
     ["'t'", "row 6", "UTF-8"]),
]


@pytest.mark.parametrize("case, change, words", TRACES, ids=[c[0] for c in TRACES])
def test_bad_traces_csv(run, case, change, words):
    change(run / "traces.csv")
    assert_refused(report(), run.parent, ["run/traces.csv", *words], "report: traces.csv")


PARQUET = [
    ("not-parquet", lambda p: p.write_text("t,speed_rpm\n0,1\n"), ["Parquet"]),
    ("text-column", lambda p: write_parquet(p, {"t": np.arange(3) * T,
                                                "speed_rpm": ["a", "b", "c"]}),
     ["'speed_rpm'", "row 1", "'a'"]),
    ("no-rows", lambda p: write_parquet(p, {k: v[:0] for k, v in trace_columns().items()}),
     ["no data rows"]),
    ("timestamps", lambda p: write_parquet(p, {"t": pa.array(np.arange(3), pa.timestamp("s")),
                                               "speed_rpm": [1.0, 2.0, 3.0]}),
     ["'t'"]),
    ("nan", lambda p: write_parquet(p, {**trace_columns(), "speed_rpm": np.full(ROWS, np.nan)}),
     ["'speed_rpm'", "row 1", "NaN"]),
]


@pytest.mark.parametrize("case, change, words", PARQUET, ids=[c[0] for c in PARQUET])
def test_bad_traces_parquet(run, case, change, words):
    (run / "traces.csv").unlink()
    change(run / "traces.parquet")
    assert_refused(report(), run.parent, ["run/traces.parquet", *words],
                   "report: traces.parquet")


def test_a_run_folder_without_traces(run):
    (run / "traces.csv").unlink()
    assert_refused(report(), run.parent, ["run", "no traces.csv"], "report: traces.csv")


def test_unreadable_metrics_json(run, monkeypatch):
    import sys

    real = Path.read_bytes

    def read_bytes(path):  # as for a file of another user (the tests may run as root)
        caller = sys._getframe(1).f_globals.get("__name__", "")
        if path.name == "metrics.json" and caller.startswith("imekf."):
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(Path, "read_bytes", read_bytes)
    assert_refused(report(), run.parent, ["run/metrics.json", "Permission denied"],
                   "report: metrics.json")


# ---------------------------------------------------------------- compare folders

def _rows_json(change):
    def write(path: Path):
        rows = [compare_row("a", "ekf"), compare_row("a", "mras")]
        change(rows)
        path.write_text(json.dumps(rows))
    return write


def _row_set(key, value, row=1):
    def change(rows):
        rows[row - 1][key] = value
    return change


COMPARISON = JSON_FILE + [
    ("no-rows", _json([]), ["no table rows"]),
    ("an-object", _json({"rows": []}), ["expected a list"]),
    ("row-a-list", _rows_json(lambda rows: rows.append(["a"])), ["row 3"]),
    ("row-lacks-verdict", _rows_json(lambda rows: rows[1].pop("verdict")),
     ["row 2", "verdict"]),
    ("scenario-a-path", _rows_json(_row_set("scenario", "../../etc")),
     ["row 1", "'scenario'", "not a name"]),
    ("scenario-absolute", _rows_json(_row_set("scenario", "/tmp")),
     ["row 1", "'scenario'", "not a name"]),
    ("estimator-empty", _rows_json(_row_set("estimator", "", 2)),
     ["row 2", "'estimator'", "not a name"]),
    ("estimator-a-number", _rows_json(_row_set("estimator", 7)), ["row 1", "'estimator'"]),
    ("verdict-a-number", _rows_json(_row_set("verdict", 0)), ["row 1", "'verdict'"]),
    ("number-as-text", _rows_json(_row_set("speed_error_rms_rpm", "2.5")),
     ["row 1", "'speed_error_rms_rpm'", "text"]),
    ("number-null", _rows_json(_row_set("flux_angle_error_deg", None, 2)),
     ["row 2", "'flux_angle_error_deg'", "null"]),
    ("number-true", _rows_json(_row_set("convergence_time_s", True)),
     ["row 1", "'convergence_time_s'", "true/false"]),
    ("diverged-text", _rows_json(_row_set("diverged", "no")), ["row 1", "'diverged'"]),
    ("a-cell-twice", _rows_json(lambda rows: rows.append(compare_row("a", "ekf"))),
     ["row 3", "row 1", "'ekf'"]),
]


@pytest.mark.parametrize("case, change, words", COMPARISON, ids=[c[0] for c in COMPARISON])
def test_bad_comparison_json(cmp, case, change, words):
    change(cmp / "comparison.json")
    assert_refused(report("cmp"), cmp.parent, ["cmp/comparison.json", *words],
                   "report: comparison.json")


SETTINGS = JSON_FILE + [
    ("a-list", _json(["ekf"]), ["an object"]),
    ("scenarios-text", _json({"scenarios": "a"}), ["'scenarios'"]),
    ("scenario-without-name", _json({"scenarios": [{"motor": "m"}]}),
     ["scenarios item 1", "'scenario'"]),
    ("scenario-name-a-number", _json({"scenarios": [{"scenario": 1}]}),
     ["scenarios item 1"]),
    ("description-a-number", _json({"scenarios": [{"scenario": "a", "description": 5}]}),
     ["scenarios item 1", "'description'"]),
    ("duration-text", _json({"scenarios": [{"scenario": "a", "duration_s": "1 s"}]}),
     ["scenarios item 1", "'duration_s'"]),
]


@pytest.mark.parametrize("case, change, words", SETTINGS, ids=[c[0] for c in SETTINGS])
def test_bad_settings_json(cmp, case, change, words):
    change(cmp / "settings.json")
    assert_refused(report("cmp"), cmp.parent, ["cmp/settings.json", *words],
                   "report: settings.json")


def _compare_table(change):
    return lambda path: write_parquet(path, change(compare_traces()))


COMPARE_TRACES = COMMON[1:] + [
    ("not-parquet", lambda p: p.write_text("t\n0\n"), ["Parquet"]),
    ("no-speed_rpm_hat", _compare_table(lambda c: {k: v for k, v in c.items()
                                                   if k != "speed_rpm_hat"}),
     ["'speed_rpm_hat'"]),
    ("text-column", _compare_table(lambda c: {**c, "speed_rpm": [f"{v}" for v in c["t"]]}),
     ["'speed_rpm'", "stored as text"]),
    ("nan", _compare_table(lambda c: {**c, "speed_rpm_hat": np.full(ROWS, np.nan)}),
     ["'speed_rpm_hat'", "row 1", "NaN"]),
    ("no-rows", _compare_table(lambda c: {k: v[:0] for k, v in c.items()}), ["no data rows"]),
    ("other-time-axis", _compare_table(lambda c: {**c, "t": c["t"] * 2}),
     ["'t'", "row 2", "one time axis"]),
]


@pytest.mark.parametrize("case, change, words", COMPARE_TRACES,
                         ids=[c[0] for c in COMPARE_TRACES])
def test_bad_compare_traces(cmp, case, change, words):
    change(cmp / "traces" / "a" / "ekf.parquet")
    assert_refused(report("cmp"), cmp.parent, ["cmp/traces/a/ekf.parquet", *words],
                   "report: compare traces")


def test_an_empty_comparison_with_only_a_header_of_traces(cmp):
    """The known case: comparison.json of [] (and a traces file of a header only)."""
    (cmp / "comparison.json").write_text("[]")
    assert_refused(report("cmp"), cmp.parent, ["cmp/comparison.json", "no table rows"],
                   "report: comparison.json")


# ------------------------------------------------------ folders no command wrote

@pytest.mark.parametrize("make, argv, words", [
    (lambda root: None, report("none"), ["none", "no such folder"]),
    (lambda root: (root / "file").write_text("x"), report("file"), ["file", "not a folder"]),
    (lambda root: (root / "empty").mkdir(), report("empty"), ["empty", "neither"]),
    (lambda root: ((root / "other").mkdir(), (root / "other" / "notes.txt").write_text("x")),
     report("other"), ["other", "neither metrics.json"]),
    (lambda root: ((root / "half").mkdir(), (root / "half" / "traces.csv").write_text("t\n0\n")),
     report("half"), ["half", "neither"]),
    (lambda root: None, report(""), ["RUN_DIR", "empty"]),
    (lambda root: (root / "dangling").symlink_to("gone"), report("dangling"),
     ["dangling"]),
], ids=["missing", "a-file", "empty-folder", "other-files", "traces-only", "empty-name",
        "dangling-link"])
def test_folders_no_command_wrote(tmp_path, make, argv, words):
    make(tmp_path)
    assert_refused(argv, tmp_path, words, "report: not a run folder")


@pytest.mark.parametrize("value", ["1", "0", "-5", "many", "2.5"])
def test_bad_max_points(run, value):
    assert_refused(report("run", "--max-points", value), run.parent, ["--max-points"],
                   "report: flags")


# ------------------------------------------------------------------ the page's path

def _never_read(monkeypatch):
    """Fail the test if a folder's file is read (the page's path is checked first)."""
    import imekf.reports.html.folder_files as files

    def never(*args, **kwargs):
        raise AssertionError("a file was read before the page's path was checked")

    monkeypatch.setattr(files, "read_json", never)
    monkeypatch.setattr(files, "read_traces", never)


PAGE_PATHS = [
    ("run", lambda f: (f / "report.html").mkdir(), ["run/report.html", "folder"]),
    ("run", lambda f: (f / "report.html").symlink_to("traces.csv"),
     ["run/report.html", "input", "traces.csv"]),
    ("run", lambda f: (f / "report.html").symlink_to("metrics.json"),
     ["run/report.html", "input", "metrics.json"]),
    ("run", lambda f: os.link(f / "traces.csv", f / "report.html"),
     ["run/report.html", "input"]),
    ("run", lambda f: (f / "report.html").symlink_to("nowhere/report.html"),
     ["run/report.html", "does not exist"]),
    ("cmp", lambda f: (f / "report.html").mkdir(), ["cmp/report.html", "folder"]),
    ("cmp", lambda f: (f / "report.html").symlink_to("comparison.json"),
     ["cmp/report.html", "input", "comparison.json"]),
    ("cmp", lambda f: (f / "report.html").symlink_to("traces/a/mras.parquet"),
     ["cmp/report.html", "input", "mras.parquet"]),
    ("cmp", lambda f: os.link(f / "settings.json", f / "report.html"),
     ["cmp/report.html", "input", "settings.json"]),
]


@pytest.mark.parametrize("which, make, words", PAGE_PATHS,
                         ids=["run-folder", "run-link-to-traces", "run-link-to-metrics",
                              "run-hard-link", "run-link-to-missing-folder", "cmp-folder",
                              "cmp-link-to-comparison", "cmp-link-to-traces",
                              "cmp-hard-link"])
def test_bad_page_path(run, cmp, which, make, words, monkeypatch):
    folder = run if which == "run" else cmp
    make(folder)
    _never_read(monkeypatch)
    assert_refused(report(which), folder.parent, words, "report: report.html")


@pytest.mark.parametrize("which", ["run", "cmp"])
def test_a_folder_without_write_permission(run, cmp, which, monkeypatch):
    real_access = os.access
    folder = run if which == "run" else cmp

    def access(path, mode, **kwargs):
        if os.path.realpath(path) == str(folder) and mode & os.W_OK:
            return False
        return real_access(path, mode, **kwargs)

    monkeypatch.setattr(os, "access", access)
    _never_read(monkeypatch)
    assert_refused(report(which), folder.parent, [f"{which}/report.html", "cannot write"],
                   "report: report.html")


def test_a_read_only_page(run, monkeypatch):
    (run / "report.html").write_text("an earlier page")
    real_access = os.access

    def access(path, mode, **kwargs):
        if os.fspath(path).endswith("report.html") and mode & os.W_OK:
            return False
        return real_access(path, mode, **kwargs)

    monkeypatch.setattr(os, "access", access)
    assert_refused(report(), run.parent, ["run/report.html", "read-only"],
                   "report: report.html")


# ------------------------------------------------------- full disk, interruption

def _failing_write(monkeypatch, error: BaseException):
    """The page's write fails after half a file (as a full disk leaves it)."""
    def write_bytes(path, data):
        path.write_text("half a page")
        raise error

    monkeypatch.setattr(Path, "write_bytes", write_bytes)


@pytest.mark.parametrize("which", ["run", "cmp"])
def test_a_full_disk_leaves_the_earlier_page(run, cmp, which, monkeypatch):
    folder = run if which == "run" else cmp
    (folder / "report.html").write_text("an earlier page")
    _failing_write(monkeypatch, OSError(errno.ENOSPC, "No space left on device"))
    line = assert_refused(report(which), folder.parent,
                          [f"{which}/report.html", "No space left on device"],
                          "report: disk full")
    assert ".tmp-" not in line


@pytest.mark.parametrize("which", ["run", "cmp"])
def test_ctrl_c_while_writing_leaves_the_earlier_page(run, cmp, which, monkeypatch):
    folder = run if which == "run" else cmp
    (folder / "report.html").write_text("an earlier page")
    _failing_write(monkeypatch, KeyboardInterrupt())
    CORPUS["report: interrupted"] += 1
    before = snapshot(folder.parent)
    status, _, err = run_cli(report(which), folder.parent)
    lines = error_lines(err)
    assert status == 130, err
    assert len(lines) == 1 and "interrupted" in lines[0] and "Traceback" not in err
    assert snapshot(folder.parent) == before
