"""
Tuning Q, R and P0 on a log
===========================

``imekf tune`` searches the EKF's noise settings by CMA-ES on a log with measured
speed and scores the result on the held-out part of the log. Here a short log (3 s
of ``imekf simulate load-step``) and a small budget (4 generations of 8 candidates;
the command's default is 50 of 32), from Python.
"""

import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from imekf import load_motor, read_log
from imekf.tune import LogSource, Objective, tune_log

folder = Path(tempfile.mkdtemp())
subprocess.run([sys.executable, "-m", "imekf.cli.main", "simulate", "load-step",
                "--duration", "3", "--out", str(folder / "run"), "--no-html", "--no-progress"],
               check=True, stdout=subprocess.DEVNULL)
log = read_log(folder / "run" / "log.csv")
source = LogSource(load_motor("motulator-2.2kw"), log.stator_voltage, log.stator_current,
                   log.measured_speed_rpm, log.sample_period)
outcome = tune_log(source, Objective("speed_rms"), budget=32, population=8, seed=1)
for setting in ("default", "tuned"):
    scores = outcome.row(setting)
    print(f"{setting}: speed error RMS on the held-out part "
          f"{scores['speed_rms_rpm']:.2f} rpm, mean NIS {scores['mean_nis']:.2f}")

# %%
# The best objective (speed error RMS on the tuning part, rpm) per generation.
history = outcome.run.history
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot([row["generation"] for row in history], [row["best_so_far"] for row in history], "o-",
        label="best so far")
ax.plot([row["generation"] for row in history], [row["median"] for row in history], "s--",
        label="median of the generation")
ax.legend()
ax.set_xlabel("generation")
ax.set_ylabel("best speed error RMS, rpm")
fig.tight_layout()
