"""imekf's compiled-code cache is keyed by the package's own folders, not by where the
package lies (imekf.precompiled.PackageCacheLocator), so a cache filled from one copy of
the sources serves another; a wheel's shipped folder seeds an absent cache."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from imekf import precompiled

PACKAGE = Path(precompiled.__file__).resolve().parent

requires_jit = pytest.mark.skipif(
    os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"),
    reason="no compiled code under NUMBA_DISABLE_JIT=1")


def test_the_locator_files_a_function_under_its_folder_in_the_package(tmp_path, monkeypatch):
    from numba.core import config

    from imekf.estimators import ekf_kernel

    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path))
    python = ekf_kernel.ekf_step.py_func
    locator = precompiled.PackageCacheLocator.from_function(
        python, python.__code__.co_filename)
    assert Path(locator.get_cache_path()) == tmp_path / "imekf" / "estimators"
    assert locator.get_disambiguator() == str(python.__code__.co_firstlineno)
    outside = tmp_path / "elsewhere.py"
    outside.write_text("def f():\n    return 1\n")
    namespace: dict = {}
    exec(compile(outside.read_text(), str(outside), "exec"), namespace)
    assert precompiled.PackageCacheLocator.from_function(namespace["f"], str(outside)) is None


def test_the_stamp_is_the_source_content_not_its_time(tmp_path):
    first, second = tmp_path / "a.py", tmp_path / "b.py"
    first.write_text("x = 1\n")
    second.write_text("x = 1\n")
    os.utime(second, (1, 1))
    assert precompiled._content_hash(first) == precompiled._content_hash(second)
    second.write_text("x = 2\n")
    precompiled._content_hash.cache_clear()
    assert precompiled._content_hash(first) != precompiled._content_hash(second)


_COMPILE = textwrap.dedent("""
    import imekf
    from imekf.frames import limit_vector
    assert limit_vector(3.0, 4.0, 1.0) == (0.6000000000000001, 0.8)
    stats = limit_vector.stats
    print(imekf.__file__, sum(stats.cache_hits.values()), sum(stats.cache_misses.values()))
""")


@requires_jit
def test_a_cache_filled_from_one_copy_of_the_package_serves_another(tmp_path):
    cache = tmp_path / "cache"
    seen = []
    for copy in ("build", "site-packages"):
        shutil.copytree(PACKAGE, tmp_path / copy / "imekf",
                        ignore=shutil.ignore_patterns("__pycache__", "compiled"))
        env = {key: value for key, value in os.environ.items()
               if not key.startswith(("NUMBA_", "IMEKF_"))}
        env.update(IMEKF_CACHE_DIR=str(cache), PYTHONPATH=str(tmp_path / copy))
        done = subprocess.run([sys.executable, "-c", _COMPILE], env=env, cwd=tmp_path,
                              capture_output=True, text=True, check=True)
        where, hits, misses = done.stdout.split()
        assert Path(where).is_relative_to(tmp_path / copy)
        seen.append((int(hits), int(misses)))
    # the first copy compiles (a miss), the second loads what the first compiled (a hit)
    assert seen == [(0, 1), (1, 0)]


def test_a_shipped_folder_seeds_an_absent_cache_and_never_a_present_one(tmp_path,
                                                                       monkeypatch):
    name = precompiled.compiled_folder().name
    shipped = tmp_path / "package" / "compiled"
    (shipped / name / "warm").mkdir(parents=True)
    (shipped / name / "warm" / "drive-ekf").write_text("")
    monkeypatch.setattr(precompiled, "SEED", shipped)
    monkeypatch.setenv("IMEKF_CACHE_DIR", str(tmp_path / "home"))
    precompiled._seed.cache_clear()
    assert precompiled.compiled_folder() == tmp_path / "home" / name
    assert (tmp_path / "home" / name / "warm" / "drive-ekf").exists()
    assert not list((tmp_path / "home").glob(".seed-*"))

    monkeypatch.setenv("IMEKF_CACHE_DIR", str(tmp_path / "other"))
    (tmp_path / "other" / name).mkdir(parents=True)
    precompiled._seed.cache_clear()
    precompiled.compiled_folder()
    assert not (tmp_path / "other" / name / "warm").exists()
    precompiled._seed.cache_clear()
