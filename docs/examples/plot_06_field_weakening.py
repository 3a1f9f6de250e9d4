"""
Field weakening
===============

Above rated speed the inverter's voltage runs out: the drive lowers the flux reference
so that the back-EMF stays within it, and the EKF keeps estimating speed and flux in the
weakened field. The shipped scenario ``field-weakening`` (``imekf simulate
field-weakening``).
"""

import matplotlib.pyplot as plt
import numpy as np

from imekf import load_scenario, run_scenario

scenario = load_scenario("field-weakening")
result = run_scenario(scenario)
print(f"{scenario.description}")
top = int(np.argmax(result.speed_rpm))
print(f"top speed {result.speed_rpm[top]:.0f} rpm, rotor flux there "
      f"{np.hypot(*result.rotor_flux[top]):.3f} Wb, "
      f"EKF speed error there {result.estimated_speed_rpm[top] - result.speed_rpm[top]:+.1f} rpm")

# %%
# Speed (rpm) and the rotor flux magnitude (Wb): reference, true and estimated.
fig, (ax_speed, ax_flux) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
ax_speed.plot(result.time, result.speed_reference_rpm, "k--", lw=1, label="reference")
ax_speed.plot(result.time, result.speed_rpm, label="true")
ax_speed.plot(result.time, result.estimated_speed_rpm, label="EKF")
ax_speed.set_ylabel("speed, rpm")
ax_speed.legend()
ax_flux.plot(result.time, result.flux_reference, "k--", lw=1, label="reference")
ax_flux.plot(result.time, np.hypot(*result.rotor_flux.T), label="true")
ax_flux.plot(result.time, np.hypot(*result.estimated_flux.T), label="EKF")
ax_flux.set_xlabel("time, s")
ax_flux.set_ylabel("rotor flux, Wb")
ax_flux.legend()
fig.tight_layout()
