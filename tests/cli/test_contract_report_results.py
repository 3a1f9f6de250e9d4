"""The contract for ``imekf report`` on a sweep folder, a tune folder and an
identification's motor file, table by table.

Every file a page is built from, broken in each way: of a sweep folder ``study.json``,
``results.parquet`` and ``summary.json``; of a tune folder ``summary.json``,
``history.csv`` and ``ekf.toml``; of an identification the motor file, ``MOTOR-fits.json``
and ``MOTOR-fits.parquet`` (unreadable, a folder, not UTF-8, not JSON or Parquet, of the
wrong shape, a missing column, text, null, NaN or infinite values, rows out of order, the
files of two studies); a bad page path; ``--max-points`` for a page without traces; a full
disk and Ctrl-C while the page is written: exit 2 (130 for Ctrl-C), one ``error:`` line
naming the file (with its folder) and the key or column and row, no file created or
changed. The folders are made here (:mod:`result_folders`).
"""

from __future__ import annotations

import errno
import json
import math
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import result_folders as rf
from contract_check import CORPUS, assert_refused, error_lines, run_cli, snapshot

from imekf.io.tables import write_table


@pytest.fixture()
def root(tmp_path) -> Path:
    """sweep/ (a study cut short), tuned/ (a tuning) and id/m.toml (an identification)."""
    rf.sweep_folder(tmp_path / "sweep")
    rf.tune_folder(tmp_path / "tuned")
    rf.identify_files(tmp_path / "id")
    return tmp_path


def test_the_folders_here_give_pages(root):
    """The corpus breaks good folders: these."""
    for target, page in (("sweep", "sweep/report.html"), ("tuned", "tuned/report.html"),
                         ("id/m.toml", "id/m.html")):
        status, out, err = run_cli(["report", target], root)
        assert status == 0 and err == "", err
        assert out == f"page: {page}\n"
        assert (root / page).stat().st_size > 1e6
    assert not [p for p in root.rglob("*") if ".tmp-" in p.name]


# ---------------------------------------------------------------- what breaks any file

def _json(document):
    return lambda path: path.write_text(json.dumps(document))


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
    ("empty", _bytes(b""), ["empty"]),
    ("a-folder", _folder, ["folder"]),
    ("dangling-link", _dangling, ["missing file"]),
    ("a-pipe", _fifo, ["not a regular file"]),
]
JSON_FILE = COMMON + [
    ("not-utf8", _bytes(b'{"name": "\xff"}'), ["UTF-8", "line 1"]),
    ("not-json", _bytes(b"{name: 1}"), ["not JSON", "line 1"]),
    ("truncated", _bytes(b'{"name": "t'), ["not JSON"]),
    ("nested-too-deeply", _bytes(b"[" * 100_000 + b"]" * 100_000), ["nested"]),
    ("a-list", _json([1, 2]), ["expected an object"]),
]


def _edit(document_of, change):
    """The document ``document_of()`` changed by ``change(document)`` (in place), as JSON."""
    def write(path: Path):
        document = json.loads(json.dumps(document_of()))
        change(document)
        path.write_text(json.dumps(document))
    return write


def _set(key: str, value):
    def change(document):
        *path, last = key.split(".")
        node = document
        for part in path:
            node = node[int(part)] if isinstance(node, list) else node[part]
        if isinstance(node, list):
            last = int(last)
        if value is _DROP:
            node.pop(last)
        else:
            node[last] = value
    return change


_DROP = object()


def report(target: str, *extra: str) -> list[str]:
    return ["report", target, *extra]


# ------------------------------------------------------------------------ sweep folders

