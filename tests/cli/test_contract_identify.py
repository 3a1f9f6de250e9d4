"""The contract for ``imekf identify LOG... --out MOTOR.toml``, table by table.

Bad logs of every kind (missing columns, NaN, text, too short, constant, one level,
wrong kinds with ``--test``), mismatched ``--test`` counts, bad flags, bad ``--rated``
motors, bad output paths (the motor file and the plots beside it), a full disk and
Ctrl-C while the files are written: exit 2 (130 for Ctrl-C), one ``error:`` line
naming the file and the key, column or row, no file created or changed. Logs are
the project's own identification runs, cut short (0.4 to 1 s), written once; nearly
every case is refused before a fit.
"""

from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from contract_check import (
    CORPUS,
    MOTOR_TOML,
    assert_refused,
    error_lines,
    fail_at_write,
    run_cli,
    snapshot,
)

from imekf.identify import runs
from imekf.io.tables import read_table, write_table
from imekf.motor.motor_file import load_motor

LONG = "a" * 256  # one byte beyond the usual 255-byte name limit
OPTIONS = ["--pole-pairs", "2", "--inertia", "0.015", "--no-progress"]
"""What the logs do not give (standstill tests), so that each case fails for its own reason."""
LOGS = ("dc", "sa", "nl")


@pytest.fixture(scope="session")
def source_logs(tmp_path_factory) -> dict[str, Path]:
    """Short identification runs of motulator-2.2kw (tau_r 0.11 s), as CSV files: a DC
    test (two levels of 0.4 s), a single-axis test (0.5 s), no-load runs without and
    with speed_rpm (1 s)."""
    folder = tmp_path_factory.mktemp("identify-logs")
    motor = load_motor("motulator-2.2kw")
    made = {
        "dc": runs.dc_test_log(motor, hold=0.4),
        "sa": runs.standstill_test_log(motor, duration=0.5, dwells=(0.002, 0.13)),
        "nl": runs.no_load_log(motor, duration=1.0),
        "nls": runs.no_load_log(motor, duration=1.0, with_speed=True),
    }
    return {name: runs.write_log(log, folder / f"{name}.csv") for name, log in made.items()}


@pytest.fixture()
def folder(tmp_path, source_logs) -> Path:
    """dc.csv, sa.csv, nl.csv, nls.csv, a motor file m.toml, a folder sub, a file old.txt."""
    for name, path in source_logs.items():
        shutil.copyfile(path, tmp_path / f"{name}.csv")
    (tmp_path / "m.toml").write_text(MOTOR_TOML)
    (tmp_path / "sub").mkdir()
    (tmp_path / "old.txt").write_text("kept\n")
    return tmp_path


def identify(*logs: str, out: str = "out.toml", options=OPTIONS) -> list[str]:
    return ["identify", *logs, "--out", out, *options]


# --------------------------------------------------------------------------- bad logs

def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines(keepends=True)


def _set_cell(path: Path, row: int, column: str, token: str) -> None:
    """Data row ``row`` (from 1) of ``column`` replaced by ``token``."""
    lines = _lines(path)
    k = lines[0].rstrip("\n").split(",").index(column)
    cells = lines[row].rstrip("\n").split(",")
    cells[k] = token
    lines[row] = ",".join(cells) + "\n"
    path.write_text("".join(lines))


def _drop_column(path: Path, column: str) -> None:
    lines = _lines(path)
    k = lines[0].rstrip("\n").split(",").index(column)
    path.write_text("".join(
        ",".join(c for j, c in enumerate(line.rstrip("\n").split(",")) if j != k) + "\n"
        for line in lines))


def _keep_rows(path: Path, rows: int) -> None:
    path.write_text("".join(_lines(path)[:rows + 1]))


def _columns(path: Path, change) -> None:
    columns = read_table(path)
    write_table(path, change(columns))


def _constant(columns):
    """Every row as the last one (time kept)."""
    return {k: v if k == "t" else np.full_like(v, v[-1]) for k, v in columns.items()}


def _no_current(columns):
    return {**columns, "i_alpha": np.zeros_like(columns["i_alpha"]),
            "i_beta": np.zeros_like(columns["i_beta"])}


