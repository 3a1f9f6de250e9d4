"""``imekf tune``: Q, R and P0 found from data, validated on data the search did not see.

Source of truth: a log with measured speed (:class:`~imekf.tune.log_source.LogSource`).
The first part (70 % by default) scores the candidates, a generation as one batch
of filters; the rest is held out and scores the defaults and the tuned settings
side by side (:func:`tune_log`). See docs/tune.md.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from imekf.estimators.ekf import EkfConfig
from imekf.tune.log_source import DEFAULT_SKIP_FRACTION, DEFAULT_TUNE_FRACTION, LogSource
from imekf.tune.objective import DEFAULT_WEIGHTS, DIVERGENCE_PENALTY_RPM, OBJECTIVES, Objective
from imekf.tune.optimize import (
    DEFAULT_BUDGET,
    DEFAULT_POPULATION,
    DEFAULT_SEED,
    DEFAULT_SIGMA_DECADES,
    TuneRun,
    check_search,
    search,
)
from imekf.tune.scenario_source import ScenarioSource
from imekf.tune.space import COORDINATES, UNITS, SearchSpace

__all__ = [
    "COORDINATES", "DEFAULT_BUDGET", "DEFAULT_POPULATION", "DEFAULT_SEED",
    "DEFAULT_SIGMA_DECADES", "DEFAULT_SKIP_FRACTION", "DEFAULT_TUNE_FRACTION",
    "DEFAULT_WEIGHTS", "DIVERGENCE_PENALTY_RPM", "OBJECTIVES", "UNITS", "LogSource",
    "ScenarioSource",
    "Objective", "SearchSpace", "TuneOutcome", "TuneRun", "check_search", "consistent_scale",
    "scaled", "search", "tune_log", "tune_scenarios",
]


@dataclass(frozen=True)
class TuneOutcome:
    """A finished (or interrupted) tuning with its validation.

    Attributes
    ----------
    run : TuneRun
        The search (history, best candidate, why it stopped).
    space : SearchSpace
        The box the candidates came from.
    objective : Objective
    default_config, tuned_config : EkfConfig
        The settings compared (per-step Q at the log's sample period).
    validation : list of dict
        Rows of the validation table: ``setting`` (default / tuned) x ``part``
        (tuning / validation), with speed errors, mean NIS and log-likelihood.
    nis_scale : float
        Factor Q, R and P0 of the best candidate were multiplied by together so that
        the mean NIS on the tuning part is 2 (:func:`consistent_scale`); 1 if not scaled.
    """

    run: TuneRun
    space: SearchSpace
    objective: Objective
    default_config: EkfConfig
    tuned_config: EkfConfig
    validation: list[dict] = field(repr=False)
    nis_scale: float = 1.0

    def row(self, setting: str, part: str = "validation") -> dict:
        """One row of the validation table."""
        return next(r for r in self.validation if r["setting"] == setting and r["part"] == part)

    @property
    def space_units(self) -> dict[str, str]:
        """Unit of each tuned coordinate."""
        return dict(UNITS)

    @property
    def per_second(self) -> dict[str, float]:
        """The tuned values in the tuned units (Q per second)."""
        values = self.space.values(self.run.best_offsets) * self.nis_scale
        return dict(zip(COORDINATES, values, strict=True))


def scaled(config: EkfConfig, factor: float) -> EkfConfig:
    """``config`` with Q, R and P0 all multiplied by ``factor``.

    The EKF's gain depends on Q, R and P0 only through their ratios: with all three
    scaled by c, every predicted and updated covariance is scaled by c, the gain
    P~ H^T (H P~ H^T + R)^-1 is unchanged and so are the estimates (to rounding);
    the innovation covariance S scales by c, the NIS by 1/c.
    """
    return config.with_changes(
        process_noise_current_density=config.process_noise_current_density * factor,
        process_noise_flux_density=config.process_noise_flux_density * factor,
        process_noise_speed_density=config.process_noise_speed_density * factor,
        measurement_noise=config.measurement_noise * factor,
        initial_covariance=tuple(v * factor for v in config.initial_covariance))


def consistent_scale(source: LogSource, config: EkfConfig) -> float:
    """The common factor of Q, R and P0 that puts the mean NIS on the tuning part at 2.

    A speed objective cannot see the absolute size of Q, R and P0 (:func:`scaled`),
    only their ratios; this fixes the size from the innovations, so that the written
    filter is consistent (mean NIS = its 2 degrees of freedom) on the data it was
    tuned on, with the same estimates.
    """
    from imekf.estimators.ekf import run_ekf

    stop = source.split
    result = run_ekf(source.motor, source.voltage[:stop], source.current[:stop], config)
    return float(np.mean(result.nis[source.tuning_rows])) / 2.0


def tune_log(source: LogSource, objective: Objective | None = None, *,
             base: EkfConfig | None = None, budget: int = DEFAULT_BUDGET,
             population: int = DEFAULT_POPULATION, time_limit: float | None = None,
             seed: int = DEFAULT_SEED, sigma: float = DEFAULT_SIGMA_DECADES,
             progress: Callable[[dict], None] | None = None, nis_scaling: bool = True,
             lanes: bool | Callable[[], bool] = True, **box) -> TuneOutcome:
    """Tune Q, R and P0 on the first part of a log, validate on the rest.

    Parameters
    ----------
    source : LogSource
        The log, the filter's motor and the split.
    objective : Objective, optional
        Default: speed RMS.
    base : EkfConfig, optional
        The settings the search starts from and the tuned ones are compared with
        (default :class:`EkfConfig`).
    budget, population, time_limit, seed, sigma, progress
        As :func:`~imekf.tune.optimize.search`.
    nis_scaling : bool
        Scale the best candidate's Q, R and P0 together so that the mean NIS on the
        tuning part is 2 (:func:`consistent_scale`; the estimates do not change).
    lanes : bool or callable
        Score each generation as one batch of filters in SIMD lanes (default), or each
        candidate alone (:meth:`LogSource.score`); a callable is asked before each
        generation (``imekf tune`` uses the lanes once they are compiled).
    **box
        ``decades_noise``, ``decades_p0`` of :class:`SearchSpace`.

    Returns
    -------
    TuneOutcome
    """
    objective = Objective() if objective is None else objective
    space = source.space(base, **box)

    def score(offsets) -> np.ndarray:
        return source.score(offsets, space, objective,
                            lanes=bool(lanes() if callable(lanes) else lanes))

    run = search(score, space, budget=budget,
                 population=population, time_limit=time_limit, seed=seed, sigma=sigma,
                 progress=progress)
    default_config = space.config(np.zeros(space.dimension))
    tuned_config = space.config(run.best_offsets)
    factor = consistent_scale(source, tuned_config) if nis_scaling else 1.0
    tuned_config = scaled(tuned_config, factor)
    rows = []
    for setting, config in (("default", default_config), ("tuned", tuned_config)):
        for row in source.evaluate(config, objective):
            rows.append({"setting": setting, **row})
    return TuneOutcome(run=run, space=space, objective=objective,
                       default_config=default_config, tuned_config=tuned_config,
                       validation=rows, nis_scale=factor)


def tune_scenarios(source: ScenarioSource, objective: Objective | None = None, *,
                   base: EkfConfig | None = None, budget: int = DEFAULT_BUDGET,
                   population: int = DEFAULT_POPULATION, time_limit: float | None = None,
                   seed: int = DEFAULT_SEED, sigma: float = DEFAULT_SIGMA_DECADES,
                   progress: Callable[[dict], None] | None = None, nis_scaling: bool = True,
                   **box) -> TuneOutcome:
    """Tune Q, R and P0 on closed-loop scenarios, validate on held-out ones.

    As :func:`tune_log`, with a
    :class:`~imekf.tune.scenario_source.ScenarioSource`: each candidate runs every
    tuning scenario in closed loop (through the sweep engine); the validation table
    has a row per scenario and setting (``default``: each scenario's own EKF
    settings). The NIS scaling uses the filter's NIS over the tuning runs' data.
    """
    objective = Objective() if objective is None else objective
    space = source.space(base, **box)
    run = search(lambda x: source.score(x, space, objective), space, budget=budget,
                 population=population, time_limit=time_limit, seed=seed, sigma=sigma,
                 progress=progress)
    default_config = space.config(np.zeros(space.dimension))
    tuned_config = space.config(run.best_offsets)
    factor = 1.0
    if nis_scaling:
        nis = source.nis_of(tuned_config)
        factor = nis / 2.0 if np.isfinite(nis) and nis > 0 else 1.0
    tuned_config = scaled(tuned_config, factor)
    rows = []
    for part in ("tuning", "validation"):
        for setting, config in (("default", None), ("tuned", tuned_config)):
            rows += [{"setting": setting, **r} for r in source.evaluate(config, objective, part)]
    return TuneOutcome(run=run, space=space, objective=objective,
                       default_config=default_config, tuned_config=tuned_config,
                       validation=rows, nis_scale=factor)
