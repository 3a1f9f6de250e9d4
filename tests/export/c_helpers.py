"""Helpers of the export tests (and benchmarks/accuracy_export_c.py): tool checks, the
generated filter driven through ctypes."""

import ctypes
import math
import os
import shutil

import numpy as np
import pytest

IN_CI = os.environ.get("CI", "").lower() == "true"


def require(*tools):
    """Skip unless every tool is on PATH; in CI (CI=true) a missing tool fails instead."""
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        if IN_CI:
            pytest.fail(f"{', '.join(missing)} missing in CI (.ci/run installs it)")
        pytest.skip(f"{', '.join(missing)} not installed")


def require_module(name):
    """Skip unless the Python package ``name`` imports; in CI a missing one fails."""
    try:
        __import__(name)
    except ImportError:
        if IN_CI:
            pytest.fail(f"{name} missing in CI (the test extra installs it)")
        pytest.skip(f"{name} not installed")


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


def rpm(electrical, pole_pairs=2):
    return electrical * 60.0 / (2.0 * math.pi * pole_pairs)
