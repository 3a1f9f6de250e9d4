"""Reports of ``imekf identify``: parameter table with intervals, motor-file text, plots,
and the fits beside the motor file that its page is built from.

Beside ``MOTOR.toml`` identify writes ``MOTOR-KIND.png`` (a plot per test),
``MOTOR-inverter.toml`` (:func:`inverter_file_text`: the inverter's voltage error as
the drive's compensation settings, when a DC test had three or more levels),
``MOTOR-fits.json`` (:func:`fits_document`: each test's values with their intervals and
residual, the identified set, the split, the notes), ``MOTOR-fits.parquet``
(:func:`fit_traces`: each test's measured and model current) and the page ``MOTOR.html``
(:mod:`imekf.reports.html.identify_page`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from imekf.identify.circuit import CONFIDENCE, SPLIT_DESCRIPTIONS, Estimate
from imekf.identify.designed import TestFit
from imekf.identify.inverter_curve import compensation_settings
from imekf.identify.session import INVERSE_GAMMA_KEYS, Identification
from imekf.motor.motor_file import motor_to_toml

_LABELS = {
    "stator_resistance": ("R_s", 1.0, "ohm"),
    "rotor_resistance": ("R_R", 1.0, "ohm"),
    "leakage_inductance": ("L_sigma = sigma L_s", 1e3, "mH"),
    "magnetizing_inductance": ("L_M", 1e3, "mH"),
    "stator_inductance": ("L_s", 1e3, "mH"),
    "rotor_time_constant": ("tau_r", 1e3, "ms"),
    "voltage_error": ("inverter voltage error", 1.0, "V"),
    "inverter_voltage_error": ("u_0 per inverter leg", 1.0, "V"),
    "inverter_sign_current": ("i_c of its soft sign", 1.0, "A"),
    "inertia": ("J", 1.0, "kg m^2"),
    "friction": ("B", 1.0, "N m s/rad"),
}
INVERTER_KEYS = ("voltage_error", "inverter_voltage_error", "inverter_sign_current")
"""The inverter's values: reported, never flagged as poorly determined (a hard sign's
i_c is zero, its relative interval infinite)."""
PARAMETER_LABELS = _LABELS
"""Each identified quantity's symbol, the factor to the unit shown and that unit
(``"leakage_inductance": ("L_sigma = sigma L_s", 1e3, "mH")``)."""


def _line(key: str, estimate: Estimate, origin: str = "") -> str:
    label, scale, unit = _LABELS.get(key, (key, 1.0, estimate.unit))
    flag = "" if estimate.well_determined or key in INVERTER_KEYS else "  POORLY DETERMINED"
    where = f"  [{origin}]" if origin else ""
    return (f"  {label:24} {estimate.value * scale:11.5g} +- {estimate.half_width * scale:.2g} "
            f"{unit} ({100 * estimate.relative_half_width:.2g} %){where}{flag}")


def identify_report_text(result: Identification) -> str:
    """Per-test values with intervals and residual RMS, the inverse-Gamma set, the T circuit."""
    level = f"{100 * CONFIDENCE:.0f} %"
    lines = []
    for fit in result.fits:
        lines.append(f"{fit.kind} test {fit.source}: residual RMS {fit.residual_rms:.4g} A")
        lines.extend(_line(k, v) for k, v in fit.parameters.items())
        lines.extend(f"  note: {n}" for n in fit.notes)
    lines.append(f"identified, inverse-Gamma circuit ({level} intervals from the residuals)")
    for key in INVERSE_GAMMA_KEYS:
        lines.append(_line(key, result.parameters[key], result.origin[key]))
    for key in (*INVERTER_KEYS, "inertia", "friction"):
        if key in result.parameters:
            lines.append(_line(key, result.parameters[key], result.origin[key]))
    lines.extend(_saturation_lines(result))
    m = result.motor
    lines.append(f"motor file (T circuit, {result.split} split)")
    lines.append(f"  stator_resistance {m.stator_resistance:.5g} ohm, rotor_resistance "
                 f"{m.rotor_resistance:.5g} ohm, stator_inductance "
                 f"{m.stator_inductance * 1e3:.5g} mH, rotor_inductance "
                 f"{m.rotor_inductance * 1e3:.5g} mH, magnetizing_inductance "
                 f"{m.magnetizing_inductance * 1e3:.5g} mH")
    lines.append(f"  pole_pairs {m.pole_pairs}, inertia {m.inertia:.5g} kg m^2, friction "
                 f"{m.friction:.5g} N m s/rad; nameplate: "
                 f"{'copied' if m.has_nameplate else 'none (imekf motor skips the check)'}")
    lines.extend(n if n.startswith("WARNING") else f"note: {n}" for n in result.notes)
    poor = result.poorly_determined
    if poor:
        lines.append(f"WARNING: poorly determined (interval wider than 10 %): {', '.join(poor)}"
                     "; the logs do not pin them down, the values are not precise")
    return "\n".join(lines)


def _saturation_lines(result: Identification) -> list[str]:
    """The magnetising points and the curve through them (none without several no-load
    runs)."""
    curve = result.motor.saturation
    if not result.magnetising_points or curve is None:
        return []
    lines = [f"magnetising curve, {len(result.magnetising_points)} no-load runs: L_M0 "
             f"{curve.unsaturated_inductance * 1e3:.5g} mH, beta {curve.flux_coefficient:.4g} "
             f"1/Wb, S {curve.exponent:.4g} ([motor.saturation])"]
    for p in result.magnetising_points:
        e = p.inductance
        lines.append(f"  psi_R {p.flux:.4g} Wb, i {p.current:.4g} A: L_M {e.value * 1e3:.5g} "
                     f"+- {e.half_width * 1e3:.2g} mH (curve {curve.inductance(p.flux) * 1e3:.5g}"
                     f" mH)  [{p.source}]")
    return lines


def motor_file_text(result: Identification, extra_notes: tuple[str, ...] = ()) -> str:
    """The motor file ``imekf identify`` writes, with intervals and the split as comments."""
    p = result.parameters
    header = [
        "Identified by imekf identify. The terminals determine four parameters (inverse",
        "Gamma, 95 % intervals from the residuals):",
    ]
    for key in INVERSE_GAMMA_KEYS:
        label, scale, unit = _LABELS[key]
        e = p[key]
        header.append(f"  {label:22} {e.value * scale:.6g} +- {e.half_width * scale:.2g} {unit}"
                      f" [{result.origin[key]}]")
    header.append(f"Leakage split: {result.split} ({SPLIT_DESCRIPTIONS[result.split]})")
    header.extend(_saturation_lines(result))
    header.extend(extra_notes)
    return motor_to_toml(result.motor, "\n".join(header))


def inverter_path(out: str | Path) -> Path:
    """Where the inverter's settings go: ``<out stem>-inverter.toml`` beside the motor file."""
    out = Path(out)
    return out.with_name(f"{out.stem}-inverter.toml")


