"""The search: CMA-ES (the ``cma`` package) over log-scaled Q, R and P0, a generation a batch.

Each generation's candidates are scored together by one call of the source's
``score`` (for a log: one :func:`~imekf.estimators.batch.run_ekf_batch` of
``population`` filters on both cores). The search starts at the defaults
(offset 0) with a step of :data:`DEFAULT_SIGMA_DECADES`, inside the space's box.
It stops on the first of: the evaluation budget, the time limit (a generation
is not started if the last one's duration would overrun it), CMA-ES's own
convergence tests, or Ctrl-C (the best candidate found so far is kept).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from imekf.errors import ParameterError, Terminated
from imekf.tune.space import SearchSpace

#: Default population (candidates per generation): a multiple of the batch's 8 SIMD
#: lanes, above CMA-ES's own default for 7 coordinates (4 + 3 ln 7 = 9) so that a
#: generation fills both cores and the search is robust to the noisy objective.
DEFAULT_POPULATION = 32
#: Default evaluation budget: 50 generations of 32.
DEFAULT_BUDGET = 1600
#: Initial step of the search, decades (a factor of 10 on every setting).
DEFAULT_SIGMA_DECADES = 1.0
#: Default seed of the search's random numbers (CMA-ES needs a seed of at least 1).
DEFAULT_SEED = 1


@dataclass(frozen=True)
class TuneRun:
    """Outcome of :func:`search`.

    Attributes
    ----------
    best_offsets : ndarray, shape (7,)
        Best candidate found (decades from the base); zeros if no candidate beat the base.
    best_value : float
        Its objective.
    base_value : float
        The base (default) settings' objective on the same data.
    history : list of dict
        Per generation: ``generation``, ``evaluations``, ``elapsed_s``, ``best``
        (of the generation), ``median``, ``best_so_far``, ``sigma`` (decades).
    stop_reason : str
        ``budget``, ``time-limit``, ``interrupted`` (SIGINT), ``terminated`` (SIGTERM)
        or CMA-ES's termination names.
    evaluations : int
        Candidates scored (the base's score not counted).
    wall_seconds : float
        Time of the search, s.
    """

    best_offsets: np.ndarray
    best_value: float
    base_value: float
    history: list[dict] = field(repr=False)
    stop_reason: str
    evaluations: int
    wall_seconds: float

    @property
    def stopped_early(self) -> bool:
        """True when Ctrl-C (SIGINT) or SIGTERM ended the search."""
        return self.stop_reason in ("interrupted", "terminated")

    @property
    def improved(self) -> bool:
        """True when a candidate beat the base settings."""
        return self.best_value < self.base_value


def check_search(budget: int, population: int, time_limit: float | None, seed: int) -> None:
    """Refuse settings that cannot run (raises ParameterError naming the option)."""
    if isinstance(population, bool) or int(population) != population or population < 4:
        raise ParameterError(f"--population must be a whole number of at least 4, "
                             f"got {population!r}")
    if isinstance(budget, bool) or int(budget) != budget or budget < 1:
        raise ParameterError(f"--budget must be a positive number of evaluations, got "
                             f"{budget!r}")
    if budget < population:
        raise ParameterError(f"--budget {budget} is less than one generation (--population "
                             f"{population})")
    if time_limit is not None and not (math.isfinite(time_limit) and time_limit > 0):
        raise ParameterError(f"--time-limit must be a positive number of seconds, got "
                             f"{time_limit!r}")
    if isinstance(seed, bool) or int(seed) != seed or seed < 1:
        raise ParameterError(f"--seed must be a whole number of at least 1, got {seed!r}")


def search(
    score: Callable[[np.ndarray], np.ndarray],
    space: SearchSpace,
    *,
    budget: int = DEFAULT_BUDGET,
    population: int = DEFAULT_POPULATION,
    time_limit: float | None = None,
    seed: int = DEFAULT_SEED,
    sigma: float = DEFAULT_SIGMA_DECADES,
    progress: Callable[[dict], None] | None = None,
) -> TuneRun:
    """Minimise ``score`` over the space with CMA-ES, a generation per call.

    Parameters
    ----------
    score : callable
        Takes candidates, shape (N, 7) (decades), returns their objectives, shape (N,).
    space : SearchSpace
        Box of the offsets.
    budget : int
        Most candidates to score (whole generations: ``budget // population`` of them).
    population : int
        Candidates per generation.
    time_limit : float, optional
        Seconds; no generation is started that would, at the last one's pace, end later.
    seed : int
        Seed of CMA-ES's random numbers (at least 1): the same seed, data and settings
        give the same candidates (unless the time limit cuts the search short).
    sigma : float
        Initial step, decades.
    progress : callable, optional
        Called with each generation's history row.

    Returns
    -------
    TuneRun
    """
    import cma

    check_search(budget, population, time_limit, seed)
    started = time.perf_counter()
    zero = np.zeros(space.dimension)
    base_value = float(score(zero[np.newaxis])[0])
    best_offsets, best_value = zero.copy(), base_value
    options = {"popsize": int(population), "seed": int(seed), "verbose": -9,
               "bounds": [list(space.lower), list(space.upper)],
               "maxfevals": int(budget)}
    es = cma.CMAEvolutionStrategy(zero, float(sigma), options)
    history: list[dict] = []
    evaluations, stop_reason, last_duration = 0, "budget", 0.0
    try:
        while evaluations + population <= budget:
            elapsed = time.perf_counter() - started
            if time_limit is not None and elapsed + last_duration > time_limit:
                stop_reason = "time-limit"
                break
            if es.stop():
                stop_reason = ",".join(sorted(es.stop()))
                break
            generation_started = time.perf_counter()
            candidates = np.array(es.ask())
            values = np.asarray(score(candidates), dtype=float)
            evaluations += len(candidates)
            k = int(np.argmin(values))
            if values[k] < best_value:
                best_value, best_offsets = float(values[k]), candidates[k].copy()
            es.tell(list(candidates), list(values))
            last_duration = time.perf_counter() - generation_started
            row = {"generation": len(history) + 1, "evaluations": evaluations,
                   "elapsed_s": time.perf_counter() - started, "best": float(values[k]),
                   "median": float(np.median(values)), "best_so_far": best_value,
                   "sigma": float(es.sigma)}
            history.append(row)
            if progress is not None:
                progress(row)
    except KeyboardInterrupt as exc:
        stop_reason = "terminated" if isinstance(exc, Terminated) else "interrupted"
    return TuneRun(best_offsets=best_offsets, best_value=best_value, base_value=base_value,
                   history=history, stop_reason=stop_reason, evaluations=evaluations,
                   wall_seconds=time.perf_counter() - started)
