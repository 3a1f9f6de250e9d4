"""flying-start with and without the breakdown limit: where the compare cells moved.

    python benchmarks/flying_start_limit.py

The self-consistent motor coasts at 1000 rpm with no flux; drive and estimator start at
zero speed. For each estimator, with `breakdown_factor` 0 (off) and 1 (the default):
the `imekf compare` speed-error RMS and max, the convergence time, the share of the
squared error in the first 0.1 s, and the speed error, flux estimate and i_q* at a few
instants of the first 50 ms.
"""

from __future__ import annotations

import numpy as np

from imekf.metrics.compare import cell_metrics
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario

INSTANTS = (0.002, 0.005, 0.01, 0.02, 0.03)
"""s: the instants printed."""


def main() -> None:
    base = load_scenario("flying-start")
    for estimator in ("ekf", "ekf-rr-sensorless", "mras"):
        print(estimator)
        for factor in (0.0, 1.0):
            scenario = base.with_drive(sensing={"sensorless": True},
                                       limits={"breakdown_factor": factor}, estimator={
                                           "name": estimator})
            r = run_scenario(scenario, raise_on_divergence=False)
            row = cell_metrics(scenario, estimator, r)
            squared = r.speed_error_rpm**2
            share = squared[r.time < 0.1].sum() / squared.sum()
            print(f"  breakdown_factor {factor:g}: RMS {row['speed_error_rms_rpm']:.2f} rpm, "
                  f"max {row['speed_error_max_rpm']:.1f} rpm at "
                  f"{r.time[np.argmax(np.abs(r.speed_error_rpm))] * 1e3:.1f} ms, converged "
                  f"at {row['convergence_time_s'] * 1e3:.0f} ms, {100 * share:.1f} % of the "
                  f"squared error before 0.1 s")
            for t in INSTANTS:
                k = np.searchsorted(r.time, t)
                print(f"    t = {t * 1e3:4.0f} ms: error {r.speed_error_rpm[k]:7.1f} rpm, flux "
                      f"estimate {r.estimated_flux_magnitude[k]:.3f} Wb, "
                      f"i_q* {r.current_reference_dq[k, 1]:6.2f} A")


if __name__ == "__main__":
    main()
