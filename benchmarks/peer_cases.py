"""The peer cases: imekf's sensorless drive against motulator's on motulator's own
examples, both run here, each number from the same metric.

    python benchmarks/peer_cases.py --peer-python /path/to/python3.12 --out peer-out
    python benchmarks/peer_cases.py --estimators ekf,ekf-sat --cases sat,fw

imekf runs each case's scenario (``benchmarks/peer-cases/*.toml``, and the shipped
``magnetise-from-zero``) with each estimator of ``--estimators``. motulator (0.18, on a
Python >= 3.12 given by ``--peer-python`` that has it installed) runs the same cases
through ``benchmarks/peer_motulator.py``; without ``--peer-python`` only imekf runs.

The metric, one function for both (:func:`speed_metrics`): the speed estimate's error
(estimate - true speed, rpm) RMS and max |.| for t >= 0.2 s, and the same over the
last 0.3 s ("steady"); the time at which the true speed first reaches 99 % of its final
reference. Printed as a table; written as ``peer_cases.csv``, ``peer_cases.json`` and a
figure ``peer_cases.png`` into ``--out`` (with motulator's traces, ``*.npz``).
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CASES = {
    "s1-step": (HERE / "peer-cases" / "s1-step.toml", "s1-step"),
    "s1-ramp": (HERE / "peer-cases" / "s1-ramp.toml", "s1-ramp"),
    "s2": (HERE / "peer-cases" / "s2.toml", "s2"),
    "s2-defaults": ("magnetise-from-zero", "s2"),
    "fw": (HERE / "peer-cases" / "fw.toml", "fw"),
    "sat": (HERE / "peer-cases" / "sat.toml", "sat"),
    "sat-identified": (HERE / "peer-cases" / "sat-identified.toml", "sat"),
    "ls": (HERE / "peer-cases" / "ls.toml", "ls"),
    "ls-dead-time": (HERE / "peer-cases" / "ls-dead-time.toml", "ls-dead-time"),
    "ls-dead-time-identified": (HERE / "peer-cases" / "ls-dead-time-identified.toml",
                                "ls-dead-time"),
}
"""Case name -> (imekf scenario: a file or a shipped scenario's name, motulator's case in
``peer_motulator.py``). ``s2-defaults`` is ``s2`` on imekf's defaults (the shipped
``magnetise-from-zero``: its flux reference and IP speed PI); ``sat-identified`` is
``sat`` with imekf's controller and estimator given the motor ``imekf identify`` found
(the shipped ``real-world`` scenario's, identified from this plant cold);
``ls-dead-time-identified`` is ``ls-dead-time`` compensated with the inverter model
``imekf identify`` found (``benchmarks/peer_identify.py``); each against motulator's run
of its case."""
FROM = 0.2
"""s: the metric windows start here (the speed reference starts at 0.2 s)."""
STEADY = 0.3
"""s: the steady window, the run's last STEADY seconds."""


def speed_metrics(t, speed_rpm, estimated_speed_rpm, final_reference_rpm):
    """The numbers of one run.

    Parameters
    ----------
    t : ndarray
        Sample times, s.
    speed_rpm, estimated_speed_rpm : ndarray
        True and estimated speed at ``t``, rpm.
    final_reference_rpm : float
        The speed reference's last value, rpm.

    Returns
    -------
    dict
        ``rms``, ``max`` (t >= :data:`FROM`), ``steady_rms``, ``steady_max`` (the last
        :data:`STEADY` s), rpm; ``t99``, s (the first time |speed| >= 0.99 |final
        reference|, NaN if never).
    """
    error = np.asarray(estimated_speed_rpm) - np.asarray(speed_rpm)
    window = t >= FROM
    steady = t >= t[-1] - STEADY
    reached = np.flatnonzero(np.abs(speed_rpm) >= 0.99 * abs(final_reference_rpm))
    return {
        "rms": float(np.sqrt(np.mean(error[window] ** 2))),
        "max": float(np.max(np.abs(error[window]))),
        "steady_rms": float(np.sqrt(np.mean(error[steady] ** 2))),
        "steady_max": float(np.max(np.abs(error[steady]))),
        "t99": float(t[reached[0]]) if reached.size else float("nan"),
    }


def run_imekf(case: str, estimator: str) -> dict:
    from imekf.scenarios.scenario import run_scenario
    from imekf.scenarios.scenario_file import load_scenario

    scenario = load_scenario(CASES[case][0]).with_estimator(estimator)
    start = time.perf_counter()
    result = run_scenario(scenario)
    elapsed = time.perf_counter() - start
    row = speed_metrics(result.time, result.speed_rpm, result.estimated_speed_rpm,
                        scenario.speed_reference.values[-1])
    row.update(run_time_s=elapsed, verdict=result.verdict)
    return row


def run_motulator(python: str, cases: list[str], out: Path) -> tuple[dict[str, dict], str]:
    from imekf.scenarios.scenario_file import load_scenario

    peer_cases = sorted({CASES[case][1] for case in cases})
    print(f"motulator: {len(peer_cases)} cases on {python} (about 8 s each) ...",
          file=sys.stderr, flush=True)
    subprocess.run([python, str(HERE / "peer_motulator.py"), str(out), *peer_cases],
                   check=True)
    info = json.loads((out / "motulator.json").read_text())
    rows = {}
    for peer_case in peer_cases:
        traces = np.load(out / f"{peer_case}.npz")
        scenario = next(CASES[c][0] for c in cases if CASES[c][1] == peer_case)
        final = load_scenario(scenario).speed_reference.values[-1]
        row = speed_metrics(traces["t"], traces["speed_rpm"], traces["estimated_speed_rpm"],
                            final)
        row.update(run_time_s=info["cases"][peer_case]["run_time_s"], verdict="",
                   settings=info["cases"][peer_case]["settings"])
        rows[peer_case] = row
    return rows, info["motulator"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--peer-python", help="a Python with motulator 0.18 installed")
    parser.add_argument("--estimators", default="ekf,ekf-sat,ekf-lm,ekf-load,recommended",
                        help="imekf estimators, comma-separated, or recommended (the "
                             "recommended configuration; default: %(default)s)")
    parser.add_argument("--cases", default=",".join(CASES),
                        help="cases, comma-separated (default: all)")
    parser.add_argument("--out", default="peer-cases-out", help="output folder")
    args = parser.parse_args()
    cases = args.cases.split(",")
    unknown = [c for c in cases if c not in CASES]
    if unknown:
        parser.error(f"unknown case {unknown[0]!r}; the cases: {', '.join(CASES)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    peer_version = ""
    if args.peer_python:
        peer, peer_version = run_motulator(args.peer_python, cases, out)
        rows += [{"case": c, "drive": f"motulator {peer_version}", **peer[CASES[c][1]]}
                 for c in cases]
    for case in cases:
        for estimator in args.estimators.split(","):
            print(f"imekf {case} {estimator} ...", file=sys.stderr, flush=True)
            rows.append({"case": case, "drive": f"imekf {estimator}",
                         **run_imekf(case, estimator)})
    rows.sort(key=lambda r: (cases.index(r["case"]), not r["drive"].startswith("motulator")))
    fields = ["case", "drive", "rms", "max", "steady_rms", "steady_max", "t99", "verdict",
              "run_time_s"]
    with open(out / "peer_cases.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    (out / "peer_cases.json").write_text(json.dumps(
        {"from_s": FROM, "steady_s": STEADY, "rows": rows}, indent=2) + "\n")
    print(f"{'case':13} {'drive':22} {'RMS':>7} {'max':>7} {'steady RMS':>10} "
          f"{'steady max':>10} {'t99 s':>6} verdict")
    for r in rows:
        print(f"{r['case']:13} {r['drive']:22} {r['rms']:7.2f} {r['max']:7.2f} "
              f"{r['steady_rms']:10.3f} {r['steady_max']:10.3f} {r['t99']:6.3f} {r['verdict']}")
    plot(rows, cases, out / "peer_cases.png")
    print(f"written: {out / 'peer_cases.csv'}, {out / 'peer_cases.json'}, "
          f"{out / 'peer_cases.png'}")


def plot(rows: list[dict], cases: list[str], path: Path) -> None:
    """Per case, motulator's, the paper's EKF's and imekf's best (lowest RMS, among the
    runs that ran through) speed-estimate error RMS and steady RMS (log scale, a value
    below 1e-3 rpm drawn at 1e-3), and t99."""
    from imekf.reports.plotting import plt, save_figure

    def pick(case, which):
        mine = [r for r in rows if r["case"] == case]
        if which == "motulator":
            found = [r for r in mine if r["drive"].startswith("motulator")]
        elif which == "ekf":
            found = [r for r in mine if r["drive"] == "imekf ekf"]
        else:
            found = sorted((r for r in mine if r["drive"].startswith("imekf")
                            and r["verdict"] == "ok"), key=lambda r: r["rms"])[:1]
        return found[0] if found else None

    series = [("motulator", "tab:grey"), ("ekf", "tab:blue"), ("best", "tab:green")]
    labels = {"motulator": "motulator", "ekf": "imekf ekf", "best": "imekf, best estimator"}
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    x = np.arange(len(cases))
    for k, (which, color) in enumerate(series):
        picked = [pick(case, which) for case in cases]
        for ax, key in zip(axes, ("rms", "steady_rms", "t99"), strict=True):
            values = [np.nan if r is None else max(r[key], 1e-3) for r in picked]
            ax.bar(x + (k - 1) * 0.27, values, 0.27, color=color,
                   label=labels[which])
        for i, r in enumerate(picked):
            if which == "best" and r is not None:
                axes[0].annotate(r["drive"].removeprefix("imekf "), (x[i] + 0.27, r["rms"]),
                                 ha="center", va="bottom", fontsize=7, rotation=90)
    axes[0].set_ylabel("speed est. error RMS (rpm)")
    axes[1].set_ylabel("steady RMS (rpm)")
    axes[2].set_ylabel("t99 (s)")
    for ax in axes[:2]:
        ax.set_yscale("log")
    for ax in axes:
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(fontsize=8, ncol=3, loc="upper left")
    axes[2].set_xticks(x, cases, rotation=20)
    axes[0].set_title("peer cases: imekf against motulator (benchmarks/peer_cases.py)")
    fig.tight_layout()
    save_figure(fig, path, laid_out=True)


if __name__ == "__main__":
    main()
