"""The field-weakening scenario with and without field weakening and overmodulation.

    python benchmarks/field_weakening.py
"""

from __future__ import annotations

import numpy as np


def main() -> None:
    from imekf.scenarios.scenario import run_scenario
    from imekf.scenarios.scenario_file import load_scenario

    base = load_scenario("field-weakening")
    print("| field weakening | voltage limit | true speed (rpm) | true - ref (rpm) "
          "| estimate err RMS (rpm) | flux angle err max (deg) | flux (Wb) | i_d*, i_q* (A) "
          "| torque (N m) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for on, over in ((True, False), (True, True), (False, False)):
        result = run_scenario(base.with_drive(inverter={"overmodulation": over},
                                              controller={"field_weakening": on}))
        n = len(result.time)
        steady = slice(n - int(round(base.steady_window / result.config.sample_period)), n)
        active = result.time >= base.drive.controller.magnetizing_time
        e = result.speed_error_rpm[steady]
        i_dq = result.current_reference_dq[steady].mean(axis=0)
        print(f"| {'on' if on else 'off'} | {'hexagon' if over else 'linear'} | "
              f"{result.speed_rpm[steady].mean():.1f} | "
              f"{np.mean(result.speed_rpm[steady] - result.speed_reference_rpm[steady]):.2f} | "
              f"{np.sqrt(np.mean(e**2)):.2f} | "
              f"{np.degrees(np.abs(result.flux_angle_error[active])).max():.2f} | "
              f"{result.flux_magnitude[steady].mean():.3f} | {i_dq[0]:.2f}, {i_dq[1]:.2f} | "
              f"{result.torque[steady].mean():.2f} |")


if __name__ == "__main__":
    main()
