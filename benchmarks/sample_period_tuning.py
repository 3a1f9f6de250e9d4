"""Q in physical units: a scenario run at 100 us and at 200 us with nothing else changed.

With Q as spectral densities (Q_k = q_c T) the filter is the same at both periods; a
per-step Q (the same Q_k at 200 us, i.e. half the density) is run beside it for
contrast. Prints the EKF's speed-estimate error (RMS from the end of
magnetising, steady-window RMS, max) and the flux-angle error RMS.

    python benchmarks/sample_period_tuning.py                 # load-step
    python benchmarks/sample_period_tuning.py --scenario realism
"""

from __future__ import annotations

import argparse

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="load-step")
    args = parser.parse_args()
    from imekf.metrics.drive import windows
    from imekf.scenarios.scenario import run_scenario
    from imekf.scenarios.scenario_file import load_scenario

    base = load_scenario(args.scenario)
    ekf = base.drive.estimator.ekf
    cases = [("100 us, densities", 100e-6, ekf), ("200 us, densities", 200e-6, ekf),
             ("200 us, per-step Q of 100 us kept", 200e-6, ekf.with_changes(
                 process_noise_current_density=ekf.process_noise_current_density / 2,
                 process_noise_flux_density=ekf.process_noise_flux_density / 2,
                 process_noise_speed_density=ekf.process_noise_speed_density / 2))]
    print(f"scenario {base.name}")
    for label, period, config in cases:
        scenario = base.with_drive(sample_period=period,
                                   estimator={"ekf": config.with_changes(sample_period=None)})
        result = run_scenario(scenario)
        startup, steady = windows(result, scenario.steady_window)
        e = result.speed_error_rpm
        active = slice(startup.start, None)
        angle = np.degrees(result.flux_angle_error[active])
        print(f"  {label:36} speed err RMS {np.sqrt(np.mean(e[active] ** 2)):6.3f} rpm, "
              f"steady RMS {np.sqrt(np.mean(e[steady] ** 2)):6.3f} rpm, "
              f"max {np.max(np.abs(e[active])):6.2f} rpm; flux angle RMS "
              f"{np.sqrt(np.mean(angle ** 2)):.3f} deg")


if __name__ == "__main__":
    main()
