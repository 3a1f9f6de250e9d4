"""Tiny studies for the sweep tests: short runs of the 2.2 kW motor."""

from pathlib import Path

BASE = """
[scenario]
name = "tiny-base"
description = "short start with load"
motor = "motulator-2.2kw"
duration = 0.6
steady_window = 0.1

[scenario.speed_reference]
times = [0.0, 0.2, 0.4]
values = [0.0, 0.0, 600.0]

[scenario.load_torque]
times = [0.0, 0.45, 0.451]
values = [0.0, 0.0, 0.5]
unit = "rated"
"""

STUDY = """
[study]
name = "tiny"
description = "tiny detuning study"
scenario = "base.toml"
metrics = ["speed_error_rms_rpm_steady", "flux_estimation_error_percent"]

[axes]
"estimator.Rr" = { linspace = [-20.0, 20.0, 3] }
"estimator.Lm" = [-10.0, 10.0]

[monte_carlo]
count = 2
seed = 7
[monte_carlo.axes]
seed = { distribution = "integers", low = 0, high = 1000 }
"""


def write_study(folder: Path, study: str = STUDY, base: str = BASE) -> Path:
    (folder / "base.toml").write_text(base)
    path = folder / "study.toml"
    path.write_text(study)
    return path
