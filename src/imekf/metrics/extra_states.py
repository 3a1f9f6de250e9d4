"""An estimator's extra states (R_s, R_r, load torque) in a closed-loop run: their truth
and how far the estimate ended from it.

Read from the estimator's descriptors (:attr:`EstimatorSpec.extras
<imekf.estimators.registry.EstimatorSpec.extras>`, each an
:class:`~imekf.estimators.registry.ExtraState`: key, symbol, unit, truth), never from
its name.
"""

from __future__ import annotations

import numpy as np

from imekf.estimators.registry import ExtraState, estimator_spec
from imekf.motor.parameters import MotorParameters
from imekf.simulation.drive import DriveResult


def run_extras(result: DriveResult) -> list[tuple[ExtraState, np.ndarray]]:
    """The run's extra states: each descriptor with its estimate, one per row (its unit),
    in the order of the estimator's declaration; empty for an estimator without any."""
    extras = estimator_spec(result.config.estimator.name).extras
    return list(zip(extras, result.extra_states.values(), strict=True))


def truth_trace(extra: ExtraState, result: DriveResult,
                plant_motor: MotorParameters | None) -> np.ndarray | None:
    """What ``extra`` estimates, one value per row of the run (its unit), or None when
    the run does not know it.

    ``truth`` ``"load_torque"`` is the run's load (N m); any other names a field of the
    plant's motor parameters (constant over the run; unknown without ``plant_motor``),
    except the magnetising inductance of a plant with a saturation curve, which is the
    curve's L_M at the run's true rotor flux (H).
    """
    if extra.truth == "load_torque":
        return np.asarray(result.load_torque, dtype=np.float64)
    if plant_motor is None or not hasattr(plant_motor, extra.truth):
        return None
    if extra.truth == "magnetizing_inductance" and plant_motor.saturation is not None:
        return np.asarray(plant_motor.saturation.inductance(result.flux_magnitude),
                          dtype=np.float64)
    return np.full(len(result.time), float(getattr(plant_motor, extra.truth)))


def truth_traces(result: DriveResult, plant_motor: MotorParameters | None
                 ) -> dict[str, np.ndarray]:
    """:func:`truth_trace` of every extra state the run knows the truth of, by key."""
    traces = {}
    for extra, _ in run_extras(result):
        truth = truth_trace(extra, result, plant_motor)
        if truth is not None:
            traces[extra.key] = truth
    return traces


def extra_states(result: DriveResult, plant_motor: MotorParameters | None,
                 window: slice, rated_torque: float | None = None) -> list[dict]:
    """Each extra state of the run's estimator: its mean over ``window`` (the final
    value), the mean of its truth there, and the error.

    Parameters
    ----------
    result : DriveResult
        The run.
    plant_motor : MotorParameters or None
        The motor that ran (the truth of a parameter; None: unknown).
    window : slice
        The rows averaged: the steady window, or the last row of a run that stopped.
    rated_torque : float, optional
        N m: a load torque's error in % of it (else in N m).

    Returns
    -------
    list of dict
        ``key``, ``symbol``, ``unit``, ``column`` (:attr:`ExtraState.column`),
        ``final`` (the estimate's mean), ``truth`` (None when unknown), ``error``
        (None when the truth is unknown) in ``error_unit``: % of rated torque for a load
        torque (N m without a rated torque), % of the true value for a parameter; and
        ``window_s``, the first and last time averaged, s.
    """
    rows = []
    time = result.time[window]
    for extra, values in run_extras(result):
        final = float(np.mean(values[window]))
        trace = truth_trace(extra, result, plant_motor)
        truth = None if trace is None else float(np.mean(trace[window]))
        if truth is None:
            error, unit = None, extra.unit
        elif extra.truth == "load_torque":
            if rated_torque:
                error, unit = 100 * (final - truth) / rated_torque, "% rated"
            else:
                error, unit = final - truth, extra.unit
        elif truth:
            error, unit = 100 * (final / truth - 1), "%"
        else:
            error, unit = final - truth, extra.unit
        rows.append({"key": extra.key, "symbol": extra.symbol, "unit": extra.unit,
                     "column": extra.column, "final": final, "truth": truth, "error": error,
                     "error_unit": unit,
                     "window_s": [float(time[0]), float(time[-1])] if len(time) else None})
    return rows
