"""Many independent speed and flux EKFs at once: parameter sweeps, Monte Carlo runs.

:func:`run_ekf_batch` runs N filters, each over its own record (or all over one
shared record), each with its own motor parameters, Q and R diagonals, initial
state and covariance, in one compiled call that spreads the filters over the
CPU cores (Numba ``prange``; the thread count is Numba's, or ``threads``).
Groups of :data:`~imekf.estimators.batch_lanes.LANES` filters run side by side
in SIMD lanes (:mod:`imekf.estimators.batch_lanes`: the kernel's own step,
vectorized across filters); the filters left over run the compiled loop of
:func:`~imekf.estimators.ekf.run_ekf` (:func:`~imekf.estimators.ekf_kernel.run_rows`).
Either way a member's estimates are the numbers ``run_ekf`` gives on its data
and settings, to rounding (the lanes may fuse other multiply-adds than the
scalar loop: about 1e-12 of the speed). A member that diverges is reported in
:attr:`BatchResult.status`; the others carry on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from imekf.errors import ParameterError
from imekf.estimators import ekf_kernel as kernel
from imekf.estimators import status as status_codes
from imekf.estimators.batch_lanes import LANES, run_lanes
from imekf.estimators.ekf import EkfConfig
from imekf.estimators.filter_model import filter_constants
from imekf.motor.parameters import LM, LR, LS, N_PACKED, RR, RS, MotorParameters
from imekf.precompiled import njit, numba_ready

numba_ready()  # Numba imported (its cache folder set, every dispatcher made) for prange
import numba  # noqa: E402
from numba import prange  # noqa: E402

N_STATES = kernel.N_STATES


@dataclass(frozen=True)
class BatchResult:
    """Outcome of :func:`run_ekf_batch` (one row per filter).

    Attributes
    ----------
    state : ndarray, shape (N, 5)
        Posterior [i_sa, i_sb, psi_ra, psi_rb, omega_r] at the last sample (A, Wb,
        electrical rad/s); for a diverged filter, the values at the failing sample.
    covariance : ndarray, shape (N, 5, 5)
        Its covariance (A^2, Wb^2, (rad/s)^2 and products), same convention.
    status : ndarray of int, shape (N,)
        :data:`~imekf.estimators.status.OK` (0) or the failure code
        (:func:`~imekf.estimators.status.status_message` gives the words).
    divergence_index : ndarray of int, shape (N,)
        Sample where the filter failed, -1 if it did not.
    speed : ndarray, shape (N, n), or None
        Speed estimate at every sample, electrical rad/s (``keep_speed=True``);
        NaN from a filter's divergence index on.
    config : EkfConfig
        Sample period and discretization used (the noise settings may have been
        overridden per filter).
    """

    state: np.ndarray
    covariance: np.ndarray
    status: np.ndarray
    divergence_index: np.ndarray
    speed: np.ndarray | None
    config: EkfConfig = field(repr=False)

    @property
    def diverged(self) -> np.ndarray:
        """Boolean mask of the filters that failed, shape (N,)."""
        return self.status != status_codes.OK

    @property
    def electrical_speed(self) -> np.ndarray:
        """Final speed estimate of each filter, electrical rad/s, shape (N,)."""
        return self.state[:, 4]

    def messages(self) -> list[str]:
        """Words for each filter's status ("ok" for the ones that ran through)."""
        return ["ok" if s == status_codes.OK else status_codes.status_message(int(s))
                for s in self.status]


@njit(parallel=True, cache=True)
def _run_batch(params, q_diag, r_diag, x0, p0_diag, voltage, current, sample_period,
               discretization, states, covariances, status, index, speed):
    """Compiled core of :func:`run_ekf_batch`: filter f on its rows, in parallel.

    ``voltage`` and ``current`` have N or 1 records (one record is shared);
    ``speed`` has shape (N, n) or (0, n) (not kept).
    """
    n_filters = params.shape[0]
    n = current.shape[1]
    keep_speed = speed.shape[0] > 0
    for f in prange(n_filters):
        x = x0[f].copy()
        P = np.diag(p0_diag[f])
        Q = np.diag(q_diag[f])
        R = np.diag(r_diag[f])
        record = f % current.shape[0]  # a single record is shared
        trace = speed[f] if keep_speed else np.empty(0)
        no_rows = np.empty((0, N_STATES))
        code, k = kernel.run_rows(
            x, P, voltage[record], current[record], Q, R,
            filter_constants(params[f], sample_period), sample_period, discretization, 0, n,
            no_rows, no_rows, np.empty((0, 2)), trace,
        )
        if code != status_codes.OK and keep_speed:
            for j in range(k, n):
                trace[j] = np.nan
        status[f] = code
        index[f] = k
        for i in range(N_STATES):
            states[f, i] = x[i]
            for j in range(N_STATES):
                covariances[f, i, j] = P[i, j]


