"""
Identify, then estimate
=======================

The motor's parameters from three identification runs of its inverter (a DC test, a
single-axis standstill test, a no-load run; here simulated on the paper's motor with
2 us of dead time), then the EKF run with the identified motor over a drive's log,
against the EKF with the true motor. ``imekf identify dc.csv single-axis.csv
no-load.csv --out my-motor.toml`` does the first part from files.
"""

import matplotlib.pyplot as plt

from imekf import DriveConfig, EkfConfig, Profile, load_motor, run_ekf, simulate_drive
from imekf.identify import runs, session

true_motor = load_motor("paper-2.2kw")
logs = [runs.dc_test_log(true_motor, dead_time=2e-6),
        runs.standstill_test_log(true_motor, dead_time=2e-6),
        runs.no_load_log(true_motor)]
found = session.identify(logs, pole_pairs=true_motor.pole_pairs,
                         inertia=true_motor.inertia)
for name, estimate in found.parameters.items():
    print(f"{name:<24} {estimate.value:.5g}")
identified = found.motor

# %%
# A drive's record on the true motor (start to 1000 rpm), estimated with both motors.
speed = Profile.ramp(start_time=0.4, end_time=1.0, start_value=0.0, end_value=1000.0)
drive = simulate_drive(plant_motor=true_motor, config=DriveConfig(), speed_reference=speed,
                       load_torque=0.0, duration=1.5)
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(drive.time, drive.speed_rpm, "k", lw=1, label="true")
for label, motor in (("EKF, true motor", true_motor), ("EKF, identified motor", identified)):
    estimate = run_ekf(motor=motor, stator_voltage=drive.applied_voltage,
                       stator_current=drive.sampled_current, config=EkfConfig())
    steady = drive.time > 1.2
    error = estimate.speed_rpm[steady] - drive.speed_rpm[steady]
    print(f"{label}: steady speed error {abs(error).mean():.2f} rpm mean")
    ax.plot(drive.time, estimate.speed_rpm, "--", label=label)
ax.set_xlabel("time, s")
ax.set_ylabel("speed, rpm")
ax.legend()
fig.tight_layout()
