"""The warm motor: online R_s and sensorless R_r, measured.

    python benchmarks/warm_motor.py [--json out.json] [--figure warm-motor.png]

On ``hot-motor`` (plant R_r +50 %, R_s +30 %, controller and estimators nominal;
1000 rpm, rated-load step) with the flux-reference injection off (``hot-motor``) and on
(``hot-motor-estimated``: 0.5 A, 5 Hz on i_d*), for docs/compare.md:

1. per estimator: steady-state speed-estimate error RMS and mean (rpm), the drive's
   speed error, the R_s and R_r estimates against the plant's;
2. what the injection costs: plant torque ripple (N m peak to peak, steady window) and
   copper loss (stator + rotor, W, averaged over the last 2 s: whole periods of the
   injection), against the same run without it;
3. the injection's amplitude and frequency for ``ekf-rs-rr``;
4. the thermal tie alone: R_r assumed to scale with the estimated R_s (its fixed point,
   R_r model = 1.3 x nominal, for estimator and controller), with ``ekf-rs``;
6. (printed after 4) ekf-rs-rr on every other shipped scenario, injection off and on;
7. (printed after 6) ekf-rs-rr with other noise seeds and on the real inverter of
   realism-compensated;
5. compute per step of each estimator: the registry's compiled step in a loop (ns, best
   of 5 over a 200,000-row record of the drive's voltages and currents).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace

import numpy as np
from numba import njit

from imekf.estimators.ekf import EkfConfig
from imekf.estimators.filter_model import ZOH, filter_constants
from imekf.estimators.registry import REGISTRY, EstimatorSettings, estimator_step, make_workspace
from imekf.scenarios.batch import run_scenarios
from imekf.scenarios.scenario_file import library_names, load_scenario

LOSS_WINDOW = 2.0
"""s: the copper loss is averaged over the last 2 s (after the load step's transient;
1, 2, 4, 10 and 20 periods of the injection frequencies measured)."""
ESTIMATORS = ("ekf", "ekf-rs", "ekf-rr-sensorless", "ekf-rs-rr", "ekf-rr")


def measures(scenario, result) -> dict:
    """Steady-window figures of one run."""
    steady = result.time > scenario.duration - scenario.steady_window
    plant = scenario.plant_motor
    err = result.speed_error_rpm[steady]
    # copper loss over the last LOSS_WINDOW s: whole periods of every injection
    # frequency measured (the loss has a component at the injection frequency, from the
    # cross term 2 i_d0 a sin(2 pi f t), that a part period would not average out)
    whole = result.time > scenario.duration - LOSS_WINDOW
    i_s = result.stator_current[whole]
    psi = result.rotor_flux[whole]
    i_r = (psi - plant.magnetizing_inductance * i_s) / plant.rotor_inductance
    loss = 1.5 * (plant.stator_resistance * np.sum(i_s**2, axis=1)
                  + plant.rotor_resistance * np.sum(i_r**2, axis=1))
    torque = result.torque[steady]
    row = {
        "speed_rms_rpm": float(np.sqrt(np.mean(err**2))),
        "speed_mean_rpm": float(np.mean(err)),
        "true_minus_ref_rpm": float(np.mean(result.speed_rpm[steady]
                                            - result.speed_reference_rpm[steady])),
        # a run that stopped before its steady window (a diverged filter) has none
        "torque_pp_nm": float(torque.max() - torque.min()) if torque.size else math.nan,
        "torque_mean_nm": float(torque.mean()) if torque.size else math.nan,
        "copper_loss_w": float(loss.mean()),
        "rs_percent": math.nan,
        "rr_percent": math.nan,
    }
    extra = float(np.mean(result.estimated_extras[steady, 0]))
    name = result.config.estimator.name
    if name in ("ekf-rs", "ekf-rs-rr"):
        row["rs_percent"] = 100 * (extra / plant.stator_resistance - 1)
    if name in ("ekf-rr", "ekf-rr-sensorless"):
        row["rr_percent"] = 100 * (extra / plant.rotor_resistance - 1)
    if name == "ekf-rs-rr":
        second = float(np.mean(result.estimated_extras[steady, 1]))
        row["rr_percent"] = 100 * (second / plant.rotor_resistance - 1)
    return row


def fmt(value: float, spec: str = "{:+.1f} %") -> str:
    return "-" if math.isnan(value) else spec.format(value)


def estimator_table(out: dict) -> None:
    print("\n1-2. hot-motor, injection off / on (steady window, last 0.8 s)\n")
    print("| scenario | estimator | speed err RMS (rpm) | mean (rpm) | true - ref (rpm) "
          "| R_s est. | R_r est. | torque p-p (N m) | copper loss (W) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in ("hot-motor", "hot-motor-estimated"):
        base = load_scenario(name)
        runs = [base.with_drive(estimator={"name": e}) for e in ESTIMATORS]
        for estimator, result in zip(ESTIMATORS, run_scenarios(runs), strict=True):
            if estimator == "ekf-rs-rr":
                FIGURE_RUNS[name] = (base, result)
            row = measures(base, result)
            out.setdefault("estimators", {})[f"{name}/{estimator}"] = row
            print(f"| {name} | {estimator} | {row['speed_rms_rpm']:.2f} | "
                  f"{row['speed_mean_rpm']:+.2f} | {row['true_minus_ref_rpm']:+.2f} | "
                  f"{fmt(row['rs_percent'])} | {fmt(row['rr_percent'])} | "
                  f"{row['torque_pp_nm']:.2f} | {row['copper_loss_w']:.1f} |")


FIGURE_RUNS: dict = {}


def figure(path: str) -> None:
    """ekf-rs-rr's R_s, R_r and speed error against time, injection off and on."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for name, (_, result) in FIGURE_RUNS.items():
        label = "injection off (hot-motor)" if name == "hot-motor" else \
            "injection 0.5 A, 5 Hz (hot-motor-estimated)"
        axes[0].plot(result.time, result.estimated_extras[:, 0], label=label)
        axes[1].plot(result.time, result.estimated_extras[:, 1], label=label)
        axes[2].plot(result.time, result.speed_error_rpm, label=label, lw=0.8)
    plant = load_scenario("hot-motor").plant_motor
    for ax, value, what in ((axes[0], plant.stator_resistance, "R_s"),
                            (axes[1], plant.rotor_resistance, "R_r")):
        ax.axhline(value, color="k", ls=":", label=f"plant {what} {value:.3f} ohm")
        ax.axhspan(0.95 * value, 1.05 * value, color="0.9", label="plant +-5 %")
        ax.set_ylabel(f"{what} estimate (ohm)")
        ax.set_ylim(0.8 * value, 1.2 * value)
        ax.legend(fontsize=8, loc="lower right")
    axes[2].axhline(0.0, color="k", lw=0.5)
    axes[2].set_ylim(-20, 20)
    axes[2].set_ylabel("speed est. - true (rpm)")
    axes[2].set_xlabel("time (s)")
    axes[0].set_title("ekf-rs-rr on the hot motor (plant R_s +30 %, R_r +50 %; filter "
                      "starts at nominal)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"\nfigure: {path}")


def injection_table(out: dict) -> None:
    print("\n3. ekf-rs-rr on hot-motor: injection amplitude and frequency\n")
    print("| amplitude (A) | frequency (Hz) | speed err RMS (rpm) | R_s est. | R_r est. "
          "| torque p-p (N m) | extra copper loss (W) |")
    print("|---|---|---|---|---|---|---|")
    base = load_scenario("hot-motor").with_drive(estimator={"name": "ekf-rs-rr"})
    grid = [(0.0, 5.0)] + [(a, 5.0) for a in (0.1, 0.25, 0.5, 1.0, 2.0)] \
        + [(0.5, f) for f in (0.5, 1.0, 2.0, 10.0, 20.0)] + [(1.0, 2.0)]
    runs = [base.with_drive(controller={"flux_injection_amplitude": a,
                                        "flux_injection_frequency": f})
            for a, f in grid]
    rows = [measures(base, r) for r in run_scenarios(runs)]
    reference_loss = rows[0]["copper_loss_w"]
    for (a, f), row in zip(grid, rows, strict=True):
        row["extra_copper_loss_w"] = row["copper_loss_w"] - reference_loss
        out.setdefault("injection", {})[f"{a} A {f} Hz"] = row
        print(f"| {a:g} | {f:g} | {row['speed_rms_rpm']:.2f} | {fmt(row['rs_percent'])} | "
              f"{fmt(row['rr_percent'])} | {row['torque_pp_nm']:.2f} | "
              f"{row['extra_copper_loss_w']:+.1f} |")


def thermal_tie(out: dict) -> None:
    print("\n4. the thermal tie alone (R_r x R_s-hat / R_s0 = 1.3 x nominal), ekf-rs\n")
    base = load_scenario("hot-motor")
    tied = replace(base, motor=base.motor.with_changes(
        rotor_resistance=1.3 * base.motor.rotor_resistance),
        plant_scaling={**base.plant_scaling, "rotor_resistance": 1.5 / 1.3})
    assert math.isclose(tied.plant_motor.rotor_resistance, base.plant_motor.rotor_resistance)
    for label, scenario in (("nominal R_r", base), ("tied R_r (1.3 x)", tied)):
        (result,) = run_scenarios([scenario.with_drive(estimator={"name": "ekf-rs"})])
        row = measures(scenario, result)
        out.setdefault("thermal_tie", {})[label] = row
        print(f"  ekf-rs, {label}: speed err RMS {row['speed_rms_rpm']:.2f} rpm "
              f"(mean {row['speed_mean_rpm']:+.2f}), R_s {fmt(row['rs_percent'])}")


@njit(cache=True)
def _steps(code, ws, voltage, current, params, constants, T):
    """estimator_step over a record (what a drive's interrupt runs per period)."""
    status = 0
    for k in range(1, len(current)):
        status |= estimator_step(code, ws, voltage[k - 1, 0], voltage[k - 1, 1],
                                 current[k, 0], current[k, 1], 0.0, params, constants, T,
                                 ZOH)
    return status


def compute_per_step(out: dict) -> None:
    print("\n5. compute per step: estimator_step in a compiled loop over 200,000 rows, "
          "best of 5\n")
    base = load_scenario("hot-motor-estimated").with_drive(estimator={"name": "ekf"})
    (result,) = run_scenarios([base])
    n = 200_000
    voltage = np.ascontiguousarray(np.tile(result.applied_voltage, (6, 1))[:n])
    current = np.ascontiguousarray(np.tile(result.sampled_current, (6, 1))[:n])
    T = base.drive.sample_period
    config = EkfConfig(sample_period=T)
    params = base.motor.pack()
    constants = filter_constants(params, T)
    timings = {}
    for name in ("ekf", "ekf-load", "ekf-rr-sensorless", "ekf-rs", "ekf-rs-rr"):
        code = REGISTRY[name].code
        best = math.inf
        for repeat in range(6):  # the first compiles
            ws = make_workspace(name, config, EstimatorSettings(), base.motor,
                                (result.estimated_current[0, 0], result.estimated_current[0, 1],
                                 0.0, 0.0, 0.0))
            t0 = time.perf_counter()
            assert _steps(code, ws, voltage, current, params, constants, T) == 0
            if repeat:
                best = min(best, time.perf_counter() - t0)
        timings[name] = 1e9 * best / (n - 1)
        print(f"  {name}: {timings[name]:.0f} ns per step "
              f"({timings[name] / timings['ekf']:.1f} x ekf)")
    out["ns_per_step"] = timings


def other_scenarios(out: dict) -> None:
    print("\n6. ekf-rs-rr on every shipped scenario, injection off / on (0.5 A, 5 Hz), "
          "against the paper's ekf (steady speed-estimate error RMS, rpm; R_s, R_r "
          "against the plant's)\n")
    print("| scenario | ekf | ekf-rs-rr, off | ekf-rs-rr, on | R_s, R_r off | R_s, R_r on |")
    print("|---|---|---|---|---|---|")
    names = [n for n in library_names() if not n.startswith("hot-motor")]
    runs = []
    for name in names:
        base = load_scenario(name)
        runs += [base.with_drive(estimator={"name": "ekf"}),
                 base.with_drive(estimator={"name": "ekf-rs-rr"}),
                 base.with_drive(controller={"flux_injection_amplitude": 0.5,
                                             "flux_injection_frequency": 5.0}, estimator={
                                                 "name": "ekf-rs-rr"})]
    results = run_scenarios(runs)
    for i, name in enumerate(names):
        base = load_scenario(name)
        rows = [measures(base, r) for r in results[3 * i:3 * i + 3]]
        out.setdefault("other_scenarios", {})[name] = rows
        pair = [f"{fmt(r['rs_percent'])}, {fmt(r['rr_percent'])}" for r in rows[1:]]
        print(f"| {name} | {rows[0]['speed_rms_rpm']:.2f} | {rows[1]['speed_rms_rpm']:.2f} | "
              f"{rows[2]['speed_rms_rpm']:.2f} | {pair[0]} | {pair[1]} |")


REAL_INVERTER = {"inverter.model": "switched", "inverter.dead_time": 2e-6,
                 "sensing.current_noise": 0.03, "sensing.adc_offset": (0.02, -0.015),
                 "inverter.dead_time_compensation": True,
                 "sensing.estimator_voltage": "reconstructed",
                 "sensing.offset_calibration_samples": 1000}
"""The drive of realism-compensated (switched inverter, dead time compensated, voltage
reconstructed, offsets calibrated)."""


def robustness(out: dict) -> None:
    print("\n7. ekf-rs-rr on hot-motor-estimated: other noise seeds, the real inverter "
          "of realism-compensated, a smaller R_r random walk without the injection\n")
    base = load_scenario("hot-motor-estimated").with_drive(estimator={"name": "ekf-rs-rr"})
    cases = {f"seed {s}": {"seed": s} for s in (1, 2, 3)}
    cases["real inverter, injection on"] = REAL_INVERTER
    cases["real inverter, injection off"] = {**REAL_INVERTER,
                                             "controller.flux_injection_amplitude": 0.0}
    cases["real inverter, ekf"] = {**REAL_INVERTER, "estimator": "ekf"}
    settings = base.drive.estimator.settings
    for factor in (100, 10_000):  # does a smaller random walk stop the drift? (no)
        quieter = replace(settings, process_noise_rotor_resistance_density=(
            settings.process_noise_rotor_resistance_density / factor))
        cases[f"injection off, R_r process noise / {factor}"] = {
            "controller.flux_injection_amplitude": 0.0, "estimator.settings": quieter}
    results = run_scenarios([replace(base, drive=base.drive.with_settings(c))
                             for c in cases.values()])
    for label, result in zip(cases, results, strict=True):
        row = measures(base, result)
        out.setdefault("robustness", {})[label] = row
        print(f"  {label}: {row['speed_rms_rpm']:.2f} rpm (mean {row['speed_mean_rpm']:+.2f}), "
              f"R_s {fmt(row['rs_percent'], '{:+.2f} %')}, "
              f"R_r {fmt(row['rr_percent'], '{:+.2f} %')}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="write the figures here")
    parser.add_argument("--only", choices=("estimators", "injection", "tie", "others", "robustness",
                                           "compute"))
    parser.add_argument("--figure", help="write the R_s / R_r figure (PNG) here")
    args = parser.parse_args()
    out: dict = {}
    parts = {"estimators": estimator_table, "injection": injection_table,
             "tie": thermal_tie, "others": other_scenarios, "robustness": robustness,
             "compute": compute_per_step}
    for key, part in parts.items():
        if args.only in (None, key):
            part(out)
    if args.figure and FIGURE_RUNS:
        figure(args.figure)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