def _phase_b_open(columns):
    return {**columns, "i_beta": columns["i_alpha"] / np.sqrt(3.0)}


def _to_bytes(data: bytes):
    return lambda path: path.write_bytes(data)


def _as_folder(path: Path) -> None:
    path.unlink()
    path.mkdir()


BAD_LOGS = [
    # (id, change of the file, words besides the file's name)
    ("no-i_beta", lambda p: _drop_column(p, "i_beta"), ["i_beta"]),
    ("no-t", lambda p: _drop_column(p, "t"), ["'t'"]),
    ("no-u_alpha", lambda p: _drop_column(p, "u_alpha"), ["u_alpha"]),
    ("nan-i_alpha", lambda p: _set_cell(p, 5, "i_alpha", "nan"), ["'i_alpha'", "row 5"]),
    ("empty-field", lambda p: _set_cell(p, 9, "u_beta", ""), ["'u_beta'", "row 9"]),
    ("text-u_alpha", lambda p: _set_cell(p, 7, "u_alpha", "abc"), ["'u_alpha'", "row 7"]),
    ("inf-i_beta", lambda p: _set_cell(p, 3, "i_beta", "inf"), ["'i_beta'", "row 3"]),
    ("current-beyond-any-drive", lambda p: _set_cell(p, 11, "i_alpha", "2e6"),
     ["'i_alpha'", "row 11", "beyond"]),
    ("time-backwards", lambda p: _set_cell(p, 20, "t", "0"), ["'t'", "row 20"]),
    ("header-only", lambda p: _keep_rows(p, 0), ["no data rows"]),
    ("too-short", lambda p: _keep_rows(p, 30), ["30 rows", "too short"]),
    ("empty-file", _to_bytes(b""), ["empty"]),
    ("not-utf8", _to_bytes(b"t,u_alpha\xff\n1,2\n"), []),
    ("a-folder", _as_folder, ["directory"]),
    ("constant", lambda p: _columns(p, _constant), ["the same in every row"]),
    ("no-current", lambda p: _columns(p, _no_current), ["no excitation"]),
    ("phase-b-open", lambda p: _columns(p, _phase_b_open), ["phase b"]),
]


@pytest.mark.parametrize("log", LOGS)
@pytest.mark.parametrize("case, change, words", BAD_LOGS, ids=[c[0] for c in BAD_LOGS])
def test_a_bad_log_is_named(folder, log, case, change, words):
    """Each kind of log broken in each way, given with the two good others."""
    change(folder / f"{log}.csv")
    assert_refused(identify(*(f"{name}.csv" for name in LOGS)), folder,
                   [f"{log}.csv", *words], f"identify: bad {log} log")


def test_a_missing_log_is_named(folder):
    assert_refused(identify("dc.csv", "none.csv"), folder, ["none.csv", "not found"],
                   "identify: bad log")


def test_a_parquet_log_that_is_not_parquet_is_named(folder):
    (folder / "dc.parquet").write_text((folder / "dc.csv").read_text())
    assert_refused(identify("dc.parquet", "sa.csv"), folder, ["dc.parquet", "Parquet"],
                   "identify: bad log")


# ------------------------------------------------- kinds: guessed wrong, given wrong

def _one_level(columns):
    """The DC test's second level only (a DC test of one level)."""
    half = len(columns["t"]) // 2
    return {k: v[half:] - (v[half] if k == "t" else 0.0) for k, v in columns.items()}


