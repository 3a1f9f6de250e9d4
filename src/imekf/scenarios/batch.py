"""Many closed-loop runs at once, on every core (for sweeps, tuning, comparisons).

The compiled drive loop releases the GIL (``nogil``), so plain threads run
simulations truly in parallel; each run's Python set-up and result assembly are
short next to its loop.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed

from imekf.scenarios.scenario import Scenario, run_scenario
from imekf.simulation.drive import DriveResult


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def run_scenarios(scenarios: Sequence[Scenario], workers: int | None = None,
                  progress: Callable[[float], None] | None = None,
                  raise_on_divergence: bool = False,
                  c_estimators: Sequence[Callable | None] | None = None) -> list[DriveResult]:
    """Run scenarios in parallel threads; results in the order given.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The runs (for a sweep: one scenario with ``with_drive(...)`` variations).
    workers : int, optional
        Threads; one per available core by default.
    progress : callable, optional
        Called with the fraction of runs finished.
    raise_on_divergence : bool
        As in :func:`run_scenario`; false by default so that a sweep survives a
        diverging member (its result carries ``diverged_at``).
    c_estimators : sequence, optional
        Per run, None or the exported C as its estimator (``c_estimator`` of
        :func:`run_scenario`).
    """
    workers = default_workers() if workers is None else max(1, int(workers))
    if not scenarios:
        return []
    # compile (or load from the cache) once before the threads start
    results: list[DriveResult | None] = [None] * len(scenarios)
    c_estimators = [None] * len(scenarios) if c_estimators is None else list(c_estimators)
    results[0] = run_scenario(scenarios[0], raise_on_divergence=raise_on_divergence,
                              c_estimator=c_estimators[0])
    done = 1
    if progress is not None:
        progress(done / len(scenarios))
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(run_scenario, s, None, raise_on_divergence, c_estimators[k]): k
                   for k, s in enumerate(scenarios) if k > 0}
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            done += 1
            if progress is not None:
                progress(done / len(scenarios))
    return results  # type: ignore[return-value]