STUDY = [
    *JSON_FILE,
    ("no-name", _set("name", _DROP), ["'name'"]),
    ("runs-text", _set("runs", "12"), ["'runs'", "text"]),
    ("runs-zero", _set("runs", 0), ["'runs'", "at least 1"]),
    ("runs-true", _set("runs", True), ["'runs'", "true/false"]),
    ("runs-not-the-grid", _set("runs", 13), ["'runs' is 13", "make 12"]),
    ("grid-a-list", _set("grid", [1.0]), ["'grid'", "a list"]),
    ("axis-empty", _set("grid.a", []), ["'grid.a'", "empty"]),
    ("axis-value-an-object", _set("grid.b", [10.0, {"v": 20}]), ["'grid.b' item 2"]),
    ("no-monte-carlo", _set("monte_carlo", _DROP), ["'monte_carlo'"]),
    ("count-text", _set("monte_carlo.count", "1"), ["'monte_carlo.count'"]),
    ("metrics-empty", _set("metrics", []), ["'metrics'", "empty"]),
    ("metric-twice", _set("metrics", ["x", "x"]), ["'metrics' item 2", "twice"]),
    ("metric-a-number", _set("metrics", ["x", 3]), ["'metrics' item 2", "text"]),
    ("main-axis-unknown", _set("main_axes", ["a", "z"]), ["'main_axes' item 2", "'z'"]),
    ("units-a-number", _set("units.a", 5), ["'units.a'"]),
    ("tolerance-text", _set("failure_tolerance_rpm", "72"), ["'failure_tolerance_rpm'"]),
]


@pytest.mark.parametrize("case, change, words", STUDY, ids=[c[0] for c in STUDY])
def test_bad_study_json(root, case, change, words):
    path = root / "sweep" / "study.json"
    (change if case in dict((c[0], 0) for c in JSON_FILE) else _edit(rf.sweep_study, change))(
        path)
    assert_refused(report("sweep"), root, ["sweep/study.json", *words], "report: study.json")


def _results(change):
    """results.parquet of the good rows changed by ``change(rows)`` (a list of dicts) or
    as the table ``change`` returns."""
    def write(path: Path):
        rows = rf.sweep_rows()
        made = change(rows)
        table = made if isinstance(made, pa.Table) else rf.results_table(rows)
        path.unlink()
        pq.write_table(table, path)
    return write


def _row(k: int, **values):
    def change(rows):
        rows[k - 1].update(values)
    return change


def _without(column: str):
    return lambda rows: rf.results_table(rows).drop_columns([column])


def _replaced(column: str, array):
    def change(rows):
        table = rf.results_table(rows)
        return table.set_column(table.column_names.index(column), column, array)
    return change


RESULTS = [
    *COMMON,
    ("not-parquet", _bytes(b"run,status\n0,ok\n"), ["not a Parquet table"]),
    ("no-metric-column", _without("flux_angle_error_deg"), ["no column", "'flux_angle_error_deg'"]),
    ("no-axis-column", _without("b"), ["no column", "'b'"]),
    ("no-status", _without("status"), ["no column", "'status'"]),
    ("metric-as-text", _replaced("speed_error_rms_rpm_steady", pa.array(["1"] * 10)),
     ["'speed_error_rms_rpm_steady'", "holds text"]),
    ("run-as-numbers", _replaced("run", pa.array(np.arange(10.0))), ["'run'", "numbers"]),
    ("run-null", _replaced("run", pa.array([0, 1, None] + list(range(3, 10)), pa.int64())),
     ["'run'", "row 3", "null"]),
    ("axis-null", _replaced("a", pa.array([1.0] * 6 + [None] * 4, pa.float64())),
     ["'a'", "row 7", "null"]),
    ("axis-nan", _replaced("a", pa.array([1.0] * 4 + [math.nan] * 6)), ["'a'", "row 5"]),
    ("status-unknown", _row(4, status="running"), ["'status'", "row 4", "'running'"]),
    ("run-twice", _row(5, run=2), ["'run'", "row 5", "run 2 again (row 3)"]),
    ("run-beyond-the-study", _row(6, run=99), ["'run'", "row 6", "run 99", "0 to 11"]),
    ("run-negative", _row(1, run=-1), ["'run'", "row 1", "run -1"]),
    ("metric-inf", _row(6, flux_angle_error_deg=math.inf), ["'flux_angle_error_deg'", "row 6",
                                                            "+inf"]),
    ("no-rows", lambda rows: rf.results_table([]), ["no rows"]),
    ("of-another-study", lambda rows: rf.results_table(rows, digest="ffff"),
     ["'ffff'", "two studies"]),
]


