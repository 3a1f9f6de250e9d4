"""Reference-frame transforms of three-phase quantities.

Conventions
-----------
* Clarke transform is **amplitude invariant**: a balanced three-phase set of
  peak amplitude ``A`` maps to an alpha-beta vector of magnitude ``A``
  (not ``sqrt(3/2) * A`` as in the power-invariant form).  The zero-sequence
  component ``(a + b + c) / 3`` is discarded by :func:`clarke` and the phase
  quantities returned by :func:`inverse_clarke` have zero sum.
* The alpha axis is aligned with phase ``a``; phase ``b`` lags ``a`` by
  2*pi/3 rad (positive sequence a-b-c rotates counter-clockwise).
* Park transform rotates the stationary alpha-beta frame into a frame whose
  d axis is at the angle ``theta`` (rad) from the alpha axis, measured
  counter-clockwise.  For rotor-flux orientation ``theta`` is the rotor-flux
  angle.
* All quantities are in SI units; the transforms are linear, so they apply
  equally to voltages (V), currents (A) or flux linkages (Wb).

:func:`clarke`, :func:`inverse_clarke`, :func:`park` and :func:`inverse_park`
are compiled with numba and accept either float scalars or float64 arrays of
a common shape (element-wise).  :func:`limit_vector` is scalar only.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from imekf.errors import ParameterError
from imekf.precompiled import njit

FloatOrArray = float | npt.NDArray[np.float64]
"""A float scalar or a float64 array (element-wise operation)."""

SQRT3 = math.sqrt(3.0)


@njit(cache=True)
def clarke(a: FloatOrArray, b: FloatOrArray, c: FloatOrArray) -> tuple[FloatOrArray, FloatOrArray]:
    """Amplitude-invariant Clarke transform (abc -> alpha-beta).

    Parameters
    ----------
    a, b, c : float or ndarray
        Phase quantities (e.g. phase voltages in V or currents in A).

    Returns
    -------
    alpha, beta : float or ndarray
        Stationary-frame components in the units of the inputs.
        ``alpha = (2a - b - c) / 3`` and ``beta = (b - c) / sqrt(3)``; the
        zero-sequence component is removed.
    """
    alpha = (2.0 * a - b - c) / 3.0
    beta = (b - c) / SQRT3
    return alpha, beta


@njit(cache=True)
def inverse_clarke(
    alpha: FloatOrArray, beta: FloatOrArray
) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
    """Inverse amplitude-invariant Clarke transform (alpha-beta -> abc).

    Parameters
    ----------
    alpha, beta : float or ndarray
        Stationary-frame components (e.g. V or A).

    Returns
    -------
    a, b, c : float or ndarray
        Phase quantities with zero sum (no zero-sequence component), in the
        units of the inputs.
    """
    a = alpha
    b = -0.5 * alpha + 0.5 * SQRT3 * beta
    c = -0.5 * alpha - 0.5 * SQRT3 * beta
    return a, b, c


@njit(cache=True)
def park(
    alpha: FloatOrArray, beta: FloatOrArray, theta: FloatOrArray
) -> tuple[FloatOrArray, FloatOrArray]:
    """Park transform (stationary alpha-beta -> rotating d-q frame).

    Parameters
    ----------
    alpha, beta : float or ndarray
        Stationary-frame components (e.g. V or A).
    theta : float or ndarray
        Angle of the d axis from the alpha axis, in rad.

    Returns
    -------
    d, q : float or ndarray
        Rotating-frame components: ``d = alpha cos(theta) + beta sin(theta)``,
        ``q = -alpha sin(theta) + beta cos(theta)``.
    """
    cos_theta = np.cos(theta)
    sin_theta = np.sin(theta)
    d = alpha * cos_theta + beta * sin_theta
    q = -alpha * sin_theta + beta * cos_theta
    return d, q


@njit(cache=True)
def inverse_park(
    d: FloatOrArray, q: FloatOrArray, theta: FloatOrArray
) -> tuple[FloatOrArray, FloatOrArray]:
    """Inverse Park transform (rotating d-q -> stationary alpha-beta frame).

    Parameters
    ----------
    d, q : float or ndarray
        Rotating-frame components (e.g. V or A).
    theta : float or ndarray
        Angle of the d axis from the alpha axis, in rad.

    Returns
    -------
    alpha, beta : float or ndarray
        Stationary-frame components: ``alpha = d cos(theta) - q sin(theta)``,
        ``beta = d sin(theta) + q cos(theta)``.
    """
    cos_theta = np.cos(theta)
    sin_theta = np.sin(theta)
    alpha = d * cos_theta - q * sin_theta
    beta = d * sin_theta + q * cos_theta
    return alpha, beta


@njit(cache=True)
def limit_vector(x: float, y: float, limit: float) -> tuple[float, float]:
    """Scale a 2-vector down to a magnitude limit, keeping its direction.

    Used for current-reference limits and for the linear range of the
    space-vector modulator.  Scalar inputs only.

    Parameters
    ----------
    x, y : float
        Vector components (e.g. d-q current reference in A, or alpha-beta
        voltage in V).
    limit : float
        Largest allowed magnitude, in the units of ``x`` and ``y``; must be
        non-negative.

    Returns
    -------
    x, y : float
        The input unchanged if ``hypot(x, y) <= limit``, otherwise the vector
        with the same angle and magnitude ``limit``.

    Raises
    ------
    ParameterError
        If ``limit`` is negative or NaN.
    """
    if not limit >= 0.0:
        raise ParameterError("limit_vector: limit must be a non-negative number")
    magnitude = math.hypot(x, y)
    if magnitude <= limit:
        return 1.0 * x, 1.0 * y
    scale = limit / magnitude
    return x * scale, y * scale


def polar(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude and angle of alpha-beta vectors.

    Parameters
    ----------
    vectors : ndarray, shape (N, 2)
        Alpha and beta components (any unit, e.g. Wb for a flux).

    Returns
    -------
    magnitude : ndarray, shape (N,)
        In the unit of ``vectors``.
    angle : ndarray, shape (N,)
        Angle from the alpha axis, rad in (-pi, pi].
    """
    return (np.hypot(vectors[:, 0], vectors[:, 1]),
            np.arctan2(vectors[:, 1], vectors[:, 0]))


def angle_difference(angle: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``angle - reference`` wrapped to (-pi, pi], rad (element by element)."""
    return np.angle(np.exp(1j * (angle - reference)))
