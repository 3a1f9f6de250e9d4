"""Shared fixtures of the export tests: generated folders, host builds loaded with ctypes,
and the logs they are run on."""

import ctypes
import math
import os
import shutil

import numpy as np
import pytest

from imekf.estimators.ekf import EkfConfig
from imekf.export import c_code, toolchain
from imekf.motor.motor_file import load_motor

IN_CI = os.environ.get("CI", "").lower() == "true"


def require(*tools):
    """Skip unless every tool is on PATH; in CI (CI=true) a missing tool fails instead."""
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        if IN_CI:
            pytest.fail(f"{', '.join(missing)} missing in CI (.ci/run installs it)")
        pytest.skip(f"{', '.join(missing)} not installed")


class CFilter:
    """A generated filter built as a host shared library, driven through ctypes."""

    def __init__(self, library_path, precision):
        self.lib = ctypes.CDLL(str(library_path))
        real = ctypes.c_float if precision == "float32" else ctypes.c_double
        self.real = real

        class State(ctypes.Structure):
            _fields_ = [("x", real * 5), ("p", real * 15), ("innovation", real * 2)]

        self.State = State
        self.lib.imekf_ekf_init.argtypes = [ctypes.POINTER(State)]
        self.lib.imekf_ekf_init.restype = None
        self.lib.imekf_ekf_correct.argtypes = [ctypes.POINTER(State), real, real]
        self.lib.imekf_ekf_correct.restype = ctypes.c_int
        self.lib.imekf_ekf_step.argtypes = [ctypes.POINTER(State), real, real, real, real]
        self.lib.imekf_ekf_step.restype = ctypes.c_int
        for name in ("speed", "speed_rpm", "flux_magnitude", "flux_angle"):
            function = getattr(self.lib, f"imekf_ekf_{name}")
            function.argtypes = [ctypes.POINTER(State)]
            function.restype = real

    def run(self, voltage, current):
        """Rows as :func:`run_ekf`: row 0 correction only, row k step(u_k-1, i_k).

        Returns (states (N, 5), statuses (N,), covariances (N, 15) lower triangles,
        flux magnitude (N,), flux angle (N,), speed rpm (N,)) from the C getters.
        """
        n = len(current)
        s = self.State()
        ref = ctypes.byref(s)
        self.lib.imekf_ekf_init(ref)
        states = np.empty((n, 5))
        p = np.empty((n, 15))
        getters = np.empty((n, 3))
        status = np.empty(n, dtype=int)
        step = self.lib.imekf_ekf_step
        u = voltage.tolist()
        i = current.tolist()
        for k in range(n):
            if k == 0:
                status[k] = self.lib.imekf_ekf_correct(ref, i[0][0], i[0][1])
            else:
                status[k] = step(ref, u[k - 1][0], u[k - 1][1], i[k][0], i[k][1])
            states[k] = s.x[:]
            p[k] = s.p[:]
            getters[k] = (self.lib.imekf_ekf_flux_magnitude(ref),
                          self.lib.imekf_ekf_flux_angle(ref), self.lib.imekf_ekf_speed_rpm(ref))
            if status[k] != 0:
                return states[: k + 1], status[: k + 1], p[: k + 1], getters[: k + 1]
        return states, status, p, getters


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
    """traces.csv of `imekf simulate reversal` (4 s: start-up from standstill to
    1000 rpm, a 25 % load step at 0.9 s, reversal to -1000 rpm from 1.8 to 2.8 s)."""
    from imekf.cli.main import main

    out = tmp_path_factory.mktemp("simulate") / "reversal"
    assert main(["simulate", "reversal", "--out", str(out), "--no-progress"]) == 0
    return out / "traces.csv"


@pytest.fixture(scope="session")
def noisy_log(motulator):
    """An open-loop loaded steady state through a noisy 12-bit ADC (tests/sim_data.py):
    0.6 s at 7 N m, the filter started from zero (wide P0)."""
    from sim_data import loaded_steady_state_log

    voltage, current, states = loaded_steady_state_log(motulator, 7.0, 0.6)
    return voltage, current, states


def rpm(electrical, pole_pairs=2):
    return electrical * 60.0 / (2.0 * math.pi * pole_pairs)
