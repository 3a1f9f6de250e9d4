"""The first run's compile notice (imekf.cli.first_run), with a real cached Numba
function compiled in a fresh cache folder (a subprocess per stage)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import textwrap

import pytest

from imekf.cli.first_run import compile_first, needs_compiling

_MODULE = textwrap.dedent("""
    from numba import njit

    @njit(cache=True)
    def twice(x):
        return 2.0 * x
""")

_PROBE = textwrap.dedent("""
    import io, sys
    sys.path.insert(0, sys.argv[1])
    import tiny
    from imekf.cli.first_run import compile_first, needs_compiling
    before = needs_compiling(tiny.twice)
    sink = io.StringIO()
    took = compile_first("estimate", [tiny.twice], lambda: tiny.twice(1.0), stream=sink)
    print(before, needs_compiling(tiny.twice), took is not None, repr(sink.getvalue()))
""")


def _probe(folder, cache) -> list[str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    env.pop("NUMBA_DISABLE_JIT", None)
    done = subprocess.run([sys.executable, "-c", _PROBE, str(folder)], env=env,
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
    (tmp_path / "tiny.py").write_text(_MODULE + "\n# edited\n")  # stale cache: compiles
    os.utime(tmp_path / "tiny.py", (1e9, 1e9))
    assert _probe(tmp_path, cache)[0] == "True"


def test_quiet_says_nothing_but_warms_up():
    calls = []
    sink = io.StringIO()

    class Uncompiled:  # stands for a dispatcher with neither memory nor disk cache
        overloads: dict = {}

        class _cache:  # noqa: N801
            class _cache_file:  # noqa: N801
                @staticmethod
                def _load_index():
                    return {}

    assert needs_compiling(Uncompiled())
    assert compile_first("drive", [Uncompiled()], lambda: calls.append(1), stream=sink,
                         quiet=True) is not None
    assert calls == [1] and sink.getvalue() == ""


def test_a_failing_warm_up_is_left_to_the_run():
    def fails():
        raise ValueError("bad data")

    assert compile_first("estimate", [], fails, stream=io.StringIO()) is None


@pytest.mark.parametrize("thing", [object(), len])
def test_no_notice_for_what_is_not_a_cached_dispatcher(thing):
    assert not needs_compiling(thing)


class _FakeCacheFile:
    def __init__(self, keys):
        self.keys = keys

    def _load_index(self):
        return {key: None for key in self.keys}


class _FakeDispatcher:
    """The two places needs_compiling reads: versions in memory, the cache's index."""

    def __init__(self, in_memory=(), cached=()):
        self.overloads = {signature: None for signature in in_memory}
        self._cache = type("Cache", (), {"_cache_file": _FakeCacheFile(
            [(signature, "target") for signature in cached])})()


def test_a_loop_compiled_per_estimator_kind_is_told_per_kind():
    """The closed loop is compiled once per estimator kind: the notice counts only the
    versions of the kind the run needs."""
    from imekf.cli.first_run import drive_loop_kind

    assert drive_loop_kind("ekf") == ("drive-ekf", "PaperEkfInLoop")
    assert drive_loop_kind("mras") == ("drive", "AnyEstimatorInLoop")
    paper = "(float64, PaperEkfInLoop(int64 x 1))"
    other = "(float64, AnyEstimatorInLoop(int64 x 1))"
    cached_paper = _FakeDispatcher(cached=[paper])
    assert not needs_compiling(cached_paper)
    assert not needs_compiling(cached_paper, "PaperEkfInLoop")
    assert needs_compiling(cached_paper, "AnyEstimatorInLoop")
    in_memory = _FakeDispatcher(in_memory=[other])
    assert not needs_compiling(in_memory, "AnyEstimatorInLoop")
    assert needs_compiling(in_memory, "PaperEkfInLoop")
    assert needs_compiling(_FakeDispatcher())
