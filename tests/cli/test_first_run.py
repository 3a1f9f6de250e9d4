"""The first run's compile notice (imekf.cli.first_run), with a real cached Numba
function compiled in a fresh cache folder (a subprocess per stage)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import textwrap

import pytest

from imekf.cli.first_run import compile_first, needs_compiling, warm_marker

_MODULE = textwrap.dedent("""
    from imekf.precompiled import njit

    @njit(cache=True)
    def twice(x):
        return 2.0 * x
""")

_PROBE = textwrap.dedent("""
    import io, sys
    sys.path.insert(0, sys.argv[1])
    from imekf import precompiled
    if sys.argv[2] == "edited":  # another version of the compiled code
        precompiled._sources_digest = lambda: "0123456789abcdef"
    import tiny
    from imekf.cli.first_run import compile_first, needs_compiling
    before = needs_compiling("tiny", [tiny.twice])
    sink = io.StringIO()
    took = compile_first("estimate", "tiny", lambda: tiny.twice(1.0), [tiny.twice],
                         stream=sink)
    print(before, needs_compiling("tiny", [tiny.twice]), took is not None,
          repr(sink.getvalue()))
""")


def _probe(folder, cache, version="present") -> list[str]:
    env = dict(os.environ, IMEKF_CACHE_DIR=str(cache))
    env.pop("NUMBA_DISABLE_JIT", None)
    done = subprocess.run([sys.executable, "-c", _PROBE, str(folder), version], env=env,
                          capture_output=True, text=True, timeout=120, check=True)
    return done.stdout.strip().split(" ", 3)


def test_the_first_run_is_told_and_the_second_is_not(tmp_path):
    (tmp_path / "tiny.py").write_text(_MODULE)
    cache = tmp_path / "cache"
    before, after, compiled, said = _probe(tmp_path, cache)
    assert (before, after, compiled) == ("True", "False", "True")
    assert "first run: compiling" in said and "once" in said and "compiled in" in said
    before, after, compiled, said = _probe(tmp_path, cache)  # loaded from the cache
    assert (before, after, compiled, said) == ("False", "False", "False", "''")
    assert [p.name.startswith("compiled-") for p in cache.iterdir()] == [True]
    before, after, compiled, said = _probe(tmp_path, cache, "edited")  # a new version
    assert (before, compiled) == ("True", "True") and "compiled in" in said
    assert (cache / "compiled-0123456789abcdef" / "warm" / "tiny").is_file()


class _FakeDispatcher:
    """What needs_compiling reads of a dispatcher: the versions in memory."""

    def __init__(self, in_memory=()):
        self.signatures = list(in_memory)


@pytest.fixture()
def empty_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("IMEKF_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    return tmp_path


def test_quiet_says_nothing_but_warms_up_and_marks(empty_cache):
    calls = []
    sink = io.StringIO()
    assert needs_compiling("drive-x", [_FakeDispatcher()])
    assert compile_first("drive", "drive-x", lambda: calls.append(1), [_FakeDispatcher()],
                         stream=sink, quiet=True) is not None
    assert calls == [1] and sink.getvalue() == ""
    assert warm_marker("drive-x").is_file() and not needs_compiling("drive-x")


def test_a_failing_warm_up_is_left_to_the_run_and_not_marked(empty_cache):
    def fails():
        raise ValueError("bad data")

    sink = io.StringIO()
    assert compile_first("estimate", "estimate-x", fails, stream=sink) is not None
    assert "compiling" in sink.getvalue() and not warm_marker("estimate-x").exists()
    assert needs_compiling("estimate-x")


def test_nothing_compiles_without_the_jit(empty_cache, monkeypatch):
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    sink = io.StringIO()
    assert not needs_compiling("estimate-x")
    assert compile_first("estimate", "estimate-x", lambda: None, stream=sink) is None
    assert sink.getvalue() == "" and not warm_marker("estimate-x").exists()


def test_a_loop_compiled_per_estimator_kind_is_told_per_kind(empty_cache):
    """The closed loop is compiled once per estimator kind: the notice counts only the
    versions of the kind the run needs."""
    from imekf.cli.first_run import drive_loop_kind

    assert drive_loop_kind("ekf") == ("drive-ekf", "PaperEkfInLoop")
    assert drive_loop_kind("mras") == ("drive-flux", "FluxModelInLoop")
    assert drive_loop_kind("ekf-rs-rr") == ("drive-variants", "VariantEkfInLoop")
    other = "(float64, FluxModelInLoop(int64 x 1))"
    in_memory = _FakeDispatcher(in_memory=[other])
    assert not needs_compiling("drive-FluxModelInLoop", [in_memory], "FluxModelInLoop")
    assert needs_compiling("drive-PaperEkfInLoop", [in_memory], "PaperEkfInLoop")
    warm_marker("drive-PaperEkfInLoop").parent.mkdir(parents=True)
    warm_marker("drive-PaperEkfInLoop").touch()
    assert not needs_compiling("drive-PaperEkfInLoop", [in_memory], "PaperEkfInLoop")


_WATCHED = textwrap.dedent("""
    import io, sys
    sys.path.insert(0, sys.argv[1])
    from imekf import precompiled
    from imekf.cli import first_run
    first_run.NOTICE_AFTER = float(sys.argv[2])
    sink = io.StringIO()
    first_run.watch_compiles(sink)
    before = precompiled.compile_seconds()
    import tiny
    tiny.twice(1.0)
    print(before, precompiled.compile_seconds() > 0.0, repr(sink.getvalue()))
