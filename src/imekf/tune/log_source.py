"""A log with measured speed as the source of truth: split, score a generation, validate."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imekf.errors import InputDataError, ParameterError
from imekf.estimators.batch import run_ekf_batch
from imekf.estimators.batch_lanes import LANES
from imekf.estimators.ekf import EkfConfig, run_ekf
from imekf.motor.parameters import MotorParameters
from imekf.tune.objective import Objective
from imekf.tune.space import SearchSpace

#: Share of the log the candidates are tuned on (the first part); the rest is held out.
DEFAULT_TUNE_FRACTION = 0.7
#: Share of each part skipped before scoring: the filter's convergence from its
#: initial state (the same 10 % ``imekf estimate`` skips in its summary).
DEFAULT_SKIP_FRACTION = 0.1
#: 95 % point of the chi-square distribution with 2 degrees of freedom (-2 ln 0.05).
NIS_95 = 5.991464547107979
#: Fewest rows of each part: below this a part says nothing about Q.
MIN_PART_ROWS = 100


@dataclass(frozen=True)
class LogSource:
    """The data of a log tuning: arrays, the filter's motor and the split.

    Parameters
    ----------
    motor : MotorParameters
        The filter's model of the motor.
    voltage, current : ndarray, shape (n, 2)
        Alpha-beta voltage (V, applied over [t_k, t_k+1)) and current (A) of the log.
    measured_speed_rpm : ndarray, shape (n,)
        The log's measured mechanical speed, rpm.
    sample_period : float
        s.
    tune_fraction : float
        Share of the rows (from the start) the candidates are scored on.
    skip_fraction : float
        Share of each part skipped before scoring (filter convergence).
    source : str
        The log's name, for messages.
    """

    motor: MotorParameters
    voltage: np.ndarray
    current: np.ndarray
    measured_speed_rpm: np.ndarray
    sample_period: float
    tune_fraction: float = DEFAULT_TUNE_FRACTION
    skip_fraction: float = DEFAULT_SKIP_FRACTION
    source: str = "log"

    def __post_init__(self) -> None:
        if not 0.0 < self.tune_fraction < 1.0:
            raise ParameterError(f"tune fraction must be between 0 and 1, got "
                                 f"{self.tune_fraction!r}")
        if not 0.0 <= self.skip_fraction < 1.0:
            raise ParameterError(f"skip fraction must be in [0, 1), got {self.skip_fraction!r}")
        for name in ("voltage", "current", "measured_speed_rpm"):
            object.__setattr__(self, name, np.ascontiguousarray(getattr(self, name), float))
        n = len(self.current)
        tuned, held = self.split, n - self.split
        if min(tuned, held) * (1.0 - self.skip_fraction) < MIN_PART_ROWS:
            raise InputDataError(
                f"{self.source}: {n} rows are too few to tune on {tuned} rows (tune fraction "
                f"{self.tune_fraction:g}, --tune-fraction) and validate on the other {held} "
                f"(each part needs at least {MIN_PART_ROWS} scored rows)")

    @property
    def n_rows(self) -> int:
        """Rows of the log."""
        return len(self.current)

    @property
    def split(self) -> int:
        """First row of the held-out part."""
        return int(round(self.tune_fraction * self.n_rows))

    def _scored(self, start: int, stop: int) -> slice:
        return slice(start + int(np.ceil(self.skip_fraction * (stop - start))), stop)

    @property
    def tuning_rows(self) -> slice:
        """Rows of the tuning part that are scored."""
        return self._scored(0, self.split)

    @property
    def validation_rows(self) -> slice:
        """Rows of the held-out part that are scored."""
        return self._scored(self.split, self.n_rows)

    def space(self, base: EkfConfig | None = None, **box) -> SearchSpace:
        """The search space around ``base`` (default EKF settings) at the log's period."""
        base = EkfConfig() if base is None else base
        return SearchSpace(base=base, sample_period=self.sample_period, **box)

    def score(self, offsets, space: SearchSpace, objective: Objective,
              lanes: bool = True) -> np.ndarray:
        """Objective of each candidate over the tuning part: one batch of filters, or
        one filter after the other.

        Parameters
        ----------
        offsets : array_like, shape (N, 7)
            Candidates, decades from the space's base (:class:`SearchSpace`).
        lanes : bool
            Run the candidates as one batch of filters in SIMD lanes on every core
            (:func:`~imekf.estimators.batch.run_ekf_batch`; default); False: each alone
            through :func:`~imekf.estimators.ekf.run_ekf`, the loop :meth:`evaluate`
            runs too (about 3 times slower on 2 cores, with nothing more to compile).
            The scores are the same to rounding.

        Returns
        -------
        ndarray, shape (N,)
            Objective values (rpm); a diverged filter scores the penalty.
        """
        offsets = np.atleast_2d(np.asarray(offsets, dtype=float))
        rows = self.tuning_rows
        if not lanes:
            speed = np.stack([self._speed_rpm(space.config(candidate))[rows]
                              for candidate in offsets])
            return objective.score(speed - self.measured_speed_rpm[rows])
        wanted = len(offsets)
        short = -wanted % LANES  # copies of the last: every filter in the SIMD lanes, so
        if short:                # the batch's per-filter loop is never compiled for tune
            offsets = np.concatenate([offsets, np.repeat(offsets[-1:], short, axis=0)])
        q, r, p0 = space.filter_arrays(offsets)
        stop = self.split
        result = run_ekf_batch(self.motor, self.voltage[:stop], self.current[:stop],
                               space.config(np.zeros(space.dimension)),
                               process_noise=q, measurement_noise=r, initial_covariance=p0,
                               keep_speed=True)
        error = (self.motor.rpm_from_electrical(result.speed[:wanted, rows])
                 - self.measured_speed_rpm[rows])
        return objective.score(error)

    def _speed_rpm(self, config: EkfConfig) -> np.ndarray:
        """The speed estimate of one filter over the tuning part, rpm, shape (split,);
        NaN from the sample it diverged at on, as in the batch's trace."""
        from imekf.errors import DivergenceError

        stop = self.split
        try:
            return run_ekf(self.motor, self.voltage[:stop], self.current[:stop],
                           config).speed_rpm
        except DivergenceError as exc:
            speed = np.zeros(stop)
            speed[max(exc.sample_index, 0):] = np.nan
            return speed

    def evaluate(self, config: EkfConfig, objective: Objective) -> list[dict]:
        """Scores of one setting on the tuning and the held-out part (one filter run).

        The filter runs over the whole log (the held-out part starts from the state
        the tuning part left, as on a running drive); each part is scored on its own
        rows after its skip.

        Returns
        -------
        list of dict
            One per part: ``part``, ``from_s``, ``to_s``, ``objective``,
            ``speed_rms_rpm``, ``speed_max_rpm``, ``speed_mean_rpm``, ``mean_nis``,
            ``nis_above_95_share``, ``log_likelihood_per_sample``, ``status``.
        """
        from imekf.errors import DivergenceError

        try:
            result = run_ekf(self.motor, self.voltage, self.current,
                             config.with_changes(sample_period=self.sample_period))
        except DivergenceError as exc:
            return [{"part": part, "status": f"diverged: {exc}"}
                    for part in ("tuning", "validation")]
        rows = []
        for part, scored in (("tuning", self.tuning_rows), ("validation", self.validation_rows)):
            error = result.speed_rpm[scored] - self.measured_speed_rpm[scored]
            nis = result.nis[scored]
            rows.append({
                "part": part,
                "from_s": scored.start * self.sample_period,
                "to_s": scored.stop * self.sample_period,
                "objective": float(objective.score(error)[0]),
                "speed_rms_rpm": float(np.sqrt(np.mean(error**2))),
                "speed_max_rpm": float(np.max(np.abs(error))),
                "speed_mean_rpm": float(np.mean(error)),
                "mean_nis": float(np.mean(nis)),
                "nis_above_95_share": float(np.mean(nis > NIS_95)),
                "log_likelihood_per_sample": float(np.mean(result.log_likelihood[scored])),
                "status": "ok",
            })
        return rows
