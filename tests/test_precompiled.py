"""Ahead-of-time compiled libraries (imekf.precompiled): the estimate library built
from the Numba functions gives their results bit for bit, ``imekf estimate`` runs from
it without loading just-in-time code, and a failed build falls back and is said once."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from imekf import precompiled
from imekf.cli.first_run import estimate_library, use_estimate_library
from imekf.estimators import ekf_kernel
from imekf.estimators.ekf import EkfConfig
from imekf.io import _csv_format
from imekf.motor.motor_file import load_motor

IN_CI = os.environ.get("CI", "").lower() == "true"


@pytest.fixture(autouse=True)
def _just_in_time_after():
    yield
    precompiled.forget()


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The estimate library built once in a folder of its own (a real build, ~10 s)."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        pytest.skip("no compiled code under NUMBA_DISABLE_JIT=1")
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        if IN_CI:
            pytest.fail("no C compiler in CI (.ci/run installs gcc)")
        pytest.skip("no C compiler to link the library")
    folder = tmp_path_factory.mktemp("precompiled")
    mp = pytest.MonkeyPatch()
    mp.setenv(precompiled.FOLDER, str(folder))
    mp.delenv(precompiled.SWITCH, raising=False)
    try:
        path = precompiled.build(estimate_library())
    except Exception as exc:  # noqa: BLE001 -- no headers or linker: the JIT fallback
        if IN_CI:
            raise
        pytest.skip(f"the library cannot be built here: {exc}")
    yield folder, path
    mp.undo()


def _record(n=4000, seed=1):
    rng = np.random.default_rng(seed)
    angle = np.arange(n) * 2 * np.pi * 50 * 1e-4
    voltage = 300.0 * np.column_stack((np.cos(angle), np.sin(angle)))
    current = 5.0 * np.column_stack((np.cos(angle - 0.6), np.sin(angle - 0.6)))
    return voltage, current + 0.05 * rng.standard_normal((n, 2))


def _run(function, discretization, tolerance=0.0):
    motor = load_motor("motulator-2.2kw")
    config = EkfConfig(discretization=discretization,
                       zoh_reuse_tolerance=tolerance).at_sample_period(1e-4, "the test")
    voltage, current = _record()
    n = len(voltage)
    out = [np.zeros((n, 5)), np.zeros((n, 5)), np.zeros((n, 2)), np.zeros(n), np.zeros(n)]
    x = np.array(config.initial_state)
    P = config.initial_covariance_matrix
    result = function(x, P, voltage, current, config.process_noise,
                      config.measurement_covariance, motor.pack(), 1e-4,
                      config.discretization_code, 0, n, *out[:3], config.zoh_reuse_tolerance,
                      *out[3:])
    return tuple(result), x, P, out


def test_nothing_loaded_gives_the_function_itself():
    precompiled.forget()  # earlier tests of `imekf estimate` in this process load it
    assert precompiled.fast(ekf_kernel.run_sequence) is ekf_kernel.run_sequence


def test_switches_and_folder(monkeypatch, tmp_path):
    monkeypatch.setenv(precompiled.SWITCH, "0")
    assert not precompiled.enabled()
    assert precompiled.use(estimate_library()) == "off"
    monkeypatch.setenv(precompiled.SWITCH, "1")
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    assert not precompiled.enabled()
    monkeypatch.delenv("NUMBA_DISABLE_JIT")
    assert precompiled.enabled()
    monkeypatch.setenv(precompiled.FOLDER, str(tmp_path / "given"))
    assert precompiled.folder() == tmp_path / "given"
    monkeypatch.delenv(precompiled.FOLDER)
    monkeypatch.delenv(precompiled.CACHE, raising=False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    assert precompiled.folder() == precompiled.compiled_folder()
    assert precompiled.folder().parent == tmp_path / "numba"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert precompiled.cache_base() == tmp_path / "xdg" / "imekf"
    monkeypatch.setenv(precompiled.CACHE, str(tmp_path / "mine"))
    assert precompiled.folder().parent == tmp_path / "mine"


def _package(root, files: dict[str, str]):
    for name, text in files.items():
        path = root / "imekf" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return root / "imekf"


def test_the_compiled_sources_are_the_compiled_modules_and_what_they_import(monkeypatch,
                                                                            tmp_path):
    package = _package(tmp_path, {
        "__init__.py": "",
        "kernel.py": """
            from imekf.constants import GAIN
            from imekf.maths import (helpers,
                                     other)

            @njit(cache=True)
            def f(x):
                from imekf.late import LATE
                return GAIN * x
            """,
        "constants.py": "from imekf.units import RPM\nGAIN = 2.0\n",
        "units.py": "RPM = 1.0\n",
        "late.py": "LATE = 1\n",
        "maths/__init__.py": "",
        "maths/helpers.py": "",
        "maths/other.py": "",
        "maths/unused.py": "",
        "reports.py": "import imekf.kernel\n# @njit in a comment is not code\n",
        "overloads.py": "@overload(len)\ndef g(x):\n    pass\n",
    })
    monkeypatch.setattr(precompiled, "_PACKAGE", package)
    found = {p.relative_to(package).as_posix() for p in precompiled.compiled_sources()}
    assert found == {"__init__.py", "kernel.py", "constants.py", "units.py", "late.py",
                     "maths/__init__.py", "maths/helpers.py", "maths/other.py",
                     "overloads.py"}


def test_the_name_follows_the_compiled_sources_only(monkeypatch, tmp_path):
    """Any change of a source the compiled code depends on gives another cache folder and
    library (a stale build is never loaded); other sources do not."""
    package = _package(tmp_path, {
        "__init__.py": "",
        "kernel.py": "from imekf.constants import GAIN\n@njit\ndef f(x):\n    return x\n",
        "constants.py": "GAIN = 2.0\n",
        "reports.py": "import imekf.kernel\n",
    })
    monkeypatch.setattr(precompiled, "_PACKAGE", package)

    def name():
        precompiled._sources_digest.cache_clear()
        return precompiled.module_name(estimate_library()), precompiled.compiled_folder()

    first = name()
    assert first == name()
    (package / "reports.py").write_text("import imekf.kernel\nx = 1\n")
    assert name() == first
    (package / "constants.py").write_text("GAIN = 3.0\n")
    second = name()
    assert second[0] != first[0] and second[1] != first[1]
    precompiled._sources_digest.cache_clear()


@pytest.mark.parametrize(("discretization", "tolerance"),
                         [("zoh", 0.0), ("euler", 0.0), ("zoh", 1.0)])
def test_the_library_gives_the_jit_results_bit_for_bit(built, discretization, tolerance):
    assert precompiled.load(estimate_library()) is not None
    compiled = precompiled.fast(ekf_kernel.run_sequence)
    assert compiled is not ekf_kernel.run_sequence
    status, x, P, out = _run(compiled, discretization, tolerance)
    status_jit, x_jit, P_jit, out_jit = _run(ekf_kernel.run_sequence, discretization,
                                             tolerance)
    assert status == status_jit == (0, -1)
    assert np.array_equal(x, x_jit) and np.array_equal(P, P_jit)
    for a, b in zip(out, out_jit, strict=True):
        assert np.array_equal(a, b)


def test_the_library_reports_a_divergence_as_the_jit(built):
    precompiled.load(estimate_library())
    motor = load_motor("motulator-2.2kw")
    config = EkfConfig().at_sample_period(1e-4, "the test")
    voltage, current = _record(200)
    current[120] = np.nan
    n = len(voltage)
    results = []
    for function in (precompiled.fast(ekf_kernel.run_sequence), ekf_kernel.run_sequence):
        out = [np.zeros((n, 5)), np.zeros((n, 5)), np.zeros((n, 2)), np.zeros(n), np.zeros(n)]
        results.append(tuple(function(
            np.array(config.initial_state), config.initial_covariance_matrix, voltage,
            current, config.process_noise, config.measurement_covariance, motor.pack(), 1e-4,
            config.discretization_code, 0, n, *out[:3], 0.0, *out[3:])))
    assert results[0] == results[1] and results[0][1] == 120


def test_the_formatter_gives_the_same_text(built):
    """A fixed-point column and a text column: the same bytes."""
    precompiled.load(estimate_library())
    rng = np.random.default_rng(3)
    values = np.ascontiguousarray(rng.standard_normal((2, 500)) * [[1.0], [1e3]])
    pieces = [repr(float(v)).encode() for v in values[1]]
    text = np.frombuffer(b"".join(pieces), np.uint8)
    offsets = np.concatenate(([0], np.cumsum([len(p) for p in pieces])))[None, :]
    results = []
    for pick in (precompiled.fast, lambda f: f):
        out = np.empty(500 * 80, np.uint8)
        used = pick(_csv_format.format_rows)(
            values, np.array([7, 0], np.int64), np.array([-1, 0], np.int64), text,
            np.ascontiguousarray(offsets, np.int64), out)
        results.append(bytes(out[:used]))
    assert results[0] == results[1]
    assert results[0].split(b"\n")[0] == b"%s,%s" % (
        f"{np.round(values[0, 0], 7):.7f}".rstrip("0").encode(), pieces[0])


_ESTIMATE = textwrap.dedent("""
    import sys
    from imekf.cli.main import main
    code = main(["estimate", sys.argv[1], "--motor", "motulator-2.2kw", "--out", sys.argv[2],
                 "--no-progress"])
    print(code, "numba" in sys.modules)