def _run_lanes_and_rest(params, q, r, x0, p0, voltage, current, sample_period,
                        discretization, states, covariances, status, index, speed, lanes):
    """Groups of LANES filters in SIMD lanes (:mod:`.batch_lanes`) if ``lanes``, the rest
    one by one."""
    n_filters = params.shape[0]
    n_groups = n_filters // LANES if lanes else 0
    if n_groups > 0:
        run_lanes(n_groups, params, q, r, x0, p0, voltage, current, sample_period,
                  discretization, states, covariances, status, index, speed)
    rest = n_groups * LANES
    if rest < n_filters:
        shared = current.shape[0] == 1
        _run_batch(params[rest:], q[rest:], r[rest:], x0[rest:], p0[rest:],
                   voltage if shared else voltage[rest:], current if shared else current[rest:],
                   sample_period, discretization, states[rest:], covariances[rest:],
                   status[rest:], index[rest:], speed[rest:] if speed.shape[0] else speed)


def _packed_motors(motors) -> np.ndarray:
    """Rows of packed motor parameters, shape (M, N_PACKED)."""
    if isinstance(motors, MotorParameters):
        return motors.pack()[np.newaxis]
    if isinstance(motors, np.ndarray):
        packed = np.array(motors, dtype=np.float64, ndmin=2)
        if packed.ndim != 2 or packed.shape[1] != N_PACKED:
            raise ParameterError(
                f"packed motor parameters must have shape (N, {N_PACKED}), got {motors.shape}"
            )
        electrical = packed[:, [RS, RR, LS, LR, LM]]
        if not (np.isfinite(packed).all() and (electrical > 0).all()
                and (packed[:, LM] < packed[:, LS]).all()
                and (packed[:, LM] <= packed[:, LR]).all()):
            raise ParameterError("packed motor parameters must be finite and positive, "
                                 "with Lm below Ls and not above Lr (see MotorParameters)")
        return packed
    if isinstance(motors, Sequence) and motors and all(
        isinstance(m, MotorParameters) for m in motors
    ):
        return np.stack([m.pack() for m in motors])
    raise ParameterError("motors must be a MotorParameters, a sequence of them, or packed "
                         f"rows of shape (N, {N_PACKED})")


def _records(name: str, values) -> np.ndarray:
    array = np.ascontiguousarray(values, dtype=np.float64)
    if array.ndim == 2:
        array = array[np.newaxis]
    if array.ndim != 3 or array.shape[2] != 2:
        raise ParameterError(f"{name} must have shape (N_filters, n, 2) or (n, 2), "
                             f"got {np.shape(values)}")
    return array


def _rows(name: str, values, width: int, positive: bool, scalar: bool = False) -> np.ndarray:
    array = np.array(values, dtype=np.float64)
    if scalar and array.ndim == 0:
        array = np.full(width, float(array))
    array = np.array(array, ndmin=2)
    if array.ndim != 2 or array.shape[1] != width:
        raise ParameterError(f"{name} must have shape ({width},) or (N, {width}), "
                             f"got {np.shape(values)}")
    if not np.isfinite(array).all() or (positive and not (array > 0).all()):
        kind = "finite and positive" if positive else "finite"
        raise ParameterError(f"{name} entries must be {kind}")
    return array


def _broadcast(name: str, array: np.ndarray, n_filters: int) -> np.ndarray:
    if array.shape[0] == n_filters:
        return np.ascontiguousarray(array)
    if array.shape[0] == 1:
        return np.ascontiguousarray(np.broadcast_to(array, (n_filters,) + array.shape[1:]))
    raise ParameterError(f"{name} has {array.shape[0]} rows, expected 1 or {n_filters}")


