"""Progress (imekf.cli.progress): elapsed and remaining time that move with the run."""

from __future__ import annotations

import io

import pytest

from imekf.cli import progress as progress_module
from imekf.cli.progress import Progress


class _Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


@pytest.fixture
def clock(monkeypatch):
    fake = _Clock()
    monkeypatch.setattr(progress_module.time, "perf_counter", fake)
    return fake


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_elapsed_and_remaining_move(clock):
    p = Progress("run", stream=io.StringIO())
    clock.now += 2.0
    assert p.line(0.25) == "run:  25.0 % (2.0 s, ~6.0 s left)"
    clock.now += 2.0
    assert p.line(0.5) == "run:  50.0 % (4.0 s, ~4.0 s left)"
    clock.now += 4.0
    assert p.line(1.0) == "run: 100.0 % (8.0 s, done)"
    assert "unknown" in p.line(0.0)


def test_the_clock_starts_when_made(clock):
    clock.now += 30.0  # e.g. the compile step, before the progress object exists
    p = Progress("run", stream=io.StringIO())
    clock.now += 1.0
    assert "(1.0 s, ~1.0 s left)" in p.line(0.5)


def test_time_compiled_meanwhile_is_not_the_run_s(clock, monkeypatch):
    """A compile during the run (a loop first met mid-run) counts neither in the elapsed
    time nor in the pace."""
    compiled = [0.0]
    monkeypatch.setattr(progress_module, "compile_seconds", lambda: compiled[0])
    p = Progress("run", stream=io.StringIO())
    clock.now += 12.0
    compiled[0] = 10.0  # 10 of the 12 s were the compiler's
    assert p.line(0.5) == "run:  50.0 % (2.0 s, ~2.0 s left)"


def test_a_compile_holds_back_a_log_s_first_line(clock, monkeypatch):
    """Off a terminal no line comes before QUIET_SECONDS of work, however long a compile
    took: a run of 1 s after a 30 s compile writes none."""
    compiled = [0.0]
    monkeypatch.setattr(progress_module, "compile_seconds", lambda: compiled[0])
    log = io.StringIO()
    p = Progress("x", stream=log)
    clock.now += 30.0
    compiled[0] = 30.0
    for k in range(1, 11):
        clock.now += 0.1
        p(k / 10)
    assert log.getvalue() == ""


def test_a_log_gets_a_line_per_tenth_a_terminal_every_call(clock):
    log, tty = io.StringIO(), _Tty()
    in_log, on_tty = Progress("x", stream=log), Progress("x", stream=tty)
    for k in range(1, 41):
        clock.now += 0.5
        in_log(k / 40)
        on_tty(k / 40)
    lines = log.getvalue().splitlines()
    # nothing in the first 2 s, then a line per 10 %: 10 % came at 2.0 s
    assert len(lines) == 10 and lines[-1].endswith("done)")
    assert [line.split("(")[1].split(" s")[0] for line in lines[:3]] == ["2.0", "4.0", "6.0"]
    assert tty.getvalue().count("\r") == 40 and tty.getvalue().endswith("done)\n")


def test_a_run_shorter_than_the_quiet_time_writes_no_line_to_a_log(clock):
    log = io.StringIO()
    p = Progress("x", stream=log)
    for k in range(0, 11):
        clock.now += 0.15
        p(k / 10)
    assert log.getvalue() == ""


def test_a_late_decile_is_written_once_the_quiet_time_has_passed(clock):
    """A run whose first 40 % took 3 s: its first line is the 40 % one, then one per 10 %."""
    log = io.StringIO()
    p = Progress("x", stream=log)
    clock.now += 3.0
    p(0.4)
    clock.now += 0.5
    p(0.45)
    p(0.5)
    assert [line.split("%")[0].split()[-1] for line in log.getvalue().splitlines()] == [
        "40.0", "50.0"]
