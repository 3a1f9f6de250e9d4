"""The speed process noise that follows the commanded acceleration, measured.

    python benchmarks/speed_noise_acceleration.py
    python benchmarks/speed_noise_acceleration.py --budget 2 3
    python benchmarks/speed_noise_acceleration.py --budget 3 --plot mfz.png

Runs every shipped scenario with the paper's EKF (sensorless) with the rule off and
with each lag budget L given (rpm; the scenario files' own [ekf] keys stay, so
`paper-startup` keeps its constant Q), and prints `magnetise-from-zero`'s speed-estimate
error RMS / max and flux-angle error max for t >= 0.2 s (the target: motulator's 2.80 /
6.78 rpm and 3 deg) and every `imekf compare` cell (speed error RMS, max, steady RMS,
flux angle RMS) of the other scenarios that differs from the rule off, as "worse" (by
more than 0.5 % + 0.001), "better" (smaller) or "within" (larger by at most that), and
how many are bit-identical. ``--plot`` draws `magnetise-from-zero`'s speed-estimate error
and the speed entry of P with the rule off and at the defaults.
"""

from __future__ import annotations

import argparse

from speed_density_frontier import TARGET, cells_and_target

from imekf.scenarios.scenario_file import library_names, load_scenario

CELLS = ("speed_error_rms_rpm", "speed_error_max_rpm", "speed_error_rms_rpm_steady",
         "flux_angle_error_deg")


def measure(budget: float | None) -> tuple[dict, str]:
    """Cells of every scenario and the target's numbers, the rule at ``budget`` (rpm) or off."""
    runs = []
    for name in library_names():
        scenario = load_scenario(name)
        ekf = scenario.drive.estimator.ekf
        if budget is None:
            ekf = ekf.with_changes(speed_noise_follows_acceleration=False)
        elif ekf.speed_noise_follows_acceleration:
            ekf = ekf.with_changes(ramp_lag_budget_rpm=budget)
        runs.append(scenario.with_drive(sensing={"sensorless": True}, estimator={"name": "ekf",
                                                                                 "ekf": ekf}))
    return cells_and_target(runs)


def plot(path: str) -> None:
    """Speed-estimate error and P[4, 4] of `magnetise-from-zero`, the rule off and on."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from imekf.scenarios.scenario import run_scenario

    scenario = load_scenario(TARGET)
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for follows, label in ((False, "constant Q"), (True, "Q following the acceleration")):
        ekf = scenario.drive.estimator.ekf.with_changes(speed_noise_follows_acceleration=follows)
        r = run_scenario(scenario.with_drive(estimator={"ekf": ekf}))
        top.plot(r.time, r.speed_error_rpm, label=label, lw=0.8)
        bottom.semilogy(r.time, r.covariance_diagonal[:, 4], label=label, lw=0.8)
    top.axhline(-6.78, color="k", ls=":", lw=0.8, label="motulator's max (6.78 rpm)")
    top.axhline(6.78, color="k", ls=":", lw=0.8)
    top.set_ylabel("speed estimate error (rpm)")
    bottom.set_ylabel("P[4,4] ((rad/s)^2)")
    bottom.set_xlabel("time (s)")
    top.set_title(f"{TARGET}: speed ramp 0.2 - 1.2 s, flux from zero at t = 0")
    top.legend(fontsize=8)
    for axis in (top, bottom):
        axis.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"figure: {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=float, nargs="+", default=[1.0, 2.0, 2.5, 3.0, 4.0],
                        help="lag budgets, rpm (default 1 2 2.5 3 4)")
    parser.add_argument("--plot", metavar="PNG", help="figure of magnetise-from-zero, off / on")
    args = parser.parse_args()
    if args.plot:
        plot(args.plot)
    base, target = measure(None)
    print("| lag budget (rpm) | `magnetise-from-zero` RMS / max (rpm), angle max (deg) | "
          "other cells identical | worse | within | better |")
    print("|---|---|---|---|---|---|")
    print(f"| off | {target} | - | - | - | - |")
    for budget in args.budget:
        cells, target = measure(budget)
        same, worse, better, within = 0, [], [], []
        for name, row in cells.items():
            if name == TARGET:
                continue
            for key in CELLS:
                before, now = base[name][key], row[key]
                label = f"{name} {key.replace('speed_error_', '')} {before:.3f}->{now:.3f}"
                if now == before:
                    same += 1
                elif now > 1.005 * before + 0.001:
                    worse.append(label)
                elif now < before:
                    better.append(label)
                else:
                    within.append(label)
        print(f"| {budget:g} | {target} | {same} | {len(worse)}"
              f"{': ' + '; '.join(worse) if worse else ''} | {len(within)}"
              f"{': ' + '; '.join(within) if within else ''} | {len(better)}"
              f"{': ' + '; '.join(better) if better else ''} |", flush=True)


if __name__ == "__main__":
    main()
