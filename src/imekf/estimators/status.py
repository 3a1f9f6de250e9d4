"""Status codes of every estimator step, in one place.

A compiled step returns one of these integers instead of raising, so that it
can sit inside the compiled closed loop; :func:`status_message` turns a code
into words for the error or the report. Codes of 100 and above belong to the
simulation (:data:`imekf.simulation.drive_loop.PLANT_NOT_FINITE`).
"""

from __future__ import annotations

OK = 0
"""The step ran and its result is finite (and, for a Kalman filter, P > 0)."""
NOT_FINITE = 1
"""An entry of the state (or of the covariance) is NaN or infinite."""
NOT_POSITIVE_DEFINITE = 2
"""The covariance is no longer symmetric positive definite."""
INNOVATION_SINGULAR = 3
"""The innovation covariance S = H P H^T + R is not positive definite."""
UNKNOWN_ESTIMATOR = 4
"""The estimator code is not one of :mod:`imekf.estimators.registry`."""

_MESSAGES = {
    OK: "ok",
    NOT_FINITE: "the state estimate or covariance is not finite",
    NOT_POSITIVE_DEFINITE: "the covariance matrix is no longer positive definite",
    INNOVATION_SINGULAR: "the innovation covariance is singular",
    UNKNOWN_ESTIMATOR: "unknown estimator code (not in imekf.estimators.registry)",
}


def status_message(status: int) -> str:
    """Words for a status code returned by an estimator step."""
    return _MESSAGES.get(int(status), f"unknown status {status}")
