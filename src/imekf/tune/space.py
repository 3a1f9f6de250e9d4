"""The search space of ``imekf tune``: log-scaled diagonal Q, R and P0.

A candidate is a vector of base-10 exponent offsets (decades) from the
default settings of :class:`~imekf.estimators.ekf.EkfConfig`, one per tuned
quantity:

====================  =================  ======================================
coordinate            unit               EKF entry
====================  =================  ======================================
``q_current``         A^2/s              Q[0,0] = Q[1,1] = q_current * T
``q_flux``            Wb^2/s             Q[2,2] = Q[3,3] = q_flux * T
``q_speed``           (rad/s)^2/s        Q[4,4] = q_speed * T (electrical rad/s)
``r_current``         A^2                R[0,0] = R[1,1] (per sample: a variance)
``p0_current``        A^2                P0[0,0] = P0[1,1]
``p0_flux``           Wb^2               P0[2,2] = P0[3,3]
``p0_speed``          (rad/s)^2          P0[4,4]
====================  =================  ======================================

The process noise is tuned **per second** (a spectral density: the variance a
random walk gains per second), the EKF's Q is **per step**: Q_step = q * T for
the sample period T of the data. A density found at 10 kHz therefore means the
same at 5 kHz (Q_step doubles with T); the EKF TOML written by ``imekf tune``
holds the per-step values of the data's period (and says so). The measurement
noise R and the initial covariance P0 are variances, not rates.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from imekf.errors import ParameterError
from imekf.estimators.ekf import EkfConfig

#: Names of the tuned coordinates, in order.
COORDINATES = ("q_current", "q_flux", "q_speed", "r_current", "p0_current", "p0_flux",
               "p0_speed")
#: Units of each coordinate (per second for the process noise).
UNITS = {"q_current": "A^2/s", "q_flux": "Wb^2/s", "q_speed": "(rad/s)^2/s",
         "r_current": "A^2", "p0_current": "A^2", "p0_flux": "Wb^2", "p0_speed": "(rad/s)^2"}
#: Default half-width of the search box for Q and R, decades each side of the default.
#: Three decades: the hand-chosen defaults are order-of-magnitude choices
#: (docs/estimator.md), a factor of 1000 either way covers every plausible value and
#: keeps the filter away from numerically singular covariances.
DEFAULT_DECADES_NOISE = 3.0
#: Default half-width for P0, decades: P0 only shapes the first tens of ms (the
#: convergence from the initial state), two decades are enough.
DEFAULT_DECADES_P0 = 2.0


@dataclass(frozen=True)
class SearchSpace:
    """Box of log10 offsets around a base EKF configuration.

    Parameters
    ----------
    base : EkfConfig
        The defaults the offsets are taken from (its Q is per step at ``sample_period``).
    sample_period : float
        Sample period of the data, s (converts Q per step <-> per second).
    decades_noise : float
        Half-width of the box for Q and R, decades.
    decades_p0 : float
        Half-width of the box for P0, decades.
    """

    base: EkfConfig = field(default_factory=EkfConfig)
    sample_period: float = 1e-4
    decades_noise: float = DEFAULT_DECADES_NOISE
    decades_p0: float = DEFAULT_DECADES_P0

    def __post_init__(self) -> None:
        for name in ("sample_period", "decades_noise", "decades_p0"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ParameterError(f"SearchSpace.{name} must be positive and finite, "
                                     f"got {value!r}")

    @property
    def dimension(self) -> int:
        """Number of tuned coordinates (7)."""
        return len(COORDINATES)

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds of the offsets, decades, shape (7,)."""
        return -self._half_widths()

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds of the offsets, decades, shape (7,)."""
        return self._half_widths()

    def _half_widths(self) -> np.ndarray:
        return np.array([self.decades_noise] * 4 + [self.decades_p0] * 3)

    def base_values(self) -> np.ndarray:
        """The base settings in the tuned units (Q per second), shape (7,)."""
        c = self.base
        p0 = c.initial_covariance
        return np.array([c.process_noise_current_density, c.process_noise_flux_density,
                         c.process_noise_speed_density, c.measurement_noise, p0[0], p0[2],
                         p0[4]])

    def values(self, offsets) -> np.ndarray:
        """Physical values (tuned units) of candidate offsets, shape (N, 7) or (7,)."""
        return self.base_values() * 10.0 ** np.asarray(offsets, dtype=float)

    def filter_arrays(self, offsets) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-step Q diagonals (N, 5), R diagonals (N, 2), P0 diagonals (N, 5)."""
        v = np.atleast_2d(self.values(offsets))
        T = self.sample_period
        q = np.column_stack([v[:, 0], v[:, 0], v[:, 1], v[:, 1], v[:, 2]]) * T
        r = np.column_stack([v[:, 3], v[:, 3]])
        p0 = np.column_stack([v[:, 4], v[:, 4], v[:, 5], v[:, 5], v[:, 6]])
        return q, r, p0

    def config(self, offsets) -> EkfConfig:
        """The EKF configuration of one candidate (Q as densities, per second)."""
        v = np.atleast_2d(self.values(offsets))[0]
        return self.base.with_changes(
            sample_period=self.sample_period,
            process_noise_current_density=float(v[0]), process_noise_flux_density=float(v[1]),
            process_noise_speed_density=float(v[2]), measurement_noise=float(v[3]),
            initial_covariance=(float(v[4]), float(v[4]), float(v[5]), float(v[5]),
                                float(v[6])),
        )
