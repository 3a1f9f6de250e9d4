"""Write a drive log with measured speed for ``imekf tune`` (closed-loop simulation).

The self-consistent 2.2 kW motor under the sensorless drive (12-bit ADC with the
drive's default current noise): magnetise, start to 1000 rpm, up to rated speed,
rated load on and off, down to 500 rpm. The log holds what a DSP would: the
applied alpha-beta voltage, the ADC currents and the (true) speed as an encoder
would give it.

    python benchmarks/tune_log.py OUT.csv [DURATION_S [SEED]]  # default 4 s = 40,000 rows, seed 3
"""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np

from imekf.io.tables import write_table
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario
from imekf.simulation.profiles import Profile


def drive_log(duration: float = 4.0, seed: int = 3) -> dict[str, np.ndarray]:
    """Columns of the log: t, u_alpha, u_beta, i_alpha, i_beta, speed_rpm."""
    base = load_scenario("load-step")
    f = duration / 4.0
    scenario = replace(
        base, duration=duration, steady_window=0.25 * f,
        speed_reference=Profile(times=(0.0, 0.3 * f, 0.8 * f, 1.4 * f, 3.2 * f, 3.6 * f),
                                values=(0.0, 0.0, 1000.0, 1438.0, 1438.0, 500.0)),
        load_torque=Profile(times=(0.0, 1.8 * f, 1.81 * f, 2.6 * f, 2.61 * f),
                            values=tuple(v * base.motor.rated_torque
                                         for v in (0.0, 0.0, 0.8, 0.8, 0.0))),
    ).with_drive(seed=seed)
    result = run_scenario(scenario)
    return {"t": result.time, "u_alpha": result.applied_voltage[:, 0],
            "u_beta": result.applied_voltage[:, 1], "i_alpha": result.sampled_current[:, 0],
            "i_beta": result.sampled_current[:, 1], "speed_rpm": result.speed_rpm}


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "tune-log.csv"
    duration = float(sys.argv[2]) if len(sys.argv) > 2 else 4.0
    seed = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    columns = drive_log(duration, seed)
    write_table(out, columns)
    print(f"{out}: {len(columns['t'])} rows, {duration:g} s")
