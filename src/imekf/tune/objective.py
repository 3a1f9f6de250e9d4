"""Named objectives of ``imekf tune`` and the penalty for a diverging candidate."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imekf.errors import ParameterError

#: The named objectives. On a log: the speed error against the log's measured speed
#: (mechanical rpm) over the scored rows. On scenarios: estimated minus true speed,
#: the RMS the mean of the start-up and the steady window's RMS, the max the larger
#: of their maxima (``imekf.metrics.drive.drive_metrics``), averaged over the
#: scenarios; ``flux_angle_rms`` (scenarios only) the RMS flux angle error, steady
#: window, degrees.
OBJECTIVES = {
    "speed_rms": "RMS of the speed error, rpm",
    "speed_max": "largest absolute speed error, rpm",
    "weighted": "w_rms * RMS + w_max * max of the speed error, rpm (--weights W_RMS,W_MAX)",
    "flux_angle_rms": "RMS of the flux angle error, deg (scenarios only: needs the true flux)",
}
#: The closed-loop metrics the scenario objectives are made of.
SCENARIO_METRICS = ("speed_error_rms_rpm_startup", "speed_error_rms_rpm_steady",
                    "speed_error_max_rpm_startup", "speed_error_max_rpm_steady",
                    "speed_error_mean_rpm_steady", "flux_angle_error_deg")
#: Default weights (RMS, max) of the ``weighted`` objective: the max is a few times the
#: RMS on a working filter, 0.1 lets it break ties without dominating.
DEFAULT_WEIGHTS = (1.0, 0.1)
#: Objective of a candidate whose filter diverged (rpm): far above any filter that
#: runs through (a lost filter is off by thousands of rpm at most); a filter that
#: fails earlier scores worse (up to twice this), so the optimiser moves away from it.
DIVERGENCE_PENALTY_RPM = 1.0e5


@dataclass(frozen=True)
class Objective:
    """What a candidate is scored on (smaller is better).

    Parameters
    ----------
    name : str
        One of :data:`OBJECTIVES`.
    weights : tuple of 2 float
        (w_rms, w_max) of the ``weighted`` objective, non-negative, not both zero.
    """

    name: str = "speed_rms"
    weights: tuple[float, float] = DEFAULT_WEIGHTS

    def __post_init__(self) -> None:
        if self.name not in OBJECTIVES:
            raise ParameterError(f"unknown objective {self.name!r}; choose one of "
                                 + ", ".join(OBJECTIVES))
        w = tuple(float(v) for v in self.weights)
        if len(w) != 2 or not all(np.isfinite(v) and v >= 0 for v in w) or sum(w) == 0:
            raise ParameterError(f"objective weights must be two non-negative numbers, not "
                                 f"both zero, got {self.weights!r}")
        object.__setattr__(self, "weights", w)

    @property
    def unit(self) -> str:
        """Unit of the objective's value."""
        return "deg" if self.name == "flux_angle_rms" else "rpm"

    def from_metrics(self, metrics: dict) -> float:
        """Objective of one closed-loop run from its metrics (:data:`SCENARIO_METRICS`)."""
        if self.name == "flux_angle_rms":
            return float(metrics["flux_angle_error_deg"])
        rms = 0.5 * (metrics["speed_error_rms_rpm_startup"]
                     + metrics["speed_error_rms_rpm_steady"])
        peak = max(metrics["speed_error_max_rpm_startup"],
                   metrics["speed_error_max_rpm_steady"])
        if self.name == "speed_rms":
            return float(rms)
        if self.name == "speed_max":
            return float(peak)
        return float(self.weights[0] * rms + self.weights[1] * peak)

    def describe(self) -> str:
        """One line for reports."""
        if self.name == "weighted":
            return (f"weighted: {self.weights[0]:g} x speed RMS + {self.weights[1]:g} x "
                    "speed max, rpm")
        return f"{self.name}: {OBJECTIVES[self.name]}"

    def score(self, error_rpm: np.ndarray) -> np.ndarray:
        """Objective of each row of speed errors, shape (N, n) -> (N,).

        Rows holding a non-finite error score :data:`DIVERGENCE_PENALTY_RPM` or more
        (:func:`penalised`).
        """
        if self.name == "flux_angle_rms":
            raise ParameterError("objective flux_angle_rms needs the true flux angle, which "
                                 "a log does not have: tune on scenarios (--scenarios)")
        error = np.atleast_2d(np.asarray(error_rpm, dtype=float))
        finite = np.isfinite(error).all(axis=1)
        safe = np.where(np.isfinite(error), error, 0.0)
        rms = np.sqrt(np.mean(safe**2, axis=1))
        peak = np.max(np.abs(safe), axis=1)
        if self.name == "speed_rms":
            value = rms
        elif self.name == "speed_max":
            value = peak
        else:
            value = self.weights[0] * rms + self.weights[1] * peak
        unfinished = 1.0 - np.mean(np.isfinite(error), axis=1)
        return np.where(finite, np.minimum(value, DIVERGENCE_PENALTY_RPM),
                        penalised(unfinished))


def penalised(unfinished_share) -> np.ndarray:
    """Objective of a diverged filter that left ``unfinished_share`` of the rows unrun."""
    return DIVERGENCE_PENALTY_RPM * (1.0 + np.asarray(unfinished_share, dtype=float))
