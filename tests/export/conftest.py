"""Shared fixtures of the export tests: generated folders, host builds loaded with ctypes,
and the logs they are run on."""

import pytest
from c_helpers import CFilter, require

from imekf.estimators.ekf import EkfConfig
from imekf.export import c_code, toolchain
from imekf.motor.motor_file import load_motor


@pytest.fixture(scope="session")
def motulator():
    return load_motor("motulator-2.2kw")


@pytest.fixture(scope="session")
def c_filters(tmp_path_factory, motulator):
    """(precision, discretization) -> (folder, CFilter) for the motulator motor, default
    settings, built with the strict host flags."""
    require(toolchain.HOST_CC)
    built = {}
    root = tmp_path_factory.mktemp("c-filters")
    for precision in c_code.PRECISIONS:
        for discretization in ("zoh", "euler"):
            folder = root / f"{precision}-{discretization}"
            folder.mkdir()
            config = EkfConfig(discretization=discretization)
            for name, text in c_code.generate_c(motulator, config, precision).items():
                (folder / name).write_text(text)
            library = toolchain.build_shared_library(folder, folder / "libimekf_ekf.so")
            built[precision, discretization] = (folder, CFilter(library, precision))
    return built


@pytest.fixture(scope="session")
def simulate_log(tmp_path_factory):
    """log.csv of `imekf simulate reversal` (4 s: start-up from standstill to
    1000 rpm, a 25 % load step at 0.9 s, reversal to -1000 rpm from 1.8 to 2.8 s): the
    ADC's currents and the voltage the drive's estimator was given."""
    from imekf.cli.main import main

    out = tmp_path_factory.mktemp("simulate") / "reversal"
    assert main(["simulate", "reversal", "--estimator", "ekf", "--out", str(out),
                 "--no-progress", "--no-figures"]) == 0
    return out / "log.csv"


@pytest.fixture(scope="session")
def noisy_log(motulator):
    """An open-loop loaded steady state through a noisy 12-bit ADC (tests/sim_data.py):
    0.6 s at 7 N m, the filter started from zero (wide P0)."""
    from sim_data import loaded_steady_state_log

    voltage, current, states = loaded_steady_state_log(motulator, 7.0, 0.6)
    return voltage, current, states