INVERTER_FILE_HEADER = "# The inverter's voltage error, identified by imekf identify"
"""How :func:`inverter_file_text`'s file begins (the command knows its own file by it)."""


def inverter_file_text(result: Identification) -> str | None:
    """``MOTOR-inverter.toml``: a ``[drive.inverter]`` table of the compensation settings
    that reproduce the identified voltage error, the values, their intervals, the
    conversion to a dead time and the measured points as comments; None without a curve."""
    curve = result.inverter_curve
    if curve is None:
        return None
    source = next(f.source for f in result.fits if f.inverter_curve is curve)
    u0, ic, r = curve.voltage_error, curve.sign_current, curve.resistance
    lines = [
        f"{INVERTER_FILE_HEADER} from the DC test {source}",
        f"# ({100 * CONFIDENCE:.0f} % intervals). Each leg loses e(i) = u_0 s(i) + r_on i,",
        "# s(i) = (2/pi) atan(i / i_c) (i_c = 0: the hard sign):",
        f"#   u_0 = {u0.value:.6g} +- {u0.half_width:.2g} V (dead time and threshold voltage "
        "together)",
        f"#   i_c = {ic.value:.6g} +- {ic.half_width:.2g} A",
        f"#   r_on is in R_s = {r.value:.6g} +- {r.half_width:.2g} ohm of the motor file (at DC",
        "#   no terminal measurement tells them apart): no on-state compensation needed.",
        "# u_0 is given as a threshold voltage, right at any DC link if it is one; a dead time",
        "# gives the same u_0 at the DC link of the test: compensation_dead_time = u_0 T / u_dc",
    ]
    if curve.sample_period is not None:
        lines.append(f"# = {u0.value * curve.sample_period:.6g} V s / u_dc (T = "
                     f"{curve.sample_period:g} s, the log's sample period), with "
                     "compensation_threshold_voltage = 0.")
    lines.append(f"# Measured, along the test axis ({curve.axis[0]:+.3f}, {curve.axis[1]:+.3f}): "
                 "current (A), voltage error U - R_s I (V), +- (V)")
    lines.extend(f"#   {i:10.5g} {e:10.5g} {h:8.2g}"
                 for i, e, h in zip(curve.current, curve.error, curve.error_half_width,
                                    strict=True))
    lines.append("# Copy into a scenario (compensation: dead_time_compensation = true, model "
                 "\"switched\" or \"averaged-errors\").")
    lines.append("[drive.inverter]")
    for key, value in compensation_settings(curve).items():
        lines.append(f'{key} = "{value}"' if isinstance(value, str) else f"{key} = {value!r}")
    return "\n".join(lines) + "\n"