def _short_levels(columns):
    """The last 0.1 s of each level (two levels held too briefly)."""
    n = len(columns["t"])
    rows = np.r_[n // 2 - 1000:n // 2, n - 1000:n]
    out = {k: v[rows] for k, v in columns.items()}
    out["t"] = np.arange(rows.size) * 1e-4
    return out


GUESSED = [
    ("one-level-dc", _one_level, ["dc.csv", "two current levels", "one"]),
    ("levels-held-too-briefly", _short_levels, ["dc.csv", "0.2 s", "0.1 s"]),
    ("constant-dc", _constant, ["dc.csv", "the same in every row"]),
]


@pytest.mark.parametrize("case, change, words", GUESSED, ids=[c[0] for c in GUESSED])
def test_a_failed_dc_test_is_blamed_not_the_single_axis_test(folder, case, change, words):
    """Kinds found from the content: the DC log that is wrong is named, with why."""
    _columns(folder / "dc.csv", change)
    line = assert_refused(identify("dc.csv", "sa.csv", "nl.csv"), folder, words,
                          "identify: kinds")
    assert "sa.csv" not in line


WRONG_KINDS = [
    # (log, --test kind, words)
    ("dc", "no-load", ["dc.csv", "turns"]),
    ("dc", "running", ["dc.csv", "turns"]),
    ("sa", "dc", ["sa.csv", "two or more current levels"]),
    ("sa", "no-load", ["sa.csv", "turns"]),
    ("sa", "running", ["sa.csv", "turns"]),
    ("nl", "dc", ["nl.csv", "rotating"]),
    ("nl", "single-axis", ["nl.csv", "rotating"]),
    ("nl", "running", ["nl.csv", "speed_rpm"]),
    ("nls", "dc", ["nls.csv", "rotating"]),
    ("nls", "single-axis", ["nls.csv", "rotating"]),
]


@pytest.mark.parametrize("log, kind, words", WRONG_KINDS,
                         ids=[f"{log}-as-{kind}" for log, kind, _ in WRONG_KINDS])
def test_a_log_given_the_wrong_kind(folder, log, kind, words):
    assert_refused(identify(f"{log}.csv", "--test", kind), folder, words,
                   "identify: kinds")


def test_two_logs_given_one_kind(folder):
    assert_refused(identify("dc.csv", "sa.csv", "--test", "single-axis", "--test",
                            "single-axis"), folder, ["sa.csv", "dc.csv", "single-axis"],
                   "identify: kinds")


def test_two_logs_found_of_one_kind_are_both_named(folder):
    shutil.copyfile(folder / "sa.csv", folder / "sa2.csv")
    assert_refused(identify("sa.csv", "sa2.csv"), folder, ["sa.csv", "sa2.csv", "--test"],
                   "identify: kinds")


@pytest.mark.parametrize("second", ["dc.csv", "./dc.csv", "sub/../dc.csv", "hard.csv",
                                    "link.csv"])
def test_one_log_given_twice(folder, second):
    os.link(folder / "dc.csv", folder / "hard.csv")
    (folder / "link.csv").symlink_to("dc.csv")
    assert_refused(identify("dc.csv", second), folder, [second, "twice"], "identify: kinds")


@pytest.mark.parametrize("tests", [["dc"], ["dc", "single-axis"],
                                   ["dc", "single-axis", "no-load", "running"]],
                         ids=["once", "twice", "four-times"])
def test_test_given_as_often_as_the_logs(folder, tests):
    flags = [item for kind in tests for item in ("--test", kind)]
    times = "once" if len(tests) == 1 else f"{len(tests)} times"
    assert_refused(identify("dc.csv", "sa.csv", "nl.csv", *flags), folder,
                   ["--test", times, "3 logs"], "identify: --test")


# --------------------------------------------------------------------------- flags

FLAGS = [
    (["--friction", "-0.01"], ["--friction", "'-0.01'"]),
    (["--friction", "nan"], ["--friction", "'nan'"]),
    (["--friction", "inf"], ["--friction", "'inf'"]),
    (["--friction=-inf"], ["--friction", "'-inf'"]),
    (["--friction", "-inf"], ["--friction"]),          # argparse: an option, not a value
    (["--friction", "lots"], ["--friction", "'lots'"]),
    (["--inertia", "0"], ["--inertia", "'0'"]),
    (["--inertia", "-0.015"], ["--inertia", "'-0.015'"]),
    (["--inertia", "nan"], ["--inertia", "'nan'"]),
    (["--inertia", "inf"], ["--inertia", "'inf'"]),
    (["--inertia", "1e400"], ["--inertia", "'1e400'"]),
    (["--inertia", "heavy"], ["--inertia", "'heavy'"]),
    (["--pole-pairs", "0"], ["--pole-pairs", "'0'"]),
    (["--pole-pairs", "-2"], ["--pole-pairs", "'-2'"]),
    (["--pole-pairs", "1.5"], ["--pole-pairs", "'1.5'"]),
    (["--pole-pairs", "1001"], ["--pole-pairs", "'1001'"]),
    (["--pole-pairs", "two"], ["--pole-pairs", "'two'"]),
    (["--split", "even"], ["--split", "'even'"]),
    (["--voltage-timing", "before"], ["--voltage-timing", "'before'"]),
    (["--test", "standstill"], ["--test", "'standstill'"]),
    (["--name", ""], ["--name"]),
    (["--name", "   "], ["--name"]),
    (["--name", "a\nb"], ["--name"]),
    (["--plots"], ["--plots"]),
]


@pytest.mark.parametrize("flags, words", FLAGS, ids=[" ".join(f) for f, _ in FLAGS])
def test_bad_flags(folder, flags, words):
    assert_refused(identify("dc.csv", "sa.csv", "nl.csv", *flags), folder, words,
                   "identify: flags")


@pytest.mark.parametrize("argv, words", [
    (["identify", "dc.csv"], ["--out"]),
    (["identify", "--out", "out.toml"], ["LOG"]),
], ids=["no-out", "no-log"])
def test_missing_arguments(folder, argv, words):
    assert_refused(argv, folder, words, "identify: flags")


# ---------------------------------------------------------------- --rated motors

RATED = [
    ("none.toml", None, ["none.toml", "not found"]),
    ("motulator-2.2kv", None, ["motulator-2.2kv"]),
    ("r.toml", MOTOR_TOML.split("[motor.rated]")[0], ["--rated r.toml", "nameplate"]),
    ("r.toml", MOTOR_TOML.replace("inertia = 0.015", "inertia = -1"),
     ["r.toml", "inertia"]),
    ("r.toml", MOTOR_TOML.replace("pole_pairs = 2", "pole_pairs = 2.5"),
     ["r.toml", "pole_pairs"]),
    ("r.toml", MOTOR_TOML.replace("current = 5.0", 'current = "five"'),
     ["r.toml", "current"]),
    ("r.toml", MOTOR_TOML.replace("[motor]", "[motor"), ["r.toml"]),
    ("r.toml", MOTOR_TOML + "[extra]\nx = 1\n", ["r.toml", "extra"]),
    ("r.toml", b"[motor]\nname = \"\xff\"\n", ["r.toml", "UTF-8"]),
    ("r.toml", "", ["r.toml"]),
]


@pytest.mark.parametrize("name, content, words", RATED,
                         ids=["missing", "typo-preset", "no-nameplate", "negative-inertia",
                              "fractional-pole-pairs", "text-current", "bad-toml",
                              "unknown-table", "not-utf8", "empty"])
def test_bad_rated_motor(folder, name, content, words):
    if isinstance(content, bytes):
        (folder / name).write_bytes(content)
    elif content is not None:
        (folder / name).write_text(content)
    assert_refused(identify("dc.csv", "sa.csv", "nl.csv", options=["--rated", name,
                                                                   "--no-progress"]),
                   folder, words, "identify: --rated")


def test_rated_motor_as_a_folder(folder):
    assert_refused(identify("dc.csv", "sa.csv", options=["--rated", "sub", "--no-progress"]),
                   folder, ["sub"], "identify: --rated")


# ------------------------------------------------------------------- output paths

@pytest.fixture()
def linked(folder) -> Path:
    (folder / "link.toml").symlink_to("dc.csv")
    (folder / "link-motor.toml").symlink_to("m.toml")
    os.link(folder / "dc.csv", folder / "hard.toml")
    return folder


OUTS = [
    ("sub", ["--out sub", "folder"]),
    (".", ["--out .", "folder"]),
    ("dc.csv", ["--out dc.csv"]),
    ("link.toml", ["--out link.toml", "input", "dc.csv"]),           # a link to a log
    ("hard.toml", ["--out hard.toml", "input"]),                     # a hard link of a log
    ("link-motor.toml", ["--out link-motor.toml", "input", "m.toml"]),  # to --rated
    ("nodir/out.toml", ["--out nodir/out.toml", "does not exist"]),
    ("old.txt/out.toml", ["old.txt", "not a folder"]),
    ("out.txt", ["--out out.txt", "'.txt'"]),
    ("out", ["--out out", "no suffix"]),
    ("", ["--out", "empty"]),
    (LONG + ".toml", ["--out", "bytes long"]),
    ("b" * 247 + ".toml", ["plot", "bytes long"]),                    # its plots' names
]


@pytest.mark.parametrize("out, words", OUTS, ids=[o[:40] or "empty" for o, _ in OUTS])
def test_bad_out(linked, out, words):
    assert_refused(identify("dc.csv", "sa.csv", "nl.csv", out=out,
                            options=["--rated", "m.toml", "--no-progress"]),
                   linked, words, "identify: --out")


@pytest.mark.parametrize("plot, make, words", [
    ("out-dc.png", lambda p: p.mkdir(), ["out-dc.png", "folder"]),
    ("out-single-axis.png", lambda p: p.symlink_to("sa.csv"), ["out-single-axis.png",
                                                              "input"]),
    ("out-no-load.png", lambda p: os.link(p.parent / "nl.csv", p), ["out-no-load.png",
                                                                    "input"]),
    ("out-running.png", lambda p: p.mkdir(), ["out-running.png", "folder"]),
], ids=["folder", "link-to-a-log", "hard-link-of-a-log", "a-kind-not-given-yet"])
def test_bad_plot_path_is_refused_before_a_log_is_read(folder, plot, make, words,
                                                         monkeypatch):
    make(folder / plot)
    import imekf.logs.reading

    def never(*args, **kwargs):
        raise AssertionError("a log was read before the outputs were checked")

    monkeypatch.setattr(imekf.logs.reading, "read_log", never)
    assert_refused(identify("dc.csv", "sa.csv", "nl.csv"), folder, words, "identify: plots")


@pytest.mark.parametrize("name, make, words", [
    ("out-fits.json", lambda p: p.mkdir(), ["out-fits.json", "folder"]),
    ("out-fits.parquet", lambda p: p.symlink_to("sa.csv"), ["out-fits.parquet", "input"]),
    ("out.html", lambda p: p.mkdir(), ["out.html", "folder"]),
    ("out.html", lambda p: os.link(p.parent / "nl.csv", p), ["out.html", "input"]),
], ids=["fits-a-folder", "fits-a-link-to-a-log", "page-a-folder", "page-a-hard-link-of-a-log"])
def test_bad_fits_or_page_path_is_refused_before_a_log_is_read(folder, name, make, words,
                                                                monkeypatch):
    make(folder / name)
    import imekf.logs.reading

    def never(*args, **kwargs):
        raise AssertionError("a log was read before the outputs were checked")

    monkeypatch.setattr(imekf.logs.reading, "read_log", never)
    assert_refused(identify("dc.csv", "sa.csv", "nl.csv"), folder, words,
                   "identify: fits, page")


def test_no_html_does_not_check_the_page(folder):
    (folder / "out.html").mkdir()
    status, out, err = run_cli(identify("sa.csv", "--test", "single-axis", "--no-html"),
                               folder)
    assert status == 0, err
    assert (folder / "out.toml").is_file() and (folder / "out-fits.json").is_file()
    assert "page:" not in out


def test_out_in_a_folder_without_write_permission(folder, monkeypatch):
    real_access = os.access

    def access(path, mode, **kwargs):
        if os.path.realpath(path) == str(folder / "sub") and mode & os.W_OK:
            return False
        return real_access(path, mode, **kwargs)

    monkeypatch.setattr(os, "access", access)
    assert_refused(identify("dc.csv", "sa.csv", out="sub/out.toml"), folder,
                   ["--out sub/out.toml", "cannot write"], "identify: --out")


def test_out_folder_refused_before_any_fit(folder, monkeypatch):
    """A folder named like the motor file fails at once, not after the fits."""
    (folder / "out.toml").mkdir()
    import imekf.identify.session as session

    monkeypatch.setattr(session, "identify", lambda *a, **k: pytest.fail("fitted"))
    assert_refused(identify("dc.csv", "sa.csv", "nl.csv"), folder, ["--out out.toml",
                                                                    "folder"],
                   "identify: --out")


def test_plots_of_given_kinds_only_are_checked(folder):
    """With --test the plots of other kinds are not written, so not checked."""
    (folder / "out-running.png").mkdir()
    status, _, err = run_cli(identify("sa.csv", "--test", "single-axis"), folder)
    assert status == 0, err
    assert (folder / "out-single-axis.png").is_file() and (folder / "out.toml").is_file()


# ---------------------------------------------------------------- not determined

@pytest.mark.parametrize("logs, options, words", [
    (["dc.csv"], OPTIONS, ["dc.csv", "do not determine"]),
    (["dc.csv", "sa.csv"], ["--pole-pairs", "2", "--no-progress"],
     ["dc.csv", "sa.csv", "--inertia"]),
    (["dc.csv", "sa.csv"], ["--inertia", "0.015", "--no-progress"],
     ["dc.csv", "sa.csv", "--pole-pairs"]),
], ids=["dc-alone", "no-inertia", "no-pole-pairs"])
def test_logs_that_do_not_give_the_motor(folder, logs, options, words):
    assert_refused(identify(*logs, options=options), folder, words, "identify: logs")


# -------------------------------------------- values of the logs, named by their log

def _scaled(prefix: str, factor: float):
    """Voltages (``u``) or currents (``i``) scaled: a log in mV, mA, or the wrong sign."""
    def change(columns):
        return {k: v * factor if k.startswith(prefix + "_") else v for k, v in columns.items()}
    return change


SCALED = [
    # (log, quantity, factor, words): fitted, each message names the log(s) the value is of
    ("dc", "u", 30.0, ["dc.csv", "sa.csv", "do not fit together"]),
    ("dc", "i", 1e-3, ["dc.csv", "sa.csv", "do not fit together"]),
    ("dc", "u", -1.0, ["dc.csv", "non-positive resistance"]),
    ("sa", "u", 1e-3, ["dc.csv", "sa.csv", "do not fit together"]),
    ("nl", "u", 1e-3, ["nl.csv", "the single-axis test sa.csv", "one motor"]),
    ("nl", "i", 1e3, ["nl.csv", "the single-axis test sa.csv", "one motor"]),
]


@pytest.mark.parametrize("log, quantity, factor, words", SCALED,
                         ids=[f"{log}-{q}-x{f:g}" for log, q, f, _ in SCALED])
def test_a_wrongly_scaled_log_is_named(folder, log, quantity, factor, words):
    _columns(folder / f"{log}.csv", _scaled(quantity, factor))
    assert_refused(identify("dc.csv", "sa.csv", "nl.csv", "--no-plots"), folder, words,
                   "identify: values")


# ------------------------------------------------------- full disk, interruption



@pytest.fixture(scope="module")
def result(source_logs):
    """The identification of the three logs, made once (the cases below test writing)."""
    from imekf.identify.session import identify as identify_logs
    from imekf.logs.reading import read_log

    logs = [read_log(source_logs[name]) for name in LOGS]
    return identify_logs(logs, pole_pairs=2, inertia=0.015)


class Failing:
    """A writer that fails at its ``n``-th call (counted over every writer patched with
    the same instance): it writes half a file to the path it was given, then raises."""

    def __init__(self, n: int, error: BaseException):
        self.n, self.error, self.calls = n, error, 0

    def wrap(self, write):
        def writer(target, *args, **kwargs):
            self.calls += 1
            if self.calls == self.n:
                path = args[0] if write.__name__ == "savefig" else target
                Path(path).write_text("half a file")  # what a full disk leaves
                raise self.error
            return write(target, *args, **kwargs)
        writer.__name__ = write.__name__
        return writer


@pytest.fixture()
def written(folder, result, monkeypatch):
    """A folder with earlier outputs (out.toml, its plots) and identify's fits made once."""
    import imekf.identify.session as session

    monkeypatch.setattr(session, "identify", lambda *a, **k: result)
    (folder / "out.toml").write_text("# an earlier motor file\n")
    (folder / "out-dc.png").write_bytes(b"an earlier plot")
    return folder


def _failing_writers(monkeypatch, n: int, error: BaseException) -> Failing:
    import matplotlib.figure

    failing = Failing(n, error)
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        failing.wrap(matplotlib.figure.Figure.savefig))
    monkeypatch.setattr(Path, "write_bytes", failing.wrap(Path.write_bytes))
    return failing


