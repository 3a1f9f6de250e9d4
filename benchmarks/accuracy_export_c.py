"""The exported C (float32, float64) against the Python kernel on a drive log: the
figures of docs/export-c.md.

    python benchmarks/accuracy_export_c.py [--json out.json]

The log is ``imekf simulate reversal --estimator ekf`` (4 s, motulator-2.2kw: start-up to 1000 rpm,
25 % load step at 0.9 s, reversal to -1000 rpm from 1.8 to 2.8 s), its alpha-beta
voltage and current columns run through ``run_ekf`` and through the C built as a host
shared library (ctypes, as tests/export do), default EkfConfig. Also the open-loop
loaded log of tests/sim_data.py (noisy 12-bit ADC, filter started from zero).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "export"))

from c_helpers import CFilter, rpm  # noqa: E402
from sim_data import loaded_steady_state_log  # noqa: E402

from imekf.cli.main import main as imekf  # noqa: E402
from imekf.estimators.ekf import EkfConfig, run_ekf  # noqa: E402
from imekf.export import c_code, toolchain  # noqa: E402
from imekf.logs.reading import read_log  # noqa: E402
from imekf.motor.motor_file import load_motor  # noqa: E402


def compare(c_filter, motor, voltage, current, discretization, phases):
    states, status, _, _ = c_filter.run(voltage, current)
    result = run_ekf(motor, voltage, current, EkfConfig(discretization=discretization))
    py = np.column_stack([result.stator_current, result.rotor_flux, result.electrical_speed])
    out = {"all_ok": bool((status == 0).all()),
           "max_relative_state_difference": float(
               (np.abs(states - py).max(0) / np.abs(py).max(0)).max())}
    speed = np.abs(rpm(states[:, 4] - py[:, 4]))
    flux = (np.abs(np.hypot(states[:, 2], states[:, 3]) - result.flux_magnitude)
            / result.flux_magnitude.max())
    t = np.arange(len(voltage)) * 1e-4
    for name, (start, stop) in phases.items():
        rows = (t >= start) & (t < stop)
        out[name] = {"speed_rpm": float(speed[rows].max()), "flux_percent": 100 * float(
            flux[rows].max())}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json")
    args = parser.parse_args()
    motor = load_motor("motulator-2.2kw")
    report = {}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "reversal"
        imekf(["simulate", "reversal", "--estimator", "ekf", "--out", str(out), "--no-progress",
               "--no-figures", "--no-html"])
        log = read_log(out / "log.csv")
        noisy_u, noisy_i, _ = loaded_steady_state_log(motor, 7.0, 0.6)
        for precision in c_code.PRECISIONS:
            for discretization in ("zoh", "euler"):
                folder = Path(tmp) / f"{precision}-{discretization}"
                folder.mkdir()
                config = EkfConfig(discretization=discretization)
                for name, text in c_code.generate_c(motor, config, precision).items():
                    (folder / name).write_text(text)
                c_filter = CFilter(toolchain.build_shared_library(folder, folder / "lib.so"),
                                   precision)
                key = f"{precision} {discretization}"
                report[key] = {
                    "reversal": compare(c_filter, motor, log.stator_voltage, log.stator_current,
                                        discretization, {"start-up": (0, 0.9),
                                                         "load step": (0.9, 1.8),
                                                         "reversal": (1.8, 4.0)}),
                    "noisy": compare(c_filter, motor, noisy_u, noisy_i, discretization,
                                     {"first 0.1 s": (0, 0.1), "after 0.1 s": (0.1, 1.0)}),
                }
                print(key, json.dumps(report[key]))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
