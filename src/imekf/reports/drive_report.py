"""Traces and figures of a closed-loop run (from results only; its metrics:
:mod:`imekf.metrics.drive`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from imekf.estimators.registry import estimator_spec
from imekf.metrics.drive import drive_metrics
from imekf.metrics.extra_states import run_extras, truth_traces
from imekf.motor.parameters import MotorParameters
from imekf.simulation.drive import DriveConfig, DriveResult

TRACE_UNITS = {
    "t": "s",
    "speed_rpm": "rpm (true)",
    "speed_rpm_hat": "rpm (estimated)",
    "speed_reference_rpm": "rpm",
    "psi_alpha": "Wb (true)",
    "psi_beta": "Wb (true)",
    "psi_alpha_hat": "Wb (estimated)",
    "psi_beta_hat": "Wb (estimated)",
    "psi_magnitude": "Wb (true)",
    "psi_magnitude_hat": "Wb (estimated)",
    "i_alpha": "A (true)",
    "i_beta": "A (true)",
    "i_alpha_measured": "A (ADC)",
    "i_beta_measured": "A (ADC)",
    "i_d": "A (measured, controller frame)",
    "i_q": "A (measured, controller frame)",
    "i_d_reference": "A",
    "i_q_reference": "A",
    "u_alpha": "V (average applied)",
    "u_beta": "V (average applied)",
    "torque": "N m (electromagnetic, true)",
    "load_torque": "N m",
    "torque_reference": "N m (speed PI output T*)",
    "psi_reference": "Wb (psi*)",
    "p_i_alpha": "A^2 (EKF covariance diagonal)",
    "p_i_beta": "A^2 (EKF covariance diagonal)",
    "p_psi_alpha": "Wb^2 (EKF covariance diagonal)",
    "p_psi_beta": "Wb^2 (EKF covariance diagonal)",
    "p_omega": "(el. rad/s)^2 (EKF covariance diagonal)",
}
"""Columns of the traces file and their units."""


def drive_mode(config: DriveConfig, name: str | None = None) -> str:
    """What closed the loop, for titles and the terminal, from the estimator's spec:
    ``sensorless (mras)``; ``speed-sensored (ekf-rr reads the measured speed)`` for an
    estimator that needs the true speed; ``sensored (ekf estimating)`` when the
    controller runs on the true flux and speed (``drive.sensing.sensorless = false``).
    ``name``: the estimator's name when it is not the configuration's (a run's
    :attr:`~imekf.simulation.drive.DriveResult.estimator_name`, e.g. ``ekf-c``)."""
    name = config.estimator.name if name is None else name
    if not config.sensing.sensorless:
        return f"sensored ({name} estimating)"
    if estimator_spec(config.estimator.name).needs_true_speed:
        return f"speed-sensored ({name} reads the measured speed)"
    return f"sensorless ({name})"


def trace_units(result: DriveResult, plant_motor: MotorParameters | None = None
                ) -> dict[str, str]:
    """The unit of each column of :func:`drive_traces` for this run: :data:`TRACE_UNITS`,
    then each extra state of the estimator (``<ExtraState.column>_hat``) and its truth
    (``<ExtraState.column>``) where the run knows it."""
    truths = truth_traces(result, plant_motor)
    units = dict(TRACE_UNITS)
    for extra, _ in run_extras(result):
        units[f"{extra.column}_hat"] = f"{extra.unit} (estimated {extra.symbol})"
        if extra.key in truths:
            units[extra.column] = f"{extra.unit} (true {extra.symbol})"
    return units


def drive_traces(result: DriveResult, every: int = 1,
                 plant_motor: MotorParameters | None = None) -> dict[str, np.ndarray]:
    """The run as named columns (see :data:`TRACE_UNITS`), every ``every``-th row; then
    each extra state of the estimator as ``<ExtraState.column>_hat`` (its unit in the
    name: ``stator_resistance_ohm_hat``, ``load_torque_nm_hat``) with its truth beside
    it as ``<ExtraState.column>`` where the run knows it (the load; a parameter of
    ``plant_motor``, the motor that ran)."""
    s = slice(None, None, every)
    columns = {
        "t": result.time[s],
        "speed_rpm": result.speed_rpm[s],
        "speed_rpm_hat": result.estimated_speed_rpm[s],
        "speed_reference_rpm": result.speed_reference_rpm[s],
        "psi_alpha": result.rotor_flux[s, 0],
        "psi_beta": result.rotor_flux[s, 1],
        "psi_alpha_hat": result.estimated_flux[s, 0],
        "psi_beta_hat": result.estimated_flux[s, 1],
        "psi_magnitude": result.flux_magnitude[s],
        "psi_magnitude_hat": result.estimated_flux_magnitude[s],
        "i_alpha": result.stator_current[s, 0],
        "i_beta": result.stator_current[s, 1],
        "i_alpha_measured": result.sampled_current[s, 0],
        "i_beta_measured": result.sampled_current[s, 1],
        "i_d": result.current_dq[s, 0],
        "i_q": result.current_dq[s, 1],
        "i_d_reference": result.current_reference_dq[s, 0],
        "i_q_reference": result.current_reference_dq[s, 1],
        "u_alpha": result.applied_voltage[s, 0],
        "u_beta": result.applied_voltage[s, 1],
        "torque": result.torque[s],
        "load_torque": result.load_torque[s],
        "torque_reference": result.torque_reference[s],
        "psi_reference": result.flux_reference[s],
        "p_i_alpha": result.covariance_diagonal[s, 0],
        "p_i_beta": result.covariance_diagonal[s, 1],
        "p_psi_alpha": result.covariance_diagonal[s, 2],
        "p_psi_beta": result.covariance_diagonal[s, 3],
        "p_omega": result.covariance_diagonal[s, 4],
    }
    truths = truth_traces(result, plant_motor)
    for extra, values in run_extras(result):
        columns[f"{extra.column}_hat"] = values[s]
        if extra.key in truths:
            columns[extra.column] = truths[extra.key][s]
    return columns


def drive_log(result: DriveResult) -> dict[str, np.ndarray]:
    """The run as its drive's processor logs it, in ``imekf estimate``'s format
    (:func:`imekf.logs.reading.read_log`, voltage ``applied-from``): ``t`` (s), ``u_alpha``,
    ``u_beta`` (the voltage the estimator is given for [t_k, t_k+1), V), ``i_alpha``,
    ``i_beta`` (the ADC's currents at t_k, A) and ``speed_rpm`` (the rotor's speed,
    mechanical rpm, as an encoder gives it: for ``imekf tune --log``)."""
    voltage = result.estimator_voltage
    return {"t": result.time, "u_alpha": voltage[:, 0], "u_beta": voltage[:, 1],
            "i_alpha": result.sampled_current[:, 0], "i_beta": result.sampled_current[:, 1],
            "speed_rpm": result.speed_rpm}


def drive_log_quantities(result: DriveResult) -> dict[str, np.ndarray]:
    """What the drive's processor held at each period, by quantity
    (:data:`imekf.logs.log_format.QUANTITIES`; SI): those of :func:`drive_log`, the two
    sampled phase currents ``i_a``, ``i_b`` (A; i_c = -i_a - i_b), the duty cycles
    ``d_a``, ``d_b``, ``d_c`` loaded for [t_k, t_k+1) and ``u_dc`` (V).

    The duty cycles are those of the closed loop
    (:func:`imekf.inverter.reconstruction.loaded_duty_cycles`): the command of period k
    is the one the controller computed at t_k-1 (zero at k = 0), and the dead-time
    compensation, when on, takes the signs of the currents sampled at t_k-1.
    """
    from imekf.frames import inverse_clarke
    from imekf.inverter.reconstruction import loaded_duty_cycles

    config = result.config
    inverter = config.inverter
    sampled = np.column_stack(inverse_clarke(result.sampled_current[:, 0],
                                             result.sampled_current[:, 1]))
    sampled[:, 2] = -sampled[:, 0] - sampled[:, 1]
    before = np.vstack((np.zeros((1, 3)), sampled[:-1]))
    command = np.vstack((np.zeros((1, 2)), result.voltage_reference[:-1]))
    u_dc = float(inverter.dc_link_voltage)
    duty = loaded_duty_cycles(command, u_dc, inverter.overmodulation,
                              before if inverter.dead_time_compensation else None,
                              config.sample_period, inverter)
    quantities = drive_log(result)
    speed = quantities.pop("speed_rpm")
    quantities.update(i_a=sampled[:, 0], i_b=sampled[:, 1], d_a=duty[:, 0], d_b=duty[:, 1],
                      d_c=duty[:, 2], u_dc=np.full(len(result.time), u_dc), speed_rpm=speed)
    return quantities


SIMULATED_LOG_FORMATS = {
    "phase-currents": "u_alpha, u_beta (V), two phase currents i_a, i_b (A)",
    "duty": "duty cycles d_a, d_b, d_c (0 to 1) with u_dc (V), two phase currents i_a, "
            "i_b (A)",
    "dsp": "what a DSP logs: duty cycles, u_dc (V) and the two phase currents in ADC "
           "counts (unsigned, mid-scale at zero), with the [log] table that reads it",
    "per-unit": "u_alpha, u_beta, i_alpha, i_beta per unit (bases u_dc / sqrt(3) and the "
                "ADC's full scale), with the [log] table that reads it",
}
"""The log formats ``imekf simulate --log-format`` writes beside ``log.csv``."""
_COLUMNS = {"phase-currents": ("t", "u_alpha", "u_beta", "i_a", "i_b", "speed_rpm"),
            "duty": ("t", "d_a", "d_b", "d_c", "u_dc", "i_a", "i_b", "speed_rpm"),
            "dsp": ("t", "d_a", "d_b", "d_c", "u_dc", "i_a", "i_b", "speed_rpm"),
            "per-unit": ("t", "u_alpha", "u_beta", "i_alpha", "i_beta", "speed_rpm")}


def simulated_log_format(name: str, result: DriveResult):
    """The :class:`~imekf.logs.log_format.LogFormat` of a named format of
    :data:`SIMULATED_LOG_FORMATS` for this run, and the quantities it writes."""
    import math

    from imekf.logs.log_format import COUNTS, PER_UNIT, Channel, LogFormat
    from imekf.simulation.drive import calibrated_offsets

    sensing = result.config.sensing
    if name == "dsp":
        channels = {f"d_{x}": Channel(f"d_{x}", f"DUTY_{x.upper()}") for x in "abc"}
        channels["u_dc"] = Channel("u_dc", "VDC")
        if sensing.adc_bits is None:  # no quantiser: the currents as they are, A
            channels.update(i_a=Channel("i_a", "IA"), i_b=Channel("i_b", "IB"))
            bits = None
        else:
            bits = int(sensing.adc_bits)
            lsb = 2.0 * sensing.adc_full_scale / 2**bits
            for x, corr in zip("ab", calibrated_offsets(result.config), strict=True):
                channels[f"i_{x}"] = Channel(f"i_{x}", f"I{x.upper()}_ADC", lsb,
                                             2 ** (bits - 1) + corr / lsb, COUNTS)
        return LogFormat(channels=channels, adc_bits=bits), _COLUMNS[name]
    if name == "per-unit":
        u_base = float(result.config.inverter.dc_link_voltage) / math.sqrt(3.0)
        i_base = float(sensing.adc_full_scale or 1.0)
        channels = {q: Channel(q, q, u_base if q.startswith("u") else i_base, 0.0, PER_UNIT)
                    for q in ("u_alpha", "u_beta", "i_alpha", "i_beta")}
        return LogFormat(channels=channels), _COLUMNS[name]
    return LogFormat(), _COLUMNS[name]


def plot_flux_steady(result: DriveResult, path: str | Path, periods: float = 4.0,
                     with_truth: bool = False, title: str = "") -> Path:
    """Like the paper's Fig. 3 (a), (b): estimated psi_alpha and psi_beta over a few
    steady-state periods, one above the other (true values dashed if asked)."""
    from imekf.reports.plotting import legend_in_quiet_corner, plt, save_figure

    metrics_frequency = drive_metrics(result, 0.5)["electrical_frequency_hz"]
    span = periods / abs(metrics_frequency) if abs(metrics_frequency) > 0.5 else 0.1
    rows = result.time >= result.time[-1] - span
    t = result.time[rows]
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for k, (ax, name) in enumerate(zip(axes, ("alpha", "beta"), strict=True)):
        ax.plot(t, result.estimated_flux[rows, k], color="tab:blue", lw=1.3,
                label=f"estimated psi_{name} ({result.estimator_name})")
        if with_truth:
            ax.plot(t, result.rotor_flux[rows, k], color="k", lw=1.0, ls="--",
                    label=f"true psi_{name}")
        ax.set_ylabel(f"psi_r{name[0]} (Wb)")
        ax.grid(True, alpha=0.3)
        legend_in_quiet_corner(ax, headroom=0.3, ncol=2)  # a band above the waves
    axes[0].set_title(title or f"rotor flux in steady state ({metrics_frequency:.1f} Hz)",
                      wrap=True)
    axes[1].set_xlabel("time (s)")
    fig.tight_layout()
    return save_figure(fig, path, laid_out=True)


def plot_speed(result: DriveResult, path: str | Path, with_truth: bool = True,
               title: str = "", t_max: float | None = None) -> Path:
    """Like the paper's Fig. 3 (c), (d): estimated and measured (true) speed, one above
    the other, with the reference; a third panel shows the estimation error."""
    from imekf.reports.plotting import legend_in_quiet_corner, plot_trace, plt, save_figure

    rows = slice(None) if t_max is None else result.time <= t_max
    t = result.time[rows]
    fig, axes = plt.subplots(3 if with_truth else 2, 1, figsize=(8, 8 if with_truth else 5.5),
                             sharex=True)
    plot_trace(axes[0], t, result.estimated_speed_rpm[rows], color="tab:blue", lw=1.2,
               label=f"estimated ({result.estimator_name})")
    plot_trace(axes[0], t, result.speed_reference_rpm[rows], color="grey", lw=0.8, ls=":",
               label="reference")
    axes[0].set_ylabel("estimated speed (rpm)")
    plot_trace(axes[1], t, result.speed_rpm[rows], color="k", lw=1.2, label="measured (true)")
    plot_trace(axes[1], t, result.speed_reference_rpm[rows], color="grey", lw=0.8, ls=":",
               label="reference")
    axes[1].set_ylabel("measured speed (rpm)")
    if with_truth:
        plot_trace(axes[1], t, result.estimated_speed_rpm[rows], color="tab:blue", lw=0.8,
                   alpha=0.7, label=f"estimated ({result.estimator_name})")
        plot_trace(axes[2], t, result.speed_error_rpm[rows], color="tab:red", lw=0.8)
        axes[2].set_ylabel("estimated - true (rpm)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            legend_in_quiet_corner(ax)
    axes[0].set_title(title or "speed during start-up", wrap=True)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return save_figure(fig, path, laid_out=True)


def plot_overview(result: DriveResult, path: str | Path, title: str = "") -> Path:
    """Whole run: speed (true, estimated, reference), flux magnitude, torque and d-q
    currents (an estimator's extra states: :func:`plot_extra_states`)."""
    from imekf.reports.plotting import legend_in_quiet_corner, plot_trace, plt, save_figure

    t = result.time
    name = result.estimator_name
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    plot_trace(axes[0], t, result.speed_reference_rpm, color="grey", ls=":", label="reference")
    plot_trace(axes[0], t, result.speed_rpm, color="k", label="true")
    plot_trace(axes[0], t, result.estimated_speed_rpm, color="tab:blue", lw=0.8,
               label=f"estimated ({name})")
    axes[0].set_ylabel("speed (rpm)")
    plot_trace(axes[1], t, result.flux_reference, color="grey", ls=":", label="reference")
    plot_trace(axes[1], t, result.flux_magnitude, color="k", label="true |psi_r|")
    plot_trace(axes[1], t, result.estimated_flux_magnitude, color="tab:blue", lw=0.8,
               label=f"estimated |psi_r| ({name})")
    axes[1].set_ylabel("rotor flux (Wb)")
    plot_trace(axes[2], t, result.torque, color="k", lw=0.8, label="electromagnetic")
    plot_trace(axes[2], t, result.load_torque, color="tab:red", label="load")
    axes[2].set_ylabel("torque (N m)")
    plot_trace(axes[3], t, result.current_dq[:, 0], lw=0.8, label="i_d")
    plot_trace(axes[3], t, result.current_dq[:, 1], lw=0.8, label="i_q")
    plot_trace(axes[3], t, result.current_reference_dq[:, 0], ls=":", color="tab:blue",
               label="i_d*")
    plot_trace(axes[3], t, result.current_reference_dq[:, 1], ls=":", color="tab:orange",
               label="i_q*")
    axes[3].set_ylabel("current (A)")
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        legend_in_quiet_corner(ax, fontsize=8)
    if title:
        axes[0].set_title(title, wrap=True)
    fig.tight_layout()
    return save_figure(fig, path, laid_out=True)


def plot_extra_states(result: DriveResult, path: str | Path,
                      plant_motor: MotorParameters | None = None, title: str = "") -> Path:
    """A panel per extra state of the estimator (:attr:`EstimatorSpec.extras
    <imekf.estimators.registry.EstimatorSpec.extras>`): its estimate over the run and,
    where the run knows it, the truth (the load; the parameter of ``plant_motor``).

    Raises
    ------
    ValueError
        For an estimator without extra states (nothing to draw).
    """
    from imekf.reports.plotting import legend_in_quiet_corner, plot_trace, plt, save_figure

    extras = run_extras(result)
    if not extras:
        raise ValueError(f"estimator {result.config.estimator.name} has no extra states")
    truths = truth_traces(result, plant_motor)
    t = result.time
    name = result.config.estimator.name
    fig, axes = plt.subplots(len(extras), 1, figsize=(9, 1.0 + 2.6 * len(extras)),
                             sharex=True, squeeze=False)
    for ax, (extra, values) in zip(axes[:, 0], extras, strict=True):
        if extra.key in truths:
            plot_trace(ax, t, truths[extra.key], color="k", lw=1.2, ls="--",
                       label=f"true {extra.symbol}")
        plot_trace(ax, t, values, color="tab:blue", lw=0.9,
                   label=f"estimated {extra.symbol} ({name})")
        ax.set_ylabel(f"{extra.symbol} ({extra.unit})")
        ax.grid(True, alpha=0.3)
        legend_in_quiet_corner(ax, fontsize=8)
    axes[0, 0].set_title(title or f"extra states of {name}: estimated and true", wrap=True)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    return save_figure(fig, path, laid_out=True)