""")


def test_imekf_estimate_runs_from_the_library(built, tmp_path):
    """The same file as with the just-in-time code, and Numba not even imported
    (:func:`imekf.precompiled.njit` defers it to a first compile)."""
    from imekf.io.tables import write_table

    folder, _ = built
    voltage, current = _record(3000)
    log = tmp_path / "log.csv"
    write_table(log, {"t": np.arange(3000) * 1e-4, "u_alpha": voltage[:, 0],
                      "u_beta": voltage[:, 1], "i_alpha": current[:, 0],
                      "i_beta": current[:, 1]})
    printed = {}
    for mode in ("1", "0"):
        env = dict(os.environ, **{precompiled.FOLDER: str(folder), precompiled.SWITCH: mode})
        env.pop("NUMBA_DISABLE_JIT", None)
        out = tmp_path / f"est-{mode}.csv"
        done = subprocess.run([sys.executable, "-c", _ESTIMATE, str(log), str(out)], env=env,
                              capture_output=True, text=True, timeout=300, check=True)
        printed[mode] = done.stdout.split()[-2:]
    assert printed["1"] == ["0", "False"]  # ran from the library alone
    assert printed["0"] == ["0", "True"]
    assert (tmp_path / "est-1.csv").read_bytes() == (tmp_path / "est-0.csv").read_bytes()


def test_a_failed_build_is_said_once_and_falls_back(monkeypatch, tmp_path):
    monkeypatch.setenv(precompiled.FOLDER, str(tmp_path))
    monkeypatch.delenv(precompiled.SWITCH, raising=False)
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    calls = []

    def failing(library):
        calls.append(library.name)
        raise OSError("no compiler here")

    monkeypatch.setattr(precompiled, "build", failing)
    sink = io.StringIO()
    assert use_estimate_library(stream=sink) is False
    said = sink.getvalue()
    assert "building imekf's precompiled estimate code" in said
    assert "could not be built (OSError: no compiler here)" in said
    assert f"delete {precompiled.failure_path(estimate_library())} to try again" in said
    assert precompiled.fast(ekf_kernel.run_sequence) is ekf_kernel.run_sequence
    sink = io.StringIO()  # the failure is remembered for these sources: not tried again
    assert use_estimate_library(stream=sink) is False
    assert calls == ["estimate"] and sink.getvalue() == ""
    assert precompiled.use(estimate_library()) == "failed: OSError: no compiler here"


def test_builds_for_other_sources_are_removed(monkeypatch, tmp_path):
    monkeypatch.setenv(precompiled.FOLDER, str(tmp_path))
    library = estimate_library()
    current = precompiled.library_path(library)
    stale = [tmp_path / "imekf_precompiled_estimate_0123456789abcdef.cpython-311-x.so",
             tmp_path / "imekf_precompiled_estimate_0123456789abcdef.cpython-311-x.failed"]
    other = tmp_path / "imekf_precompiled_other_0123456789abcdef.so"
    for path in (current, *stale, other):
        path.write_bytes(b"")
    assert sorted(precompiled.remove_stale(library)) == sorted(stale)
    assert current.exists() and other.exists()


_DEFERRED_PROBE = textwrap.dedent("""
    import pickle, sys
    from imekf import precompiled
    from imekf.estimators import ekf_kernel
    from imekf import frames
    from imekf.frames import park
    before = "numba" in sys.modules
    deferred = type(frames.park) is precompiled.Deferred
    same = pickle.loads(pickle.dumps(frames.park)) is frames.park
    named = (park.__name__, park.__module__, park.py_func.__name__)
    value = park(1.0, 2.0, 0.5)  # compiled: Numba loaded, every dispatcher made
    from numba.core.registry import CPUDispatcher
    print(before, deferred, same, named == ("park", "imekf.frames", "park"),
          value == park.py_func(1.0, 2.0, 0.5), "numba" in sys.modules,
          isinstance(frames.park, CPUDispatcher),
          isinstance(ekf_kernel.run_sequence, CPUDispatcher),
          isinstance(precompiled.njit(lambda x: x), CPUDispatcher),
          park.signatures == frames.park.signatures)
""")


def test_numba_is_imported_when_first_needed(tmp_path):
    """Modules import without Numba (their functions deferred, picklable by name); the
    first call loads it, makes every dispatcher and puts them in the modules; a later
    njit is a dispatcher at once; the deferred name still works (by the dispatcher)."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        pytest.skip("no dispatchers under NUMBA_DISABLE_JIT=1")
    env = dict(os.environ, IMEKF_CACHE_DIR=str(tmp_path))
    done = subprocess.run([sys.executable, "-c", _DEFERRED_PROBE], env=env,
                          capture_output=True, text=True, timeout=300, check=True)
    assert done.stdout.split() == ["False", "True", "True", "True", "True", "True", "True",
                                   "True", "True", "True"]