def run_ekf_batch(
    motors,
    stator_voltage,
    stator_current,
    config: EkfConfig | None = None,
    *,
    process_noise=None,
    measurement_noise=None,
    initial_state=None,
    initial_covariance=None,
    keep_speed: bool = False,
    threads: int | None = None,
    lanes: bool = True,
) -> BatchResult:
    """Run N independent EKFs in parallel; a diverging member is reported, not raised.

    The number of filters N is the number of rows of whichever argument has
    more than one; arguments with one row are shared by all filters.

    Parameters
    ----------
    motors : MotorParameters, sequence of MotorParameters, or ndarray
        The filters' models of the motor: one for all, one per filter, or packed
        rows of shape (N, N_PACKED) (:meth:`MotorParameters.pack`).
    stator_voltage : array_like, shape (N, n, 2) or (n, 2)
        Alpha-beta voltage, V; row k is applied over [t_k, t_k+1).
    stator_current : array_like, shape (N, n, 2) or (n, 2)
        Alpha-beta current sampled at t_k, A.
    config : EkfConfig, optional
        Sample period, discretization and the default noise settings, initial
        state and covariance.
    process_noise : array_like, shape (5,) or (N, 5), optional
        Q diagonals per step (A^2, A^2, Wb^2, Wb^2, (rad/s)^2); default from ``config``.
    measurement_noise : float or array_like, shape (2,) or (N, 2), optional
        R diagonals, A^2; default from ``config``.
    initial_state : array_like, shape (5,) or (N, 5), optional
        x0 (A, Wb, electrical rad/s); default from ``config``.
    initial_covariance : array_like, shape (5,) or (N, 5), optional
        P0 diagonals (A^2, Wb^2, (rad/s)^2); default from ``config``.
    keep_speed : bool
        Keep every filter's speed estimate at every sample (N x n floats).
    threads : int, optional
        Numba threads for this call (default: Numba's current setting).
    lanes : bool
        Run groups of :data:`~imekf.estimators.batch_lanes.LANES` filters in SIMD lanes
        (default). False runs each filter alone, as :func:`~imekf.estimators.ekf.run_ekf`
        does, bit for bit (the lanes round differently in the last bits) and slower.

    Returns
    -------
    BatchResult

    Raises
    ------
    ParameterError
        On shapes that do not fit or invalid noise and parameter values.
    """
    config = EkfConfig() if config is None else config
    params = _packed_motors(motors)
    voltage = _records("stator_voltage", stator_voltage)
    current = _records("stator_current", stator_current)
    if voltage.shape[1:] != current.shape[1:]:
        raise ParameterError(f"stator_voltage and stator_current records differ: "
                             f"{voltage.shape} and {current.shape}")
    n = current.shape[1]
    if n < 2:
        raise ParameterError(f"the EKF needs at least 2 samples, got {n}")
    q = _rows("process_noise",
              np.diag(config.process_noise) if process_noise is None else process_noise,
              N_STATES, positive=True)
    r = _rows("measurement_noise",
              np.diag(config.measurement_covariance) if measurement_noise is None
              else measurement_noise, 2, positive=True, scalar=True)
    x0 = _rows("initial_state",
               config.initial_state if initial_state is None else initial_state,
               N_STATES, positive=False)
    p0 = _rows("initial_covariance",
               config.initial_covariance if initial_covariance is None else initial_covariance,
               N_STATES, positive=True)
    counts = {a.shape[0] for a in (params, voltage, current, q, r, x0, p0)} - {1}
    if len(counts) > 1:
        raise ParameterError(f"per-filter arguments disagree on the number of filters: "
                             f"{sorted(counts)}")
    n_filters = counts.pop() if counts else 1
    params, q, r, x0, p0 = (_broadcast(name, a, n_filters) for name, a in (
        ("motors", params), ("process_noise", q), ("measurement_noise", r),
        ("initial_state", x0), ("initial_covariance", p0)))
    for name, a in (("stator_voltage", voltage), ("stator_current", current)):
        if a.shape[0] not in (1, n_filters):
            raise ParameterError(f"{name} has {a.shape[0]} records, expected 1 or {n_filters}")
    if voltage.shape[0] != current.shape[0]:  # one shared, one per filter: share neither
        voltage = _broadcast("stator_voltage", voltage, n_filters)
        current = _broadcast("stator_current", current, n_filters)

    states = np.empty((n_filters, N_STATES))
    covariances = np.empty((n_filters, N_STATES, N_STATES))
    status = np.empty(n_filters, dtype=np.int64)
    index = np.empty(n_filters, dtype=np.int64)
    speed = np.empty((n_filters if keep_speed else 0, n))
    previous = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(int(threads))
    try:
        _run_lanes_and_rest(params, q, r, x0, p0, voltage, current,
                            float(config.resolved_sample_period), config.discretization_code,
                            states, covariances, status, index, speed, lanes)
    finally:
        if threads is not None:
            numba.set_num_threads(previous)
    return BatchResult(state=states, covariance=covariances, status=status,
                       divergence_index=index, speed=speed if keep_speed else None,
                       config=config)
