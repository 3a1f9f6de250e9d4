"""
Estimating a log
================

A drive's log (time, applied alpha-beta voltage, sampled currents) run through the
EKF, as ``imekf estimate log.csv --motor motulator-2.2kw`` does. The log here is the
one ``imekf simulate load-step`` writes (what the drive's processor saw, shortened
to 2 s); a log of your own drive is read the same way (CSV or Parquet).
"""

import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from imekf import EkfConfig, load_motor, read_log, run_ekf

folder = Path(tempfile.mkdtemp())
subprocess.run([sys.executable, "-m", "imekf.cli.main", "simulate", "load-step",
                "--duration", "2", "--out", str(folder / "run"), "--no-html", "--no-progress"],
               check=True, stdout=subprocess.DEVNULL)
log = read_log(folder / "run" / "log.csv")
print(f"{len(log.time)} samples at {log.sample_period * 1e6:.0f} us")

motor = load_motor("motulator-2.2kw")
estimate = run_ekf(motor=motor, stator_voltage=log.stator_voltage,
                   stator_current=log.stator_current, config=EkfConfig())
print(f"mean NIS {estimate.mean_nis:.2f}")

# %%
# The estimated speed against the measured one the log also holds, and the
# normalised innovation squared (2 on average for a filter whose R fits).
fig, (ax_speed, ax_nis) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
ax_speed.plot(log.time, log.measured_speed_rpm, label="measured")
ax_speed.plot(log.time, estimate.speed_rpm, label="EKF")
ax_speed.set_ylabel("speed, rpm")
ax_speed.legend()
ax_nis.semilogy(log.time, estimate.nis, lw=0.5)
ax_nis.set_xlabel("time, s")
ax_nis.set_ylabel("NIS")
fig.tight_layout()