@pytest.mark.parametrize("case, change, words", RESULTS, ids=[c[0] for c in RESULTS])
def test_bad_results_parquet(root, case, change, words):
    path = root / "sweep" / "results.parquet"
    (change if case in dict((c[0], 0) for c in COMMON) or case == "not-parquet"
     else _results(change))(path)
    assert_refused(report("sweep"), root, ["sweep/results.parquet", *words],
                   "report: results.parquet")


def test_a_sweep_folder_without_results(root):
    (root / "sweep" / "results.parquet").unlink()
    assert_refused(report("sweep"), root, ["sweep/results.parquet", "file not found",
                                           "--resume"], "report: results.parquet")


def _summary():
    return rf.sweep_summary(rf.results_table(rf.sweep_rows()))


SUMMARY = [
    *JSON_FILE,
    ("of-another-study", _set("hash", "ffff"), ["'hash' 'ffff'", "two studies"]),
    ("runs-total-not-the-study", _set("runs_total", 11), ["'runs_total' is 11", "12"]),
    ("status-unknown", _set("status_counts.lost", 1), ["'status_counts.lost'"]),
    ("status-count-text", _set("status_counts.ok", "7"), ["'status_counts.ok'"]),
    ("no-session", _set("session", _DROP), ["'session'"]),
    ("where-a-number", _set("session.where", 2), ["'session.where'"]),
    ("wall-time-text", _set("session.wall_s", "1.5 s"), ["'session.wall_s'"]),
    ("median-text", _set("metrics.flux_angle_error_deg.median", "3"),
     ["'metrics.flux_angle_error_deg.median'"]),
    ("no-median", _set("metrics.flux_angle_error_deg.median", _DROP),
     ["'metrics.flux_angle_error_deg.median'", "runs"]),
]


@pytest.mark.parametrize("case, change, words", SUMMARY, ids=[c[0] for c in SUMMARY])
def test_bad_sweep_summary_json(root, case, change, words):
    path = root / "sweep" / "summary.json"
    (change if case in dict((c[0], 0) for c in JSON_FILE) else _edit(_summary, change))(path)
    assert_refused(report("sweep"), root, ["sweep/summary.json", *words],
                   "report: sweep summary.json")


def test_a_study_file_that_is_not_utf8(root):
    (root / "sweep" / "study.toml").write_bytes(b'[study]\nname = "\xff"\n')
    assert_refused(report("sweep"), root, ["sweep/study.toml", "UTF-8", "line 2"],
                   "report: study.toml")


# ------------------------------------------------------------------------- tune folders

TUNE_SUMMARY = [
    *JSON_FILE,
    ("no-objective", _set("objective", _DROP), ["'objective'"]),
    ("objective-default-text", _set("objective_default", "6.2"), ["'objective_default'"]),
    ("budget-fraction", _set("budget", 24.5), ["'budget'"]),
    ("stopped-early-text", _set("stopped_early", "no"), ["'stopped_early'", "true/false"]),
    ("nis-scale-zero", _set("nis_scale", 0.0), ["'nis_scale'", "positive"]),
    ("neither-log-nor-scenarios", _set("log", _DROP), ["neither 'log' nor 'scenarios'"]),
    ("tuned-empty", _set("tuned", {}), ["'tuned'", "empty"]),
    ("tuned-value-text", _set("tuned.q_flux.value", "2e-7"), ["'tuned.q_flux.value'"]),
    ("tuned-without-unit", _set("tuned.q_flux.unit", _DROP), ["'tuned.q_flux.unit'"]),
    ("base-text", _set("tuned.q_speed.base", "2500"), ["'tuned.q_speed.base'"]),
    ("validation-an-object", _set("validation", {}), ["'validation'"]),
    ("validation-row-a-number", _set("validation.1", 5), ["validation item 2", "a number"]),
    ("validation-row-without-setting", _set("validation.2.setting", _DROP),
     ["validation item 3", "'setting'"]),
    ("validation-score-text", _set("validation.3.mean_nis", "2"),
     ["validation item 4", "'mean_nis'"]),
    ("validation-score-infinite", _set("validation.0.speed_rms_rpm", math.inf),
     ["validation item 1", "'speed_rms_rpm'", "finite"]),
    ("scenarios-a-name", lambda d: (d.pop("log"), d.update(scenarios="load-step")),
     ["'scenarios'", "a list"]),
]


