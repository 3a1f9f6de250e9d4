"""The suite's compile ahead (tests/compile_ahead.py): an interrupted wait ends the
compiling processes instead of leaving them to run on after pytest."""

import subprocess
import sys

import compile_ahead
import pytest


def test_an_interrupt_while_waiting_ends_the_compiles(monkeypatch, tmp_path):
    started = []
    real_popen, real_wait = subprocess.Popen, subprocess.Popen.wait

    def sleeper(args, **kwargs):  # a compile that would last a minute
        process = real_popen([sys.executable, "-c", "import time; time.sleep(60)"], **kwargs)
        started.append(process)
        return process

    def interrupted(self, timeout=None):
        if timeout is None:  # the wait of compile_all: Ctrl-C arrives
            raise KeyboardInterrupt
        return real_wait(self, timeout)

    monkeypatch.setattr(compile_ahead.subprocess, "Popen", sleeper)
    monkeypatch.setattr(real_popen, "wait", interrupted)
    monkeypatch.setattr(compile_ahead, "_jit_disabled", lambda: False)
    monkeypatch.setenv("IMEKF_CACHE_DIR", str(tmp_path))  # no marker there: to compile
    with pytest.raises(KeyboardInterrupt):
        compile_ahead.compile_all(say=lambda text: None)
    assert len(started) == len(compile_ahead.GROUPS) >= 2
    assert all(process.poll() is not None for process in started)
