"""Text report and torque-speed plot of a motor (parameters, derived values, consistency)."""

from __future__ import annotations

from pathlib import Path

from imekf.motor.parameters import MotorParameters
from imekf.motor.steady_state import ConsistencyReport, consistency_report, torque_speed_curve


def motor_report_text(motor: MotorParameters, report: ConsistencyReport | None = None) -> str:
    """A plain-text report: parameters, derived values and the nameplate check.

    A motor without a nameplate gets its parameters and derived values, and a
    line saying that the nameplate check was skipped.
    """
    head = [
        f"motor {motor.name}",
        f"  source: {motor.source}" if motor.source else "",
        "parameters (T-equivalent circuit, per phase, referred to the stator)",
        f"  stator_resistance       {motor.stator_resistance:10.4f} ohm",
        f"  rotor_resistance        {motor.rotor_resistance:10.4f} ohm",
        f"  stator_inductance       {motor.stator_inductance * 1e3:10.3f} mH",
        f"  rotor_inductance        {motor.rotor_inductance * 1e3:10.3f} mH",
        f"  magnetizing_inductance  {motor.magnetizing_inductance * 1e3:10.3f} mH",
        f"  pole_pairs              {motor.pole_pairs:10d}",
        f"  inertia                 {motor.inertia:10.5f} kg m^2",
        f"  friction                {motor.friction:10.6f} N m s/rad",
    ]
    derived = [
        "derived",
        f"  leakage factor sigma    {motor.leakage_factor:10.4f}",
        f"  rotor time constant     {motor.rotor_time_constant * 1e3:10.2f} ms",
        f"  stator time constant    {motor.stator_time_constant * 1e3:10.2f} ms",
        f"  transient inductance    {motor.transient_inductance * 1e3:10.3f} mH",
        f"  leakage (stator/rotor)  {motor.stator_leakage_inductance * 1e3:6.2f} / "
        f"{motor.rotor_leakage_inductance * 1e3:.2f} mH",
    ]
    if motor.saturation is not None:
        c = motor.saturation
        derived += [
            f"saturation: L_M(psi_r) = {c.unsaturated_inductance * 1e3:.1f} mH / "
            f"(1 + ({c.flux_coefficient:g} |psi_r| / Wb)^{c.exponent:g})",
            "  " + ", ".join(f"{c.inductance(psi) * 1e3:.1f} mH at {psi:g} Wb"
                             for psi in (0.5, 0.8, 1.0, 1.1)),
            "  (the equivalent circuit below uses the constant magnetizing_inductance)",
        ]
    if not motor.has_nameplate:
        lines = [*head, "nameplate", "  none in the motor file", *derived,
                 "consistency: nameplate check skipped (no [motor.rated] table)"]
        return "\n".join(line for line in lines if line)
    report = consistency_report(motor) if report is None else report
    r = motor.rated
    lines = [
        *head,
        "nameplate",
        f"  {r.power / 1e3:.2f} kW, {r.voltage:.0f} V ({r.connection}), {r.current:.2f} A, "
        f"{r.speed:.0f} rpm, {r.frequency:.0f} Hz; rated torque {motor.rated_torque:.2f} N m, "
        f"slip {100 * motor.rated_slip:.2f} %",
        *derived,
        f"equivalent circuit at rated voltage ({r.phase_voltage:.1f} V phase) "
        f"and {r.frequency:g} Hz",
    ]
    s = report.at_rated_speed
    lines.append(
        f"  at rated speed {s.speed_rpm:7.1f} rpm: {s.stator_current_rms:6.2f} A, "
        f"{s.torque:6.2f} N m, pf {s.power_factor:.3f}"
    )
    if report.at_rated_torque is not None:
        t = report.at_rated_torque
        lines.append(
            f"  at rated torque        {t.speed_rpm:7.1f} rpm: {t.stator_current_rms:6.2f} A, "
            f"{t.torque:6.2f} N m, pf {t.power_factor:.3f}, efficiency "
            f"{100 * t.efficiency:.1f} % (copper losses only)"
        )
    else:
        lines.append("  at rated torque        not reachable")
    b = report.breakdown
    lines.append(
        f"  breakdown              {b.speed_rpm:7.1f} rpm: {b.stator_current_rms:6.2f} A, "
        f"{b.torque:6.2f} N m ({b.torque / report.rated_torque:.2f} x rated)"
    )
    lines.append(f"  no-load current        {report.no_load_current:6.2f} A")
    flux_peak = report.at_rated_speed.rotor_flux_rms * 2**0.5
    lines.append(f"  rotor flux, rated speed {flux_peak:5.3f} Wb (alpha-beta magnitude)")
    if report.warnings:
        lines.append("consistency: WARNING")
        lines.extend(f"  warning: {w}" for w in report.warnings)
    else:
        lines.append("consistency: parameters agree with the nameplate")
    return "\n".join(line for line in lines if line)


def plot_torque_speed(motor: MotorParameters, path: str | Path) -> Path:
    """Torque and current against speed at rated voltage and frequency, saved to ``path``."""
    from imekf.reports.plotting import plt, save_figure

    motor.nameplate("the torque-speed plot (at rated voltage and frequency)")
    speeds, torque, current = torque_speed_curve(motor)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(speeds, torque, label="torque")
    ax.axhline(motor.rated_torque, color="k", ls="--", lw=0.8, label="rated torque")
    ax.axvline(motor.rated.speed, color="grey", ls=":", lw=0.8, label="rated speed")
    ax.set_xlabel("speed (rpm)")
    ax.set_ylabel("torque (N m)")
    ax2 = ax.twinx()
    ax2.plot(speeds, current, color="tab:red", label="stator current")
    ax2.set_ylabel("stator current (A rms)", color="tab:red")
    ax2.set_ylim(bottom=0.0)
    ax.set_ylim(bottom=0.0)
    ax.set_title(f"{motor.name}: equivalent circuit at {motor.rated.voltage:.0f} V, "
                 f"{motor.rated.frequency:g} Hz")
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper left")
    ax.grid(True, alpha=0.3)
    return save_figure(fig, path)