@pytest.mark.parametrize("case, change, words", TUNE_SUMMARY, ids=[c[0] for c in TUNE_SUMMARY])
def test_bad_tune_summary_json(root, case, change, words):
    path = root / "tuned" / "summary.json"
    (change if case in dict((c[0], 0) for c in JSON_FILE) else _edit(rf.tune_summary, change))(
        path)
    assert_refused(report("tuned"), root, ["tuned/summary.json", *words],
                   "report: tune summary.json")


def _history(change):
    def write(path: Path):
        columns = {k: np.asarray(v, dtype=float) for k, v in rf.HISTORY.items()}
        change(columns)
        path.unlink()
        write_table(path, columns)
    return write


def _history_cell(row: int, column: str, token: str):
    def change(path: Path):
        lines = path.read_text().splitlines(keepends=True)
        k = lines[0].rstrip("\n").split(",").index(column)
        cells = lines[row].rstrip("\n").split(",")
        cells[k] = token
        lines[row] = ",".join(cells) + "\n"
        path.write_text("".join(lines))
    return change


HISTORY = [
    *COMMON,
    ("no-best", _history(lambda c: c.pop("best")), ["no column 'best'"]),
    ("text", _history_cell(2, "best", "fast"), ["'best'", "row 2", "'fast'"]),
    ("nan", _history_cell(1, "median", "nan"), ["'median'", "row 1", "finite"]),
    ("generation-skipped", _history_cell(2, "generation", "3"),
     ["'generation'", "row 2", "expected 2"]),
    ("evaluations-not-counting-up", _history_cell(3, "evaluations", "16"),
     ["'evaluations'", "row 3"]),
]


@pytest.mark.parametrize("case, change, words", HISTORY, ids=[c[0] for c in HISTORY])
def test_bad_history_csv(root, case, change, words):
    change(root / "tuned" / "history.csv")
    assert_refused(report("tuned"), root, ["tuned/history.csv", *words],
                   "report: history.csv")


EKF = [
    *COMMON,
    ("not-utf8", _bytes(b"[ekf]\nmeasurement_noise = 1 # \xff\n"), ["UTF-8", "line 2"]),
    ("not-toml", _bytes(b"[ekf\n"), ["not valid TOML", "line 1"]),
    ("unknown-key", _bytes(b"[ekf]\nmeasurment_noise = 0.1\n"), ["measurment_noise"]),
    ("a-value-text", _bytes(b'[ekf]\nmeasurement_noise = "small"\n'), ["measurement_noise"]),
    ("no-ekf-table", _bytes(b"[filter]\n"), ["filter"]),
]


@pytest.mark.parametrize("case, change, words", EKF, ids=[c[0] for c in EKF])
def test_bad_ekf_toml(root, case, change, words):
    change(root / "tuned" / "ekf.toml")
    assert_refused(report("tuned"), root, ["tuned/ekf.toml", *words], "report: ekf.toml")


@pytest.mark.parametrize("name", ["summary.json", "history.csv"])
def test_a_tune_folder_without_a_file_of_the_page(root, name):
    (root / "tuned" / name).unlink()
    assert_refused(report("tuned"), root, [f"tuned/{name}", "not found"],
                   "report: tune folder")


# ----------------------------------------------------------------------- identification

