"""The magnetise-from-zero target: the paper's motor magnetised from zero flux at t = 0.

Paper's motor, speed ramp 0 -> 1500 rpm during 0.2 - 1.2 s, no load, 125 us, ideal
sensors (no ADC, no noise), averaged inverter (no dead time), sensorless with the
paper's EKF. Prints the speed-estimate error RMS / max and the flux-angle error max
for t >= 0.2 s (the windows of the issue's table), and the peak i_q*.

    python benchmarks/magnetise_from_zero.py            # the shipped scenario
    python benchmarks/magnetise_from_zero.py --python   # built in Python (any version)
"""

from __future__ import annotations

import argparse

import numpy as np


def build_in_python():
    from imekf.control.config import ControllerConfig
    from imekf.inverter.config import InverterConfig
    from imekf.motor.motor_file import load_motor
    from imekf.scenarios.scenario import Scenario
    from imekf.simulation.drive import DriveConfig
    from imekf.simulation.drive_config import SensingConfig
    from imekf.simulation.profiles import Profile

    motor = load_motor("paper-2.2kw")
    drive = DriveConfig(sample_period=125e-6, inverter=InverterConfig(dead_time=0.0),
                        sensing=SensingConfig(current_noise=0.0,
                                              adc_bits=None), controller=ControllerConfig(
                                                  flux_ramp_time=0.0, magnetizing_time=0.2))
    return Scenario("magnetise-from-zero", "", motor, 2.5,
                    Profile((0.0, 0.2, 1.2), (0.0, 0.0, 1500.0)), Profile((0.0,), (0.0,)),
                    drive=drive)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python", action="store_true",
                        help="build the case in Python instead of loading the scenario")
    args = parser.parse_args()
    from imekf.scenarios.scenario import run_scenario

    if args.python:
        scenario = build_in_python()
    else:
        from imekf.scenarios.scenario_file import load_scenario

        scenario = load_scenario("magnetise-from-zero")
    result = run_scenario(scenario)
    window = result.time >= 0.2
    error = result.speed_error_rpm[window]
    angle = np.degrees(np.abs(result.flux_angle_error[window]))
    print(f"speed error RMS {np.sqrt(np.mean(error**2)):.2f} rpm, "
          f"max {np.max(np.abs(error)):.2f} rpm (t >= 0.2 s); "
          f"flux angle error max {np.max(angle):.2f} deg; "
          f"peak |i_q*| {np.max(np.abs(result.current_reference_dq[:, 1])):.2f} A; "
          f"final speed {result.speed_rpm[-1]:.1f} rpm")


if __name__ == "__main__":
    main()
