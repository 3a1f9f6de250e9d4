"""
A detuning sweep
================

How wrong may the drive's rotor resistance and magnetizing inductance be? The shipped
study ``detuning-rr-lm`` (``imekf sweep detuning-rr-lm``) gives the EKF and the
controller R_r and L_m off by -30 to +30 % against the real motor, 507 runs. Here a
small part of it: 5 values of the R_r error, 3 of the L_m error, at 800 rpm with rated
load (15 runs of 3 s).
"""

from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np

from imekf.sweep import load_study, sweep

study = load_study("detuning-rr-lm")
small = replace(study, grid={"estimator.Rr": (-30.0, -15.0, 0.0, 15.0, 30.0),
                             "estimator.Lm": (-20.0, 0.0, 20.0), "speed": (800.0,)})
table = sweep(small).to_pydict()
print(f"{len(table['estimator.Rr'])} runs")

# %%
# The steady-state speed error (mean, rpm) against the R_r error, one line per L_m error.
fig, ax = plt.subplots(figsize=(6, 3.5))
rr = np.array(table["estimator.Rr"])
lm = np.array(table["estimator.Lm"])
error = np.array(table["speed_error_mean_rpm_steady"], dtype=float)
for value in sorted(set(lm)):
    chosen = lm == value
    order = np.argsort(rr[chosen])
    ax.plot(rr[chosen][order], error[chosen][order], "o-", label=f"L_m error {value:+.0f} %")
ax.axhline(0.0, color="k", lw=0.5)
ax.set_xlabel("R_r error of the drive's model, %")
ax.set_ylabel("steady speed error (mean), rpm")
ax.legend()
fig.tight_layout()