FITS = [
    *JSON_FILE,
    ("no-tests", _set("tests", []), ["'tests'", "empty"]),
    ("test-a-number", _set("tests.1", 3), ["tests item 2", "a number"]),
    ("kind-unknown", _set("tests.0.kind", "hot"), ["tests item 1: 'kind' 'hot'"]),
    ("kind-twice", _set("tests.1.kind", "dc"), ["tests item 2", "second dc test"]),
    ("residual-negative", _set("tests.0.residual_rms_a", -0.1),
     ["tests item 1: 'residual_rms_a' is -0.1", "at least 0"]),
    ("parameter-value-text", _set("tests.0.parameters.stator_resistance.value", "3.7"),
     ["tests item 1: 'parameters.stator_resistance.value'", "text"]),
    ("half-width-negative", _set("identified.rotor_resistance.half_width", -1),
     ["'identified.rotor_resistance.half_width'", "at least 0"]),
    ("no-well-determined", _set("identified.stator_resistance.well_determined", _DROP),
     ["'identified.stator_resistance.well_determined'"]),
    ("origin-not-a-test", _set("identified.stator_resistance.origin", "no-load"),
     ["'identified.stator_resistance.origin'", "'no-load'"]),
    ("confidence-percent", _set("confidence", 95), ["'confidence'", "between 0 and 1"]),
    ("poorly-determined-unknown", _set("poorly_determined", ["inertia"]),
     ["'poorly_determined' item 1", "'inertia'"]),
    ("notes-text", _set("notes", "none"), ["'notes'", "a list"]),
]


@pytest.mark.parametrize("case, change, words", FITS, ids=[c[0] for c in FITS])
def test_bad_fits_json(root, case, change, words):
    path = root / "id" / "m-fits.json"
    (change if case in dict((c[0], 0) for c in JSON_FILE) else _edit(rf.fits_document,
                                                                      change))(path)
    assert_refused(report("id/m.toml"), root, ["id/m-fits.json", *words],
                   "report: fits json")


def _fit_table(change):
    def write(path: Path):
        columns = rf.fit_columns()
        made = change(columns)
        path.unlink()
        if isinstance(made, pa.Table):
            pq.write_table(made, path)
        else:
            write_table(path, columns)
    return write


def _set_row(column: str, row: int, value):
    def change(columns):
        columns[column] = columns[column].copy()
        columns[column][row - 1] = value
    return change


FIT_TRACES = [
    *COMMON,
    ("not-parquet", _bytes(b"test,t\n"), ["not a Parquet table"]),
    ("no-model", _fit_table(lambda c: c.pop("model_a")), ["no column 'model_a'"]),
    ("t-null", _fit_table(lambda c: pa.table({**c, "t": pa.array([None] + list(c["t"][1:]),
                                                                  pa.float64())})),
     ["'t'", "row 1", "null"]),
    ("model-nan", _fit_table(_set_row("model_a", 12, math.nan)), ["'model_a'", "row 12"]),
    ("measured-text", _fit_table(lambda c: c.update(measured_a=c["measured_a"].astype(str))),
     ["'measured_a'", "row 1"]),
    ("time-backwards", _fit_table(_set_row("t", 30, 0.0)), ["'t'", "row 30", "increases"]),
    ("test-unknown", _fit_table(_set_row("test", 401, "hot")), ["'test'", "row 401", "'hot'"]),
    ("test-rows-split", _fit_table(_set_row("test", 500, "dc")), ["'test'", "row 500",
                                                                  "one block"]),
    ("test-a-number", _fit_table(lambda c: c.update(test=np.zeros(3400))), ["'test'"]),
]


@pytest.mark.parametrize("case, change, words", FIT_TRACES, ids=[c[0] for c in FIT_TRACES])
def test_bad_fits_parquet(root, case, change, words):
    change(root / "id" / "m-fits.parquet")
    assert_refused(report("id/m.toml"), root, ["id/m-fits.parquet", *words],
                   "report: fits parquet")


@pytest.mark.parametrize("case, change, words", [
    ("not-utf8", _bytes(b'[motor]\nname = "\xff"\n'), ["UTF-8", "line 2"]),
    ("no-inertia", lambda p: p.write_text(p.read_text().replace("inertia = 0.015\n", "")),
     ["inertia"]),
    ("a-value-text", lambda p: p.write_text(p.read_text().replace("pole_pairs = 2",
                                                                  'pole_pairs = "2"')),
     ["pole_pairs"]),
], ids=["not-utf8", "no-inertia", "a-value-text"])
def test_bad_motor_file_of_an_identification(root, case, change, words):
    change(root / "id" / "m.toml")
    assert_refused(report("id/m.toml"), root, ["id/m.toml", *words], "report: motor file")