WRITES = ["out-dc.png", "out-single-axis.png", "out-no-load.png", "out-fits.json", "out.toml"]
"""The files identify writes for the three logs, in order, by matplotlib or as bytes (the
fits' table out-fits.parquet, by pyarrow, is written between the plots and out-fits.json:
:func:`test_a_full_disk_at_any_file`)."""
FLUSHED = ["out-dc.png", "out-single-axis.png", "out-no-load.png", "out-fits.parquet",
           "out-fits.json", "out.toml"]
"""Every file of the set, in the order each is complete (then the page, out.html)."""


@pytest.mark.parametrize("n", range(1, len(WRITES) + 1), ids=WRITES)
def test_a_full_disk_leaves_every_output_as_it_was(written, monkeypatch, n):
    _failing_writers(monkeypatch, n, OSError(errno.ENOSPC, "No space left on device"))
    line = assert_refused(identify("dc.csv", "sa.csv", "nl.csv"), written,
                          [WRITES[n - 1], "No space left on device"], "identify: disk full")
    assert ".tmp-" not in line


@pytest.mark.parametrize("n", range(1, len(FLUSHED) + 1), ids=FLUSHED)
def test_a_full_disk_at_any_file(written, monkeypatch, n):
    fail_at_write(monkeypatch, n, OSError(errno.ENOSPC, "No space left on device"))
    assert_refused(identify("dc.csv", "sa.csv", "nl.csv"), written,
                   [FLUSHED[n - 1], "No space left on device"], "identify: disk full")