def plot_fit(fit: TestFit, path: str | Path) -> Path:
    """Measured against model current of one test, saved to ``path``."""
    from imekf.reports.plotting import legend_in_quiet_corner, plt, save_figure

    fig, (ax, ax_r) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True,
                                   gridspec_kw={"height_ratios": [3, 1]})
    t, measured, model = fit.time, fit.measured, fit.model
    step = max(1, t.size // 8000)
    marker = "." if fit.kind == "dc" else None
    ax.plot(t[::step], measured[::step], lw=0.8, marker=marker, ls="" if marker else "-",
            ms=2, label="measured")
    ax.plot(t[::step], model[::step], lw=0.8, marker=marker, ls="" if marker else "--",
            ms=2, label="model")
    axis = "along the test axis" if fit.kind in ("dc", "single-axis") else "alpha"
    ax.set_ylabel(f"current {axis} (A)")
    ax.set_title(f"{fit.kind} test {Path(fit.source).name}: residual RMS "
                 f"{fit.residual_rms:.3g} A")
    legend_in_quiet_corner(ax)
    ax.grid(True, alpha=0.3)
    ax_r.plot(t[::step], (measured - model)[::step], lw=0.6, color="tab:red")
    ax_r.set_ylabel("residual (A)")
    ax_r.set_xlabel("time (s)")
    ax_r.grid(True, alpha=0.3)
    try:
        return save_figure(fig, path)
    finally:
        plt.close(fig)  # also when the save fails (a full disk, Ctrl-C)


def plot_paths(out: str | Path, fits: list[TestFit] | tuple[TestFit, ...] | list[str]
               ) -> list[Path]:
    """Where the plots of the tests go: ``<out stem>-<kind>.png`` beside the motor file."""
    out = Path(out)
    kinds = [f if isinstance(f, str) else f.kind for f in fits]
    return [out.with_name(f"{out.stem}-{kind}.png") for kind in kinds]




def fits_paths(out: str | Path) -> tuple[Path, Path]:
    """Where the fits of a motor file go: ``<out stem>-fits.json`` and
    ``<out stem>-fits.parquet`` beside it."""
    out = Path(out)
    return out.with_name(f"{out.stem}-fits.json"), out.with_name(f"{out.stem}-fits.parquet")


def page_path(out: str | Path) -> Path:
    """The page of an identification: ``<out stem>.html`` beside the motor file."""
    out = Path(out)
    return out.with_name(f"{out.stem}.html")


def _estimate(estimate: Estimate) -> dict:
    width = estimate.half_width
    return {"value": estimate.value, "half_width": width if math.isfinite(width) else None,
            "unit": estimate.unit, "well_determined": estimate.well_determined}


def fits_document(result: Identification, motor_file: str | Path,
                  extra_notes: tuple[str, ...] = ()) -> dict:
    """What ``MOTOR-fits.json`` holds (SI units; a half-width of null: not determined).

    Keys: ``motor_file`` (its name), ``name``, ``confidence`` (0.95), ``split`` and
    ``split_description``; ``tests``, one per log in the order fitted (``kind``,
    ``source``, ``residual_rms_a``, ``samples`` drawn, ``parameters``: name ->
    ``value``, ``half_width``, ``unit``, ``well_determined``, and ``notes``; a DC test
    at three or more levels also ``inverter_curve``: ``axis`` and ``points``, each
    ``current_a``, ``error_v`` and ``half_width_v``);
    ``identified`` (the inverse-Gamma set and the voltage error, inertia and friction
    when found, each with the kind of test it comes from: ``origin``); with several
    no-load runs ``magnetising_curve`` (``unsaturated_inductance`` H,
    ``flux_coefficient`` 1/Wb, ``exponent``, and ``points``: ``flux_wb``, ``current_a``,
    ``inductance``, ``source``); ``notes`` (the
    command's, then the identification's) and ``poorly_determined``.
    """
    tests = [{"kind": fit.kind, "source": fit.source, "residual_rms_a": fit.residual_rms,
              "samples": int(fit.time.size),
              "parameters": {k: _estimate(v) for k, v in fit.parameters.items()},
              "notes": list(fit.notes), **_curve_points(fit)} for fit in result.fits]
    identified = {key: {**_estimate(estimate), "origin": result.origin[key]}
                  for key, estimate in result.parameters.items()}
    return {"motor_file": Path(motor_file).name, "name": result.motor.name,
            "confidence": CONFIDENCE, "split": result.split,
            "split_description": SPLIT_DESCRIPTIONS[result.split], "tests": tests,
            "identified": identified, **_saturation_document(result),
            "notes": [*extra_notes, *result.notes],
            "poorly_determined": list(result.poorly_determined)}


def _saturation_document(result: Identification) -> dict:
    curve = result.motor.saturation
    if not result.magnetising_points or curve is None:
        return {}
    return {"magnetising_curve": {
        "unsaturated_inductance": curve.unsaturated_inductance,
        "flux_coefficient": curve.flux_coefficient, "exponent": curve.exponent,
        "points": [{"flux_wb": p.flux, "current_a": p.current,
                    "inductance": _estimate(p.inductance), "source": p.source}
                   for p in result.magnetising_points]}}


def _curve_points(fit: TestFit) -> dict:
    curve = fit.inverter_curve
    if curve is None:
        return {}
    return {"inverter_curve": {
        "axis": list(curve.axis),
        "points": [{"current_a": float(i), "error_v": float(e), "half_width_v": float(h)}
                   for i, e, h in zip(curve.current, curve.error, curve.error_half_width,
                                      strict=True)]}}


def fit_traces(result: Identification) -> dict[str, np.ndarray]:
    """The columns of ``MOTOR-fits.parquet``: ``test`` (the kind), ``t`` (s),
    ``measured_a`` and ``model_a`` (A), each test's rows in time order, one test after
    another."""
    return {"test": np.concatenate([np.full(f.time.size, f.kind, dtype=object)
                                    for f in result.fits]),
            "t": np.concatenate([np.asarray(f.time, dtype=np.float64) for f in result.fits]),
            "measured_a": np.concatenate([np.asarray(f.measured, dtype=np.float64)
                                          for f in result.fits]),
            "model_a": np.concatenate([np.asarray(f.model, dtype=np.float64)
                                       for f in result.fits])}
