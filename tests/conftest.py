"""Shared fixtures: the shipped motors."""

import os

import pytest

# imekf tune --log compiles the SIMD batch in place on its first generation (not in a
# background process, imekf.cli.first_run.batch_in_background): the suite compiles it
# ahead itself (tests/compile_ahead.py) and starts no process it does not wait for
os.environ.setdefault("IMEKF_COMPILE_IN_BACKGROUND", "0")

from imekf.motor.motor_file import load_motor


@pytest.fixture(scope="session")
def paper_motor():
    return load_motor("paper-2.2kw")


@pytest.fixture(scope="session")
def loaded_motor():
    """The self-consistent 2.2 kW motor used for loaded work."""
    return load_motor("motulator-2.2kw")


from hypothesis import settings  # noqa: E402

# Reproducible property tests in CI and by default; `--hypothesis-profile=explore` searches anew.
settings.register_profile("default", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile("default")


QUICK_SCENARIO = """
[scenario]
name = "quick"
description = "a short start to 600 rpm with a load step (report tests)"
motor = "motulator-2.2kw"
duration = 1.2
steady_window = 0.3
[scenario.speed_reference]
times = [0.0, 0.4, 0.8]
values = [0.0, 0.0, 600.0]
[scenario.load_torque]
times = [0.0, 0.95, 0.951]
values = [0.0, 0.0, 5.0]
[drive.sensing]
sensorless = true
"""
"""A 1.2 s run (12,000 samples at 10 kHz) for the tests of run folders and pages."""


@pytest.fixture(scope="session")
def quick_run_folder(tmp_path_factory):
    """``imekf simulate`` of :data:`QUICK_SCENARIO`: a run folder with report.html."""
    from imekf.cli.main import main

    root = tmp_path_factory.mktemp("quick-run")
    scenario = root / "quick.toml"
    scenario.write_text(QUICK_SCENARIO)
    out = root / "run"
    assert main(["simulate", str(scenario), "--estimator", "ekf", "--out", str(out),
                 "--no-progress"]) == 0
    return out


@pytest.fixture(scope="session")
def quick_compare_folder(tmp_path_factory):
    """``imekf compare`` of two scenarios x two estimators cut to 0.8 s."""
    from imekf.cli.main import main

    out = tmp_path_factory.mktemp("quick-compare") / "cmp"
    assert main(["compare", "--scenarios", "load-step", "low-speed", "--estimators", "ekf",
                 "mras", "--duration", "0.8", "--out", str(out), "--no-progress"]) == 0
    return out


@pytest.fixture(autouse=True, scope="session")
def one_blas_thread():
    """One OpenBLAS thread for the suite. The small NumPy/SciPy products of the tests'
    references (5 x 5 matrices, 6 x 6 expm of the reference filter) are several times
    slower with OpenBLAS threads competing for the cores with Numba's (measured on 2
    cores: test_run_ekf_equals_the_reference[zoh] after the batch tests, 16 s with
    threads, 0.9 s with one)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield


@pytest.hookimpl(tryfirst=True)  # before the terminal's header and xdist's workers
def pytest_sessionstart(session):
    """On a first run of this version of the compiled code (tests/compile_ahead.py):
    with xdist's workers, compile the suite's loops in two processes before they start
    (so that no two workers compile the same loop); in a serial run, compile the late
    loops in a second process while the tests run. Nothing in a worker."""
    import compile_ahead

    config = session.config
    if hasattr(config, "workerinput"):
        return
    if config.pluginmanager.has_plugin("dsession"):
        reporter = config.pluginmanager.get_plugin("terminalreporter")
        compile_ahead.compile_all(reporter.write_line if reporter else print)
    else:
        config._compile_ahead = compile_ahead.start()


def pytest_sessionfinish(session):
    import compile_ahead

    compile_ahead.stop(getattr(session.config, "_compile_ahead", None))


def pytest_report_header(config):
    if getattr(config, "_compile_ahead", None) is not None:
        return ("imekf: first run of this version of the compiled code: the batch loops "
                "compile in a second process (tests/compile_ahead.py)")
    return None


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true",
                     help="also run the tests marked slow: the docs' measured runs of the "
                          "full data (tests/docs/test_docs.py), a minute or more each")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="slow: a page's measured run on the full data "
                                   "(--run-slow runs it)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