def test_a_page_that_cannot_be_written_keeps_the_results(written, monkeypatch):
    """The page comes after the motor file and its fits: a full disk there is one error
    line that says they stand and how to build the page."""
    fail_at_write(monkeypatch, len(FLUSHED) + 1, OSError(errno.ENOSPC, "No space left"))
    status, _, err = run_cli(identify("dc.csv", "sa.csv", "nl.csv"), written)
    lines = error_lines(err)
    assert status == 2 and len(lines) == 1, err
    assert "out.html" in lines[0] and "imekf report out.toml" in lines[0], lines[0]
    assert (written / "out.toml").read_text().startswith("# Identified")
    assert not (written / "out.html").exists()


def test_a_full_disk_without_plots(written, monkeypatch):
    _failing_writers(monkeypatch, 2, OSError(errno.ENOSPC, "No space left on device"))
    assert_refused(identify("dc.csv", "sa.csv", "nl.csv", "--no-plots"), written,
                   ["out.toml", "No space left on device"], "identify: disk full")


def test_a_full_disk_through_the_real_fits(folder, monkeypatch):
    _failing_writers(monkeypatch, 3, OSError(errno.ENOSPC, "No space left on device"))
    assert_refused(identify("sa.csv", "--test", "single-axis"), folder,
                   ["out.toml", "No space left on device"], "identify: disk full")


