"""Identification accuracy on the plant: designed tests, running log, dead time, round trip.

    python benchmarks/accuracy_identify.py

Logs from imekf's own plant (12-bit ADC, 0.02 A noise; standstill runs with a
switched inverter and 2 us dead time), made by imekf.identify.runs with the
test lengths of tests/identify/conftest.py. Prints the relative errors of the
inverse-Gamma parameters against the plant's, the 95 % interval half-widths,
and the round trip of docs/identify.md.
"""

from __future__ import annotations

import numpy as np

from imekf.identify import runs
from imekf.identify.circuit import InverseGamma
from imekf.identify.designed import fit_dc, fit_mechanics
from imekf.identify.session import INVERSE_GAMMA_KEYS, identify
from imekf.motor.motor_file import load_motor
from imekf.simulation.drive import DriveConfig, simulate_drive
from imekf.simulation.profiles import Profile

SHORT = {"stator_resistance": "Rs", "rotor_resistance": "R_R", "leakage_inductance": "Lsig",
         "magnetizing_inductance": "L_M"}
SPLIT = {"motulator-2.2kw": "inverse-gamma", "simscape-4kw": "equal", "paper-2.2kw": "equal"}


def _row(label, result, truth):
    cells = []
    for key in INVERSE_GAMMA_KEYS:
        e = result[key]
        err = 100 * (e.value / getattr(truth, key) - 1)
        cells.append(f"{SHORT[key]} {err:+6.2f} % (+-{100 * e.relative_half_width:.2f})")
    print(f"{label:34} " + "  ".join(cells))


def _steady_error(plant, model):
    speed = Profile((0.4, 1.4), (0.0, 1000.0))
    load = Profile((0.0, 1.6, 1.6001), (0.0, 0.0, 0.5 * plant.rated_torque))
    result = simulate_drive(plant, DriveConfig(), speed, load, 2.4, model_motor=model)
    steady = result.time > 1.9
    return float(np.sqrt(np.mean(result.speed_error_rpm[steady] ** 2)))


def main() -> None:
    print("relative error of the identified inverse-Gamma parameters (95 % half-width)")
    for name in ("motulator-2.2kw", "simscape-4kw", "paper-2.2kw"):
        motor = load_motor(name)
        truth = InverseGamma.from_motor(motor)
        tau = motor.rotor_time_constant
        dc = runs.dc_test_log(motor, hold=max(1.0, 6 * tau), dead_time=2e-6)
        sa = runs.standstill_test_log(motor, duration=max(2.0, 6 * tau),
                                      dwells=(0.002, max(0.3, 1.2 * tau)), dead_time=2e-6)
        nl = runs.no_load_log(motor)
        designed = identify([dc, sa, nl], pole_pairs=motor.pole_pairs, inertia=motor.inertia,
                            rated=motor.rated, split=SPLIT[name])
        _row(f"{name} designed (2 us dead time)", designed.parameters, truth)
        u0 = fit_dc(dc).parameters["voltage_error"].value
        print(f"{'':34} voltage error {u0:.3f} V (expected (4/3) u_dc t_d / T = "
              f"{4 / 3 * round(np.sqrt(2) * motor.rated.voltage) * 0.02:.3f} V); residual RMS "
              + ", ".join(f"{f.kind} {f.residual_rms:.4f} A" for f in designed.fits))
        mech = fit_mechanics(runs.no_load_log(motor, with_speed=True), designed.circuit,
                             motor.pole_pairs)
        print(f"{'':34} no-load start-up with speed_rpm: J {mech['inertia'].value:.5f} "
              f"(plant {motor.inertia:.5f}) kg m^2, B {mech['friction'].value:.6f} "
              f"(plant {motor.friction:.6f}) N m s/rad")
        load = 0.25 if name == "paper-2.2kw" else 0.8
        running = identify([runs.running_log(motor, load=load)], inertia=motor.inertia)
        _row(f"{name} running log (load {load:g})", running.parameters, truth)
        if name == "motulator-2.2kw":
            true_error = _steady_error(motor, motor)
            identified = _steady_error(motor, designed.motor)
            print(f"{'':34} round trip: steady speed error {identified:.3f} rpm RMS with the "
                  f"identified file, {true_error:.3f} rpm with the true parameters "
                  f"(ratio {identified / true_error:.3f})")


if __name__ == "__main__":
    main()
