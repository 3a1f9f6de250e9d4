"""The batch EKF in lanes: groups of :data:`LANES` filters side by side, for SIMD.

:func:`imekf.estimators.batch.run_ekf_batch` runs its filters here in groups of
:data:`LANES` (the rest through the per-filter loop of
:func:`~imekf.estimators.ekf_kernel.run_rows`). A group keeps its filters'
states in lane-major arrays, shape (rows, LANES), and every step is one loop
over the lanes whose body is the whole step of one filter: the kernel's own
functions on tuples (:func:`~imekf.estimators.filter_model.euler_model` or
:func:`~imekf.estimators.filter_model.zoh_model_series`,
:func:`~imekf.estimators.ekf_kernel.covariance_prediction`,
:func:`~imekf.estimators.ekf_kernel.correction`,
:func:`~imekf.estimators.ekf_kernel.step_status`). They have no call that can
fail and no branch that cannot become a select, so LLVM vectorizes the loop,
running 4 or 8 filters per instruction. Q and R are diagonal in the batch.

The ZOH model's power series hold while |qT|^2 and (omega_r T / 2)^2 stay within
:data:`~imekf.estimators.filter_model.ZOH_SERIES_BOUND` (always, at the usual
sample rates); a step where some lane leaves that range runs
:func:`~imekf.estimators.filter_model.zoh_model`, with its closed forms,
lane by lane (correct, not vectorized).

Everything here is compiled with ``error_model="numpy"``: a division by zero
gives an infinity or a NaN instead of raising ZeroDivisionError, whose check
would be a branch out of the loop that stops LLVM from vectorizing it (only a
failing lane divides by zero, and the health check reports it). The lanes of
a group share one array, shape (_ROWS, LANES), so that LLVM can see that its
loads and stores do not overlap. No fastmath, as in the kernel: the functions
this module inlines are the kernel's own, and a fastmath flag here reached the
kernel's record loop through them (one compiled after the lanes in the same process,
and cached so, rounded otherwise than one compiled alone: docs/performance.md). A
member equals ``run_ekf`` to rounding, not always to the bit: the lanes take the ZOH
model's 6-term series at every speed within its range
(:func:`~.filter_model.zoh_model_series`, no branch), the kernel its 4-term series at
low speed.

A lane that fails stores its state, status and step, is marked dead, and is
restarted from its initial state so that it keeps computing finite numbers
(ignored) until the group ends; the other lanes do not see it.
"""

from __future__ import annotations

import numpy as np

from imekf.estimators.ekf_kernel import (
    N_STATES,
    correction,
    covariance_prediction,
    step_status,
)
from imekf.estimators.filter_model import (
    N_CONSTANTS,
    ZOH,
    euler_model,
    filter_constants,
    zoh_in_series_range,
    zoh_model,
    zoh_model_series,
)
from imekf.estimators.status import OK
from imekf.precompiled import njit, numba_ready

numba_ready()  # Numba imported (its cache folder set, every dispatcher made) for prange
from numba import prange  # noqa: E402

LANES = 8
"""Filters per group (8 doubles fill an AVX-512 register, two AVX2 registers)."""

# rows of a group's array, shape (_ROWS, LANES): x, the lower triangle of P row by
# row, the filter constants (filter_constants), the diagonals of Q and R, the
# voltage and current of the step, the status
_X = 0
_P = 5
_CONST = 20
_Q = _CONST + N_CONSTANTS
_R = _Q + 5
_U = _R + 2
_Y = _U + 2
_CODE = _Y + 2
_ROWS = _CODE + 1

# index of P[i, j] (j <= i) in the lower triangle
_TRI = ((0, 1, 3, 6, 10), (1, 2, 4, 7, 11), (3, 4, 5, 8, 12), (6, 7, 8, 9, 13),
        (10, 11, 12, 13, 14))

_JIT = {"cache": True, "error_model": "numpy"}

_MODEL_EULER = 0
_MODEL_ZOH_SERIES = 1
_MODEL_ZOH = 2


@njit(inline="always", **_JIT)
def _load(lane, l):
    """Lane l's x, lower triangle of P, constants, Q and R (lower triangles)."""
    x = (lane[0, l], lane[1, l], lane[2, l], lane[3, l], lane[4, l])
    p = (lane[5, l], lane[6, l], lane[7, l], lane[8, l], lane[9, l], lane[10, l],
         lane[11, l], lane[12, l], lane[13, l], lane[14, l], lane[15, l], lane[16, l],
         lane[17, l], lane[18, l], lane[19, l])
    return x, p, _constants(lane, l), _diagonal_q(lane, l), (lane[_R, l], 0.0, lane[_R + 1, l])


@njit(inline="always", **_JIT)
def _constants(lane, l):
    return (lane[_CONST, l], lane[_CONST + 1, l], lane[_CONST + 2, l], lane[_CONST + 3, l],
            lane[_CONST + 4, l], lane[_CONST + 5, l], lane[_CONST + 6, l], lane[_CONST + 7, l])


assert N_CONSTANTS == 8, "update _constants"


@njit(inline="always", **_JIT)
def _diagonal_q(lane, l):
    """Lower triangle of the diagonal Q of lane l."""
    return (lane[_Q, l], 0.0, lane[_Q + 1, l], 0.0, 0.0, lane[_Q + 2, l], 0.0, 0.0, 0.0,
            lane[_Q + 3, l], 0.0, 0.0, 0.0, 0.0, lane[_Q + 4, l])


@njit(inline="always", **_JIT)
def _store(lane, l, x, p, code):
    lane[0, l], lane[1, l], lane[2, l], lane[3, l], lane[4, l] = x
    (lane[5, l], lane[6, l], lane[7, l], lane[8, l], lane[9, l], lane[10, l], lane[11, l],
     lane[12, l], lane[13, l], lane[14, l], lane[15, l], lane[16, l], lane[17, l], lane[18, l],
     lane[19, l]) = p
    lane[_CODE, l] = code


