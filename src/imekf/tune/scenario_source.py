"""Scenarios as the source of truth: closed-loop runs through the sweep engine, scored on
the true speed and flux; held-out scenarios validate.

Each candidate runs every tuning scenario in closed loop (its EKF drives the
vector control, so Q and R act on the whole drive, not only on the estimate);
a generation is one call of :func:`imekf.sweep.execute.run_tasks` (threads on
this machine's cores, or a Dask cluster with ``scheduler``). Runs that fail
(lost control) or diverge score the divergence penalty.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from imekf.errors import DivergenceError, ParameterError
from imekf.estimators.ekf import EkfConfig, run_ekf
from imekf.metrics.drive import drive_metrics
from imekf.scenarios.scenario import Scenario, run_scenario
from imekf.sweep.execute import run_tasks
from imekf.sweep.runs import ChunkTask
from imekf.sweep.study import FAILURE_SPEED_FRACTION
from imekf.tune.log_source import NIS_95
from imekf.tune.objective import SCENARIO_METRICS, Objective, penalised
from imekf.tune.space import SearchSpace

#: Runs per chunk of a generation: small, so that both cores stay busy to the end.
CHUNK_RUNS = 4


def _ekf_values(config: EkfConfig) -> dict:
    return {"ekf.process_noise_current_density": config.process_noise_current_density,
            "ekf.process_noise_flux_density": config.process_noise_flux_density,
            "ekf.process_noise_speed_density": config.process_noise_speed_density,
            "ekf.measurement_noise": config.measurement_noise,
            "ekf.initial_covariance": tuple(config.initial_covariance)}


@dataclass(frozen=True)
class ScenarioSource:
    """Tuning scenarios, held-out scenarios and where the runs go.

    Parameters
    ----------
    tuning, validation : sequence of Scenario
        Scored during the search / only at the end. All at one drive sample period.
    scheduler : str, optional
        Dask scheduler address (runs on this machine if None).
    workers : int, optional
        Local threads (default one per core).
    """

    tuning: tuple[Scenario, ...]
    validation: tuple[Scenario, ...]
    scheduler: str | None = None
    workers: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "tuning", tuple(self.tuning))
        object.__setattr__(self, "validation", tuple(self.validation))
        if not self.tuning or not self.validation:
            raise ParameterError("give at least one tuning and one held-out scenario")
        periods = {s.drive.sample_period for s in self.tuning + self.validation}
        if len(periods) > 1:
            raise ParameterError("the scenarios run at different sample periods ("
                                 + ", ".join(f"{p:g} s" for p in sorted(periods))
                                 + "); tune on scenarios of one period")
        names = [s.name for s in self.tuning]
        clash = sorted(set(names) & {s.name for s in self.validation})
        if clash:
            raise ParameterError(f"scenario {clash[0]} is both tuned on and held out")

    @property
    def sample_period(self) -> float:
        """The drives' sample period, s."""
        return float(self.tuning[0].drive.sample_period)

    def space(self, base: EkfConfig | None = None, **box) -> SearchSpace:
        """The search space around ``base`` at the drives' period (default: the first
        tuning scenario's EKF settings, the drive's defaults unless its file sets them)."""
        base = self.tuning[0].drive.estimator.ekf if base is None else base
        return SearchSpace(base=base, sample_period=self.sample_period, **box)

    def _tasks(self, scenarios: Sequence[Scenario], configs: Sequence[EkfConfig]):
        tasks = []
        for j, scenario in enumerate(scenarios):
            tolerance = FAILURE_SPEED_FRACTION * scenario.motor.rated.speed
            runs = [{"run": j * len(configs) + k, "draw": 0, **_ekf_values(c)}
                    for k, c in enumerate(configs)]
            for start in range(0, len(runs), CHUNK_RUNS):
                tasks.append(ChunkTask(scenario, None, SCENARIO_METRICS, tolerance,
                                       tuple(runs[start:start + CHUNK_RUNS])))
        return tasks

    def score(self, offsets, space: SearchSpace, objective: Objective) -> np.ndarray:
        """Objective of each candidate: the mean over the tuning scenarios.

        Returns
        -------
        ndarray, shape (N,)
            A run that failed or diverged scores the penalty (:func:`penalised`).
        """
        offsets = np.atleast_2d(offsets)
        configs = [space.config(x) for x in offsets]
        rows = run_tasks(self._tasks(self.tuning, configs), scheduler=self.scheduler,
                         workers=self.workers)
        values = np.array([self.row_value(row, objective) for row in rows])
        return values.reshape(len(self.tuning), len(configs)).mean(axis=0)

    @staticmethod
    def row_value(row: dict, objective: Objective) -> float:
        """Objective of one closed-loop run's metrics (penalty unless ``ok``)."""
        if row["status"] != "ok":
            return float(penalised(1.0))
        value = objective.from_metrics(row)
        return value if math.isfinite(value) else float(penalised(1.0))

    def evaluate(self, config: EkfConfig | None, objective: Objective,
                 part: str = "validation") -> list[dict]:
        """Scores of one setting on each scenario of a part (run here, in full).

        ``config`` None runs each scenario with its own EKF settings (as shipped).
        The NIS is the filter's over the run's logged data (applied voltage and ADC
        current), re-run with :func:`run_ekf` on the drive's model of the motor.
        """
        rows = []
        for scenario in (self.validation if part == "validation" else self.tuning):
            ekf = scenario.drive.estimator.ekf
            ekf = ekf if config is None else ekf.with_changes(
                **{k.removeprefix("ekf."): v for k, v in _ekf_values(config).items()})
            run = scenario.with_drive(estimator={"ekf": ekf})
            result = run_scenario(run, raise_on_divergence=False)
            row = {"part": part, "scenario": scenario.name, "from_s": 0.0,
                   "to_s": scenario.duration}
            if result.diverged:
                rows.append({**row, "status": f"diverged: {result.divergence_message}"})
                continue
            metrics = drive_metrics(result, scenario.steady_window)
            row.update({
                "objective": objective.from_metrics(metrics),
                "speed_rms_rpm": 0.5 * (metrics["speed_error_rms_rpm_startup"]
                                        + metrics["speed_error_rms_rpm_steady"]),
                "speed_max_rpm": max(metrics["speed_error_max_rpm_startup"],
                                     metrics["speed_error_max_rpm_steady"]),
                "speed_mean_rpm": metrics["speed_error_mean_rpm_steady"],
                "flux_angle_rms_deg": metrics["flux_angle_error_deg"],
                "status": "ok",
            })
            try:
                filt = run_ekf(scenario.model, result.applied_voltage, result.sampled_current,
                               ekf.with_changes(sample_period=self.sample_period))
                tail = slice(len(filt.nis) // 10, None)
                row.update(mean_nis=float(np.mean(filt.nis[tail])),
                           nis_above_95_share=float(np.mean(filt.nis[tail] > NIS_95)),
                           log_likelihood_per_sample=float(np.mean(
                               filt.log_likelihood[tail])))
            except DivergenceError:
                row.update(mean_nis=math.nan, nis_above_95_share=math.nan,
                           log_likelihood_per_sample=math.nan)
            rows.append(row)
        return rows

    def nis_of(self, config: EkfConfig) -> float:
        """Mean NIS of ``config``'s filter over the tuning scenarios' data (last 90 %)."""
        values = [r["mean_nis"] for r in self.evaluate(config, Objective(), "tuning")
                  if r["status"] == "ok"]
        return float(np.mean(values)) if values else math.nan
