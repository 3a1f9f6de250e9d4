"""The error boundary of ``main``: OS errors become one named line (exit 2), SIGTERM
is cleaned up like Ctrl-C, and a bug keeps its traceback."""

import errno
import os
import signal

import pytest
from contract_check import run_cli

from imekf.cli import commands
from imekf.cli.main import build_parser


@pytest.fixture(autouse=True)
def parser_of_the_patched_handler():
    """The parser binds each command's handler when it is built (once a process): build
    it anew around each test, which replaces a handler."""
    build_parser.cache_clear()
    yield
    build_parser.cache_clear()


def test_an_os_error_during_the_work_is_one_named_line(monkeypatch):
    def full_disk(args):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "/data/est.csv")

    monkeypatch.setattr(commands, "_cmd_estimate", full_disk)
    status, out, err = run_cli(["estimate", "log.csv", "--motor", "m", "--out", "e.csv"])
    assert status == 2
    assert err == f"error: /data/est.csv: {os.strerror(errno.ENOSPC)}\n"


def test_sigterm_is_handled_like_an_interrupt(monkeypatch):
    def terminated(args):
        os.kill(os.getpid(), signal.SIGTERM)
        raise AssertionError("the handler should have raised")

    monkeypatch.setattr(commands, "_cmd_estimate", terminated)
    previous = signal.getsignal(signal.SIGTERM)
    status, out, err = run_cli(["estimate", "log.csv", "--motor", "m", "--out", "e.csv"])
    assert status == 143
    assert err.startswith("error: terminated (SIGTERM)") and err.count("\n") == 1
    assert signal.getsignal(signal.SIGTERM) == previous  # restored for the caller


def test_a_bug_is_not_hidden(monkeypatch):
    def bug(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(commands, "_cmd_estimate", bug)
    with pytest.raises(ZeroDivisionError):
        run_cli(["estimate", "log.csv", "--motor", "m", "--out", "e.csv"])
