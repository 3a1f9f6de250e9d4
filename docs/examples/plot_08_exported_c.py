"""
The exported C against Python
=============================

``imekf export-c`` writes the filter as C99 for the drive's microcontroller, with an
example program that runs a log through it the way an interrupt routine would. Here it
is built with the host's gcc (``make``), run over a log of ``imekf simulate load-step``
(2 s), and its speed estimate set against the Python kernel's on the same log, at the
precision exported (float32, the default; float64 agrees to about 1e-9).
"""

import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from imekf import EkfConfig, load_motor, read_log, run_ekf

folder = Path(tempfile.mkdtemp())


def imekf(*args: str) -> None:
    """Run an ``imekf`` command, as from the shell."""
    subprocess.run([sys.executable, "-m", "imekf.cli.main", *args],
                   check=True, stdout=subprocess.DEVNULL, cwd=folder)


imekf("simulate", "load-step", "--duration", "2", "--out", "run", "--no-html", "--no-progress")
imekf("export-c", "--motor", "motulator-2.2kw", "--out", "ekf-c")
subprocess.run(["make", "-s", "-C", "ekf-c"], check=True, cwd=folder,
               stdout=subprocess.DEVNULL)
with open(folder / "estimates.csv", "w") as out:
    subprocess.run(["./ekf-c/example", "run/log.csv"], check=True, cwd=folder, stdout=out)
c_columns = np.genfromtxt(folder / "estimates.csv", delimiter=",", names=True)

log = read_log(folder / "run" / "log.csv")
python = run_ekf(motor=load_motor("motulator-2.2kw"), stator_voltage=log.stator_voltage,
                 stator_current=log.stator_current, config=EkfConfig())
difference = c_columns["speed_rpm_hat"] - python.speed_rpm
print(f"C (float32) against Python: speed within {np.abs(difference).max():.3f} rpm")

# %%
# Both speed estimates (rpm), and their difference.
fig, (ax_speed, ax_diff) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
ax_speed.plot(log.time, python.speed_rpm, label="Python kernel")
ax_speed.plot(log.time, c_columns["speed_rpm_hat"], "--", label="exported C")
ax_speed.set_ylabel("speed, rpm")
ax_speed.legend()
ax_diff.plot(log.time, difference)
ax_diff.set_xlabel("time, s")
ax_diff.set_ylabel("C - Python, rpm")
fig.tight_layout()