@njit(inline="always", **_JIT)
def _step(lane, l, T, kind):
    """One filter step of lane l: the model ``kind`` (a constant in each loop), the
    covariance prediction, the correction and the status."""
    x, p, c, q, r = _load(lane, l)
    u_sa, u_sb = lane[_U, l], lane[_U + 1, l]
    if kind == _MODEL_EULER:
        x, a = euler_model(x, u_sa, u_sb, c, T)
    elif kind == _MODEL_ZOH_SERIES:
        x, a = zoh_model_series(x, u_sa, u_sb, c, T)
    else:
        x, a = zoh_model(x, u_sa, u_sb, c, T)
    p = covariance_prediction(p, a, q)
    x, p, _, ok = correction(x, p, lane[_Y, l], lane[_Y + 1, l], r)
    _store(lane, l, x, p, step_status(x, p, ok))


# --- one group of lanes, all groups --------------------------------------------------

@njit(**_JIT)
def _run_group(first, params, q_diag, r_diag, x0, p0_diag, voltage, current, sample_period,
               discretization, states, covariances, status, index, speed):
    """Filters first .. first + LANES - 1 over their records, lane by lane in each step."""
    T = sample_period
    n = current.shape[1]
    keep_speed = speed.shape[0] > 0
    zoh = discretization == ZOH
    lane = np.zeros((_ROWS, LANES))  # one array: LLVM sees that the rows do not overlap
    alive = np.ones(LANES, dtype=np.bool_)
    record = np.empty(LANES, dtype=np.int64)
    for l in range(LANES):
        f = first + l
        record[l] = f % current.shape[0]  # a single record is shared
        constants = filter_constants(params[f], T)
        for i in range(N_CONSTANTS):
            lane[_CONST + i, l] = constants[i]
        for i in range(N_STATES):
            lane[_Q + i, l] = q_diag[f, i]
        lane[_R, l] = r_diag[f, 0]
        lane[_R + 1, l] = r_diag[f, 1]
    _restart(lane, 0, LANES, first, x0, p0_diag)
    n_alive = LANES
    for k in range(n):
        for l in range(LANES):
            if k > 0:
                lane[_U, l] = voltage[record[l], k - 1, 0]
                lane[_U + 1, l] = voltage[record[l], k - 1, 1]
            lane[_Y, l] = current[record[l], k, 0]
            lane[_Y + 1, l] = current[record[l], k, 1]
        if k == 0:  # the given x, P corrected with current 0
            for l in range(LANES):
                x, p, _, _, r = _load(lane, l)
                x, p, _, ok = correction(x, p, lane[_Y, l], lane[_Y + 1, l], r)
                _store(lane, l, x, p, step_status(x, p, ok))
        elif zoh:
            series = True
            for l in range(LANES):  # vector
                series &= zoh_in_series_range(lane[4, l], _constants(lane, l), T)
            if series:
                for l in range(LANES):  # vector
                    _step(lane, l, T, _MODEL_ZOH_SERIES)
            else:
                for l in range(LANES):  # scalar: the closed forms call sin, cos, expm1
                    _step(lane, l, T, _MODEL_ZOH)
        else:
            for l in range(LANES):  # vector
                _step(lane, l, T, _MODEL_EULER)
        failed = 0
        for l in range(LANES):
            if alive[l] and lane[_CODE, l] != OK:
                failed += 1
        if failed > 0:
            for l in range(LANES):
                if alive[l] and lane[_CODE, l] != OK:
                    _finish(lane, l, first + l, int(lane[_CODE, l]), k, states, covariances, status,
                            index)
                    alive[l] = False
                    n_alive -= 1
                    _restart(lane, l, l + 1, first, x0, p0_diag)  # finite numbers, ignored
        if keep_speed:
            for l in range(LANES):
                speed[first + l, k] = lane[4, l] if alive[l] else np.nan
        if n_alive == 0:
            if keep_speed:
                for l in range(LANES):
                    for j in range(k + 1, n):
                        speed[first + l, j] = np.nan
            break
    for l in range(LANES):
        if alive[l]:
            _finish(lane, l, first + l, OK, -1, states, covariances, status, index)


@njit(cache=True, error_model="numpy")
def _restart(state, start, stop, first, x0, p0_diag):
    """Lanes start .. stop - 1 from their filters' initial state and covariance."""
    for l in range(start, stop):
        for i in range(N_STATES):
            state[_X + i, l] = x0[first + l, i]
        for i in range(15):
            state[_P + i, l] = 0.0
        for i in range(N_STATES):
            state[_P + _TRI[i][i], l] = p0_diag[first + l, i]


@njit(cache=True, error_model="numpy")
def _finish(state, l, f, code, k, states, covariances, status, index):
    """Filter f's result from lane l."""
    status[f] = code
    index[f] = k
    for i in range(N_STATES):
        states[f, i] = state[_X + i, l]
        for j in range(N_STATES):
            covariances[f, i, j] = state[_P + _TRI[i][j], l]


@njit(parallel=True, cache=True, error_model="numpy")
def run_lanes(n_groups, params, q_diag, r_diag, x0, p0_diag, voltage, current, sample_period,
              discretization, states, covariances, status, index, speed):
    """Filters 0 .. n_groups * LANES - 1 of the batch, a group of LANES per task.

    Same arguments as ``batch._run_batch`` (the outputs are written for these
    filters only).
    """
    for g in prange(n_groups):
        _run_group(g * LANES, params, q_diag, r_diag, x0, p0_diag, voltage, current,
                   sample_period, discretization, states, covariances, status, index, speed)
