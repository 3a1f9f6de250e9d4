"""A full disk or a signal while a command writes, for the commands of a drive and a log
(``motor --plot``, ``estimate``, ``simulate``, ``reproduce``, ``compare``): one ``error:``
line naming the file that could not be written, exit 2 (130 for Ctrl-C, 143 for
SIGTERM), and none of the run's files left, partial or complete; an earlier output of
the same name is kept. The newer commands have theirs in their own corpus files."""

from __future__ import annotations

import os

import pytest
from contract_check import assert_refused, error_lines, fail_at_write, run_cli, snapshot

from imekf.errors import Terminated

LOG = "t,u_alpha,u_beta,i_alpha,i_beta\n" + "".join(
    f"{k * 1e-4:.4f},{300.0 if k % 2 else -300.0},0,{0.1 * k},0\n" for k in range(60))
SCENARIO = """\
[scenario]
motor = "motulator-2.2kw"
duration = 0.05
steady_window = 0.02
speed_reference = 200.0
"""

DISK_FULL = OSError(28, "No space left on device")

COMMANDS = {
    "motor-plot": (["motor", "motulator-2.2kw", "--plot", "ts.png"], 1),
    "estimate-csv": (["estimate", "log.csv", "--motor", "motulator-2.2kw", "--out", "e.csv",
                      "--no-progress"], 1),
    "estimate-parquet": (["estimate", "log.csv", "--motor", "motulator-2.2kw", "--out",
                          "e.parquet", "--no-progress"], 1),
    "estimate-with-plot": (["estimate", "log.csv", "--motor", "motulator-2.2kw", "--out",
                            "e.csv", "--plot", "e.png", "--no-html", "--no-progress"], 1),
    "simulate": (["simulate", "s.toml", "--out", "run", "--no-progress", "--no-html"], 9),
    "reproduce": (["reproduce", "--out", "rep", "--no-progress", "--no-html"], 8),
    "compare": (["compare", "--scenarios", "s.toml", "--estimators", "ekf", "--out", "cmp",
                 "--no-progress", "--no-html"], 6),
}
"""Each command and the number of files it writes together."""


@pytest.fixture()
def folder(tmp_path):
    (tmp_path / "log.csv").write_text(LOG)
    (tmp_path / "s.toml").write_text(SCENARIO)
    return tmp_path


LONG = {"reproduce": {"disk-full": 7, "sigterm": 1}}
"""Commands whose run takes seconds: one case of a kind each, at the file named."""


def cases(kind: str):
    for name, (argv, files) in COMMANDS.items():
        chosen = [LONG[name][kind]] if kind in LONG.get(name, {}) else \
            [] if name in LONG else sorted({1, files})
        for nth in chosen:
            yield pytest.param(argv, nth, id=f"{name}-{kind}-at-file-{nth}")


@pytest.mark.parametrize("argv, nth", list(cases("disk-full")))
def test_disk_full_names_the_file_and_leaves_nothing(folder, monkeypatch, argv, nth):
    flushed = fail_at_write(monkeypatch, nth, DISK_FULL)
    line = assert_refused(argv, folder, ["No space left on device", "cannot write"],
                          "writes: disk full")
    failed = flushed[-1].split(".tmp-")[0].lstrip(".").rsplit(".", 1)[0]  # its stem
    assert failed in line, (line, flushed)


@pytest.mark.parametrize("argv, nth", list(cases("ctrl-c")))
def test_ctrl_c_while_writing_leaves_nothing(folder, monkeypatch, argv, nth):
    check_signal(folder, monkeypatch, argv, nth, KeyboardInterrupt(), 130)


@pytest.mark.parametrize("argv, nth", list(cases("sigterm")))
def test_sigterm_while_writing_leaves_nothing(folder, monkeypatch, argv, nth):
    check_signal(folder, monkeypatch, argv, nth, Terminated(), 143)


def check_signal(folder, monkeypatch, argv, nth, exc, status):
    fail_at_write(monkeypatch, nth, exc)
    before = snapshot(folder)
    code, _, err = run_cli(argv, folder)
    lines = error_lines(err)
    assert code == status and len(lines) == 1 and lines[0].startswith("error: "), err
    assert snapshot(folder) == before


def test_disk_full_keeps_an_earlier_run_whole(folder, monkeypatch):
    argv, files = COMMANDS["simulate"]
    assert run_cli(argv, folder)[0] == 0
    assert len(os.listdir(folder / "run")) == files
    (folder / "s.toml").write_text(SCENARIO.replace("200.0", "300.0"))
    fail_at_write(monkeypatch, files, DISK_FULL)
    assert_refused(argv, folder, ["No space left on device"], "writes: disk full")


# --- a folder of the run's own: replaced whole, never a mix of two runs ---------------

FOLDER_COMMANDS = {  # the folder is the point, not its figures
    "simulate": (["simulate", "s.toml", "--out", "run", "--no-progress", "--no-html",
                  "--no-figures"], "run", "metrics.json"),
    "compare": (["compare", "--scenarios", "s.toml", "--estimators", "ekf", "--out", "cmp",
                 "--no-progress", "--no-html", "--no-figures"], "cmp", "comparison.json"),
}


@pytest.mark.parametrize("name", FOLDER_COMMANDS)
def test_a_second_run_replaces_the_folder_whole(folder, name):
    argv, out, _ = FOLDER_COMMANDS[name]
    assert run_cli(argv, folder)[0] == 0
    first = sorted(os.listdir(folder / out))
    (folder / out / "stale.png").write_bytes(b"an earlier run's figure")
    (folder / out / "old-traces").mkdir()
    (folder / "unrelated.txt").write_text("")  # beside the folder: not the run's
    assert run_cli(argv, folder)[0] == 0
    assert sorted(os.listdir(folder / out)) == first
    assert not [n for n in os.listdir(folder) if ".tmp-" in n]
    assert (folder / "unrelated.txt").exists()


@pytest.mark.parametrize("name", FOLDER_COMMANDS)
def test_a_folder_the_command_did_not_write_is_refused(folder, name):
    argv, out, own = FOLDER_COMMANDS[name]
    (folder / out).mkdir()
    (folder / out / "notes.txt").write_text("mine")
    assert_refused(argv, folder, [f"--out {out}", own, "not one this command wrote"],
                   "writes: foreign folder")


def test_a_run_folder_holding_an_input_is_refused(folder):
    argv, out, own = FOLDER_COMMANDS["simulate"]
    assert run_cli(argv, folder)[0] == 0
    (folder / out / "s.toml").write_text(SCENARIO)
    argv = [("run/s.toml" if a == "s.toml" else a) for a in argv]
    assert_refused(argv, folder, ["--out run", "s.toml", "input"], "writes: foreign folder")


def test_a_killed_runs_new_folder_is_swept_by_the_next(folder):
    """SIGKILL amid a replacing run leaves its new folder (named as a temporary, with the
    process id of no running process); the next write in that place removes it."""
    stale = folder / ".run.tmp-999999999-0123abcd"
    stale.mkdir()
    (stale / "traces.csv").write_text("t\n")
    argv, out, _ = FOLDER_COMMANDS["simulate"]
    assert run_cli(argv, folder)[0] == 0
    assert not stale.exists() and (folder / out / "metrics.json").is_file()
