"""
The warm motor
==============

A warm motor's resistances are above the nameplate's: here the plant's R_r is 1.5
times and R_s 1.3 times the drive's values (scenario ``hot-motor-estimated``). The
estimator ``ekf-rs-rr`` carries both as states of its own and tracks them sensorless;
R_r is observable only with the drive's small flux injection (0.5 A at 5 Hz on the
flux current). ``imekf simulate hot-motor-estimated --estimator ekf-rs-rr`` runs the same.
"""

import matplotlib.pyplot as plt

from imekf import load_scenario, run_scenario

scenario = load_scenario("hot-motor-estimated").with_drive(estimator={"name": "ekf-rs-rr"})
result = run_scenario(scenario)
plant = scenario.plant_motor

# %%
# Each resistance estimated (ohm) against the warm plant's and the nominal value.
extras = result.extra_states
fig, axes = plt.subplots(len(extras), 1, sharex=True, figsize=(7, 2.5 * len(extras)))
for ax, (key, values) in zip(axes, extras.items(), strict=True):
    truth, nominal = getattr(plant, key), getattr(scenario.motor, key)
    print(f"{key}: final estimate {values[-1]:.3f} ohm, warm plant {truth:.3f} ohm, "
          f"nominal {nominal:.3f} ohm")
    ax.plot(result.time, values, label="ekf-rs-rr")
    ax.axhline(truth, color="k", ls="--", lw=1, label="warm plant")
    ax.axhline(nominal, color="grey", ls=":", lw=1, label="nominal")
    ax.set_ylabel(f"{key.replace('_', ' ')}, ohm")
    ax.legend(loc="lower right")
axes[-1].set_xlabel("time, s")
fig.tight_layout()
