"""A short closed-loop drive log with measured speed for the tune tests."""

from dataclasses import replace

import numpy as np

from imekf.io.tables import write_table
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario
from imekf.simulation.profiles import Profile


def drive_log_columns(duration: float = 1.5, seed: int = 5) -> dict[str, np.ndarray]:
    """Start to 900 rpm, a load step, then 600 rpm: t, u, i (alpha-beta), speed_rpm."""
    base = load_scenario("load-step")
    torque = base.motor.rated_torque
    scenario = replace(
        base, duration=duration, steady_window=0.2,
        speed_reference=Profile(times=(0.0, 0.1, 0.5, 1.1, 1.3),
                                values=(0.0, 0.0, 900.0, 900.0, 600.0)),
        load_torque=Profile(times=(0.0, 0.7, 0.71), values=(0.0, 0.0, 0.7 * torque)),
    ).with_drive(seed=seed)
    r = run_scenario(scenario)
    return {"t": r.time, "u_alpha": r.applied_voltage[:, 0], "u_beta": r.applied_voltage[:, 1],
            "i_alpha": r.sampled_current[:, 0], "i_beta": r.sampled_current[:, 1],
            "speed_rpm": r.speed_rpm}


def write_drive_log(path, columns) -> None:
    write_table(path, columns)
