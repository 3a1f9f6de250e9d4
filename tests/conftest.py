"""Shared fixtures: the shipped motors."""

import pytest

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