def assert_interrupted(argv: list[str], folder: Path) -> None:
    """Exit 130, one ``error:`` line, every file as it was."""
    CORPUS["identify: interrupted"] += 1
    before = snapshot(folder)
    status, _, err = run_cli(argv, folder)
    lines = error_lines(err)
    assert status == 130, err
    assert len(lines) == 1 and lines[0].startswith("error: ") and "interrupted" in lines[0]
    assert "Traceback" not in err
    assert snapshot(folder) == before


@pytest.mark.parametrize("n", range(1, len(WRITES) + 1), ids=WRITES)
def test_ctrl_c_while_writing_leaves_every_output_as_it_was(written, monkeypatch, n):
    _failing_writers(monkeypatch, n, KeyboardInterrupt())
    assert_interrupted(identify("dc.csv", "sa.csv", "nl.csv"), written)


def test_ctrl_c_during_a_fit(folder, monkeypatch):
    import imekf.identify.session as session

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(session, "fit_single_axis", interrupted)
    assert_interrupted(identify("dc.csv", "sa.csv", "nl.csv"), folder)


# --------------------------------------------------------------------- and a good run

def test_the_good_logs_give_a_motor_and_its_plots(written):
    status, out, err = run_cli(identify("dc.csv", "sa.csv", "nl.csv"), written)
    assert status == 0, err
    assert err == ""
    for name in [*FLUSHED, "out.html"]:
        assert (written / name).stat().st_size > 100, name
    assert not [p for p in os.listdir(written) if ".tmp-" in p]
    assert "motor file: out.toml" in out and "page: out.html" in out
