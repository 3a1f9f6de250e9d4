"""Each real-inverter mechanism on its own, on the realism scenario: steady-state
speed-estimate error RMS and mean (rpm) per estimator, for docs/compare.md.

    python benchmarks/realism_mechanisms.py

Rows: the realism scenario as shipped (commanded voltage, no compensation, offsets
uncalibrated), then each of dead-time compensation, the reconstructed voltage for the
estimator and the offset calibration alone, all three (the shipped
realism-compensated scenario), and the oracle true-average voltage as a reference line.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from imekf.metrics.compare import cell_metrics
from imekf.scenarios.batch import run_scenarios
from imekf.scenarios.scenario_file import load_scenario

VARIANTS = {
    "as shipped (commanded voltage)": {},
    "dead-time compensation": {"inverter.dead_time_compensation": True},
    "reconstructed voltage": {"sensing.estimator_voltage": "reconstructed"},
    "offset calibration (1000 samples)": {"sensing.offset_calibration_samples": 1000},
    "all three (realism-compensated)": {"inverter.dead_time_compensation": True,
                                        "sensing.estimator_voltage": "reconstructed",
                                        "sensing.offset_calibration_samples": 1000},
    "oracle: true-average voltage": {"sensing.estimator_voltage": "true-average"},
}
ESTIMATORS = ("ekf", "ekf-load", "mras")


def main() -> None:
    base = load_scenario("realism")
    print("| variant | " + " | ".join(ESTIMATORS) + " |")
    print("|---|" + "---|" * len(ESTIMATORS))
    for label, changes in VARIANTS.items():
        runs = [replace(base, drive=base.drive.with_settings({"estimator": e, **changes}))
                for e in ESTIMATORS]
        cells = []
        for estimator, result in zip(ESTIMATORS, run_scenarios(runs), strict=True):
            row = cell_metrics(base, estimator, result)
            steady = result.time > base.duration - base.steady_window
            mean = float(np.mean(result.speed_error_rpm[steady])) if steady.any() else np.nan
            cells.append(f"{row['speed_error_rms_rpm_steady']:.2f} ({mean:+.2f})"
                         if row["verdict"] != "diverged" else "diverged")
        print(f"| {label} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