""")


def _watched(folder, cache, notice_after: float) -> list[str]:
    env = dict(os.environ, IMEKF_CACHE_DIR=str(cache))
    env.pop("NUMBA_DISABLE_JIT", None)
    done = subprocess.run([sys.executable, "-c", _WATCHED, str(folder), str(notice_after)],
                          env=env, capture_output=True, text=True, timeout=120, check=True)
    return done.stdout.strip().split(" ", 2)


def test_the_watch_says_a_compile_that_lasts_and_counts_its_time(tmp_path):
    """Any compile, not only a command's warm-up, is said once it has lasted
    NOTICE_AFTER (here 0 s), with its end; a short one (here NOTICE_AFTER 60 s) is not."""
    (tmp_path / "tiny.py").write_text(_MODULE)
    before, counted, said = _watched(tmp_path, tmp_path / "cache", 0.0)
    assert before == "0.0" and counted == "True"
    assert "note: compiling imekf's twice" in said and "compiled in" in said
    assert said.count("note:") == 2
    before, counted, said = _watched(tmp_path, tmp_path / "other-cache", 60.0)
    assert counted == "True" and said == "''"


def test_a_warm_up_is_said_once(empty_cache, monkeypatch):
    """During compile_first's warm-up the watch stays silent: one notice, the warm-up's."""
    from imekf.cli import first_run

    sink = io.StringIO()
    monkeypatch.setattr(first_run._WATCH, "stream", sink)
    monkeypatch.setattr(first_run._WATCH, "on", True)
    monkeypatch.setattr(first_run, "NOTICE_AFTER", 0.0)

    def compiles():
        first_run._WATCH.begin({})
        import time
        time.sleep(0.2)  # past NOTICE_AFTER: the watch would have said it
        first_run._WATCH.end(0.2)

    compile_first("drive", "drive-y", compiles, [_FakeDispatcher()], stream=sink)
    said = sink.getvalue()
    assert said.count("compiling") == 1 and said.startswith("note: first run: compiling")


@pytest.mark.parametrize(("load", "cores", "expected"), [
    (0.0, 2, 17.0), (2.0, 2, 17.0), (4.0, 2, 34.0), (6.0, 2, 51.0), (3.0, 1, 51.0)])
def test_the_estimate_scales_with_the_load_over_the_cores(empty_cache, load, cores,
                                                           expected):
    from imekf.cli.first_run import expected_seconds

    assert expected_seconds("drive-ekf", load=load, cores=cores) == (17.0, expected)


def test_a_family_s_loop_after_another_s_counts_only_its_own_part(empty_cache):
    """The closed loop's shared part (plant, inverter, controller) is compiled with the
    first family's loop; the next family's estimate leaves it out."""
    from imekf.cli.first_run import COMPILE_SECONDS, expected_seconds

    alone = COMPILE_SECONDS["drive-flux"]
    assert expected_seconds("drive-flux", load=0.0)[0] == alone + COMPILE_SECONDS[
        "drive-shared"]
    warm_marker("drive-ekf").parent.mkdir(parents=True)
    warm_marker("drive-ekf").touch()
    assert expected_seconds("drive-flux", load=0.0)[0] == alone
    assert expected_seconds("estimate", load=0.0)[0] == COMPILE_SECONDS["estimate"]


def test_the_notice_names_the_load_when_it_lengthens_the_wait(empty_cache, monkeypatch):
    from imekf.cli import first_run

    monkeypatch.setattr(first_run.os, "getloadavg", lambda: (8.0, 8.0, 8.0))
    monkeypatch.setattr(first_run.os, "cpu_count", lambda: 2)
    assert first_run._about("drive-ekf") == ("about 17 s on an idle core, 68 s at this "
                                             "machine's load")
    monkeypatch.setattr(first_run.os, "getloadavg", lambda: (0.5, 0.5, 0.5))
    assert first_run._about("drive-ekf") == "about 17 s"


def test_the_batch_of_filters_compiles_in_one_background_process(empty_cache, monkeypatch):
    """tune's first run starts one background process for the SIMD batch (said once, with
    the estimate), answers False until its marker is written; a second run while it runs
    starts none; IMEKF_COMPILE_IN_BACKGROUND=0 starts none (the lanes compile in place)."""
    from imekf.cli import first_run

    started = []

    class Running:
        pid = os.getpid()  # alive: the next call finds the compile still running

    monkeypatch.setattr(first_run, "needs_compiling", lambda key, dispatchers=(): True)
    monkeypatch.setattr(subprocess, "Popen",
                        lambda command, **options: started.append((command, options))
                        or Running())
    monkeypatch.delenv(first_run.BACKGROUND, raising=False)
    sink = io.StringIO()
    ready = first_run.batch_in_background(stream=sink)
    assert not ready() and len(started) == 1
    command, options = started[0]
    assert command[1:] == ["-m", "imekf.cli.first_run", "batch"]
    assert options["start_new_session"] and options["stdin"] == subprocess.DEVNULL
    assert "background process, about 50 s on an idle core" in sink.getvalue()
    again = io.StringIO()
    assert not first_run.batch_in_background(stream=again)()
    assert len(started) == 1 and "started by an earlier run" in again.getvalue()
    warm_marker("batch").touch()
    assert ready()
    monkeypatch.setenv(first_run.BACKGROUND, "0")
    assert first_run.batch_in_background(stream=io.StringIO())() and len(started) == 1