def test_a_motor_file_without_its_fits(root):
    (root / "id" / "m-fits.json").unlink()
    assert_refused(report("id/m.toml"), root, ["id/m.toml", "no m-fits.json",
                                               "imekf identify"], "report: motor file")


def test_a_file_that_is_not_a_motor_file(root):
    assert_refused(report("tuned/history.csv"), root, ["tuned/history.csv", "not a folder"],
                   "report: not a run folder")


# ------------------------------------------------------------- page paths, flags, writes

PAGE_PATHS = [
    ("sweep", "sweep/report.html", lambda p: p.mkdir(), ["sweep/report.html", "folder"]),
    ("sweep", "sweep/report.html", lambda p: p.symlink_to("results.parquet"),
     ["sweep/report.html", "input", "results.parquet"]),
    ("tuned", "tuned/report.html", lambda p: p.symlink_to("ekf.toml"),
     ["tuned/report.html", "input", "ekf.toml"]),
    ("tuned", "tuned/report.html", lambda p: os.link(p.parent / "history.csv", p),
     ["tuned/report.html", "input"]),
    ("id/m.toml", "id/m.html", lambda p: p.mkdir(), ["id/m.html", "folder"]),
    ("id/m.toml", "id/m.html", lambda p: p.symlink_to("m-fits.json"),
     ["id/m.html", "input", "m-fits.json"]),
]


@pytest.mark.parametrize("target, page, make, words", PAGE_PATHS,
                         ids=["sweep-folder", "sweep-link-to-results", "tune-link-to-ekf",
                              "tune-hard-link", "identify-folder", "identify-link-to-fits"])
def test_bad_page_path(root, target, page, make, words, monkeypatch):
    make(root / page)
    import imekf.reports.html.folder_files as files

    def never(*args, **kwargs):
        raise AssertionError("a file was read before the page's path was checked")

    for name in ("read_json", "read_parquet", "read_text"):
        monkeypatch.setattr(files, name, never)
    assert_refused(report(target), root, words, "report: report.html")


@pytest.mark.parametrize("target, kind", [("sweep", "sweep"), ("tuned", "tune")])
def test_max_points_for_a_page_without_traces(root, target, kind):
    assert_refused(report(target, "--max-points", "500"), root,
                   ["--max-points 500", f"{kind} folder", "no traces"], "report: flags")


def _failing_write(monkeypatch, error: BaseException):
    """The page's write fails after half a file (as a full disk leaves it)."""
    def write_bytes(path, data):
        path.write_text("half a page")
        raise error

    monkeypatch.setattr(Path, "write_bytes", write_bytes)


TARGETS = [("sweep", "sweep/report.html"), ("tuned", "tuned/report.html"),
           ("id/m.toml", "id/m.html")]


@pytest.mark.parametrize("target, page", TARGETS, ids=["sweep", "tune", "identify"])
def test_a_full_disk_leaves_the_earlier_page(root, target, page, monkeypatch):
    (root / page).write_text("an earlier page")
    _failing_write(monkeypatch, OSError(errno.ENOSPC, "No space left on device"))
    line = assert_refused(report(target), root, [page, "No space left on device"],
                          "report: disk full")
    assert ".tmp-" not in line


@pytest.mark.parametrize("target, page", TARGETS, ids=["sweep", "tune", "identify"])
def test_ctrl_c_while_writing_leaves_the_earlier_page(root, target, page, monkeypatch):
    (root / page).write_text("an earlier page")
    _failing_write(monkeypatch, KeyboardInterrupt())
    CORPUS["report: interrupted"] += 1
    before = snapshot(root)
    status, _, err = run_cli(report(target), root)
    lines = error_lines(err)
    assert status == 130, err
    assert len(lines) == 1 and "interrupted" in lines[0] and "Traceback" not in err
    assert snapshot(root) == before
