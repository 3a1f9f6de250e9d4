"""The paper's EKF as its exported C, called from a compiled loop each period (software
in the loop).

:mod:`imekf.export.sil` builds the C that ``imekf export-c`` writes (the run's model
motor and EKF configuration folded in) with a small glue file into a host shared
library and loads it with ctypes: a :class:`CFilter`. A run makes its own C state from
it (:meth:`CFilter.in_loop`), a :class:`CInLoop`, which the drive loop takes as its
estimator (:func:`imekf.estimators.registry.loop_estimator_step`): each period
:func:`c_in_loop_step` calls the C step, told the commanded acceleration, and copies the
C's estimate, covariance and innovation into the run's
:class:`~imekf.estimators.registry.Workspace`, so that the rest of the loop reads them
where it reads any estimator's.

The C functions are passed to the compiled loop as arguments (ctypes functions in a
``NamedTuple``; Numba calls them through their address, read when the loop is
called), so the loop holds no address and caches like every other; the glue takes and
gives doubles in either precision of the filter, so one compiled loop runs both. Under
``NUMBA_DISABLE_JIT=1`` the same calls are plain ctypes calls.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from imekf.errors import ParameterError
from imekf.estimators.ekf import EkfConfig
from imekf.estimators.speed_noise import S_ACCELERATION
from imekf.motor.parameters import MotorParameters
from imekf.precompiled import njit

C_IN_LOOP = {"ekf-c": "float64", "ekf-c32": "float32"}
"""Names of the paper's EKF run as its exported C in a drive's loop, and the C's
precision. Not in :data:`~imekf.estimators.registry.REGISTRY`: a run of one needs the C
built by a caller above the simulation (:mod:`imekf.export.sil`), so they are in no
default list (``imekf compare`` runs them when asked: ``--estimators ekf ekf-c``)."""


def kernel_name(name: str) -> str:
    """The :data:`~imekf.estimators.registry.REGISTRY` name whose settings and spec a run
    of ``name`` has: ``"ekf"`` for a name of :data:`C_IN_LOOP`, else ``name``."""
    return "ekf" if name in C_IN_LOOP else name


C_REALS = 22
"""Reals of the C state: the estimate (5), the lower triangle of P (15), the
innovation (2)."""


class CInLoop(NamedTuple):
    """A compiled loop's estimator when it is the exported C (:meth:`CFilter.in_loop`).

    Attributes
    ----------
    code : int
        The paper's EKF's code (its settings are the run's ``ekf``).
    step : ctypes function
        The glue's ``imekf_sil_step(state, u_alpha, u_beta, i_alpha, i_beta,
        acceleration, out)``: V, A, electrical rad/s^2; returns the C's status.
    state : ndarray of uint8
        The C's ``imekf_ekf_state``, owned by the run.
    out : ndarray, shape (C_REALS,)
        The C state as doubles after each call.
    """

    code: int
    step: object
    state: np.ndarray
    out: np.ndarray


@njit(cache=True)
def copy_c_state(out, ws):
    """The C state as doubles (``out``) into the workspace: the estimate, P (from its
    lower triangle, both halves) and the innovation."""
    for m in range(5):
        ws.state[m] = out[m]
    n = 5
    for i in range(5):
        for j in range(i + 1):
            ws.covariance[i, j] = out[n]
            ws.covariance[j, i] = out[n]
            n += 1
    ws.innovation[0] = out[20]
    ws.innovation[1] = out[21]


@njit(cache=True)
def c_in_loop_step(estimator, ws, u_sa, u_sb, z_sa, z_sb):
    """One period of the exported C: predict with the voltage applied over [t_k, t_k+1)
    (V), correct with the current sampled at t_k+1 (A), the speed's process noise for
    the acceleration in the workspace's schedule (``S_ACCELERATION``, electrical
    rad/s^2, written by the loop); the workspace's estimate, covariance and innovation
    then hold the C's. Returns the C's status (the codes of
    :mod:`imekf.estimators.status`)."""
    status = estimator.step(estimator.state.ctypes, u_sa, u_sb, z_sa, z_sb,
                            ws.schedule[S_ACCELERATION], estimator.out.ctypes)
    copy_c_state(estimator.out, ws)
    return status


@dataclass(frozen=True)
class CFilter:
    """The exported C of one motor and EKF configuration, built and loaded
    (:func:`imekf.export.sil.build_c_filter`).

    Attributes
    ----------
    precision : str
        ``"float32"`` or ``"float64"``, the C's working precision.
    library : Path
        The shared library.
    state_bytes : int
        Bytes of the C's ``imekf_ekf_state``.
    init, set_estimate, step : ctypes functions
        The glue's ``imekf_sil_init(state, out)``, ``imekf_sil_set_estimate(state, x,
        out)`` and ``imekf_sil_step`` (:class:`CInLoop`).
    motor : MotorParameters
        The motor whose constants the C holds.
    config : EkfConfig
        The configuration it was generated from (sample period set).
    """

    precision: str
    library: Path
    state_bytes: int
    init: Callable
    set_estimate: Callable
    step: Callable
    motor: MotorParameters
    config: EkfConfig

    def in_loop(self, code: int, ws) -> CInLoop:
        """A fresh C state for one run, started as the run's workspace ``ws``
        (:class:`~imekf.estimators.registry.Workspace`): the C's x0 and P0
        (``imekf_ekf_init``), then the workspace's estimate (a run may start elsewhere
        than the configuration's x0); ``code`` is the paper's EKF's.

        Raises :class:`ParameterError` when the C's P0 is not the workspace's (to the
        C's rounding): the C was built for another configuration.
        """
        state = np.zeros(self.state_bytes, dtype=np.uint8)
        out = np.zeros(C_REALS)
        self.init(state.ctypes, out.ctypes)
        start = np.ascontiguousarray(ws.state[:5], dtype=np.float64)
        self.set_estimate(state.ctypes, start.ctypes, out.ctypes)
        p0 = ws.covariance[np.tril_indices(5)]  # row by row, as the C's p
        tolerance = 1e-6 if self.precision == "float32" else 0.0
        if np.any(np.abs(out[5:20] - p0) > tolerance * np.abs(p0)):
            raise ParameterError("the exported C's P0 is not the run's: it was built for "
                                 "another EKF configuration")
        return CInLoop(code, self.step, state, out)
