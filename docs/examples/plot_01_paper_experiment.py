"""
The paper's experiment
======================

The paper's motor, magnetised and started from standstill to 1500 rpm (50 Hz
electrical) with no load, sensorless: the EKF's speed and rotor flux against the
plant's, as in the paper's Fig. 3. This is the run of ``imekf reproduce``
(scenario ``paper-startup``), here from Python.
"""

import matplotlib.pyplot as plt
import numpy as np

from imekf import load_scenario, run_scenario
from imekf.metrics.drive import drive_metrics

scenario = load_scenario("paper-startup")
result = run_scenario(scenario)
metrics = drive_metrics(result, steady_window=scenario.steady_window)
print(f"steady-state speed error RMS {metrics['speed_error_rms_rpm_steady']:.2f} rpm")
print(f"flux ripple {metrics['flux_magnitude_ripple_percent']:.3f} %")

# %%
# Speed: the reference, the plant's and the EKF's estimate (rpm).
fig, (ax_speed, ax_flux) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
ax_speed.plot(result.time, result.speed_reference_rpm, "k--", lw=1, label="reference")
ax_speed.plot(result.time, result.speed_rpm, label="true")
ax_speed.plot(result.time, result.estimated_speed_rpm, label="EKF")
ax_speed.set_ylabel("speed, rpm")
ax_speed.legend()
# the rotor flux's alpha and beta components, true and estimated (Wb)
ax_flux.plot(result.time, result.rotor_flux[:, 0], label=r"$\psi_{r\alpha}$ true")
ax_flux.plot(result.time, result.estimated_flux[:, 0], "--", label=r"$\psi_{r\alpha}$ EKF")
ax_flux.plot(result.time, np.hypot(*result.estimated_flux.T), label=r"$|\psi_r|$ EKF")
ax_flux.set_xlabel("time, s")
ax_flux.set_ylabel("rotor flux, Wb")
ax_flux.legend(loc="lower right")
fig.tight_layout()
