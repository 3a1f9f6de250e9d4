"""The output folder of ``imekf tune``: its files written together at the end, all or none."""

from __future__ import annotations

import json
import math
from pathlib import Path

from imekf.estimators.ekf import EkfConfig
from imekf.io.atomic import FileSet
from imekf.io.tables import write_table
from imekf.reports.tune_report import VALIDATION_COLUMNS, plot_convergence
from imekf.tune.space import COORDINATES, UNITS

#: The files ``imekf tune`` writes in its folder.
OUTPUT_FILES = ("ekf.toml", "validation.csv", "history.csv", "convergence.png",
                "summary.json")


def _toml_value(value) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"cannot write {value!r} to an EKF file")
    return repr(value)


def ekf_toml(config: EkfConfig, header: str, per_second: dict[str, float]) -> str:
    """An EKF configuration file (one ``[ekf]`` table) that ``imekf estimate --config``
    and a scenario's ``[ekf]`` table accept, with the tuned per-second values as comments."""
    period = config.resolved_sample_period
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += [
        "# The *_density keys below are the tuned spectral densities (per second); the",
        "# EKF's Q per step is density x sample_period, here:",
    ]
    lines += [f"#   {name} x T = {per_second[name] * period:.6g} {UNITS[name].removesuffix('/s')}"
              for name in COORDINATES if name.startswith("q_")]
    lines += [
        "", "[ekf]",
        f"sample_period = {_toml_value(period)}  # s",
        f"discretization = {_toml_value(config.discretization)}",
        f"process_noise_current_density = {_toml_value(config.process_noise_current_density)}"
        "  # A^2/s",
        f"process_noise_flux_density = {_toml_value(config.process_noise_flux_density)}"
        "  # Wb^2/s",
        f"process_noise_speed_density = {_toml_value(config.process_noise_speed_density)}"
        "  # (electrical rad/s)^2/s",
        f"measurement_noise = {_toml_value(config.measurement_noise)}  # A^2",
        f"initial_covariance = {_toml_value(config.initial_covariance)}  "
        "# A^2, A^2, Wb^2, Wb^2, (rad/s)^2",
        f"initial_state = {_toml_value(config.initial_state)}  # A, A, Wb, Wb, rad/s",
    ]
    return "\n".join(lines) + "\n"


def _json_safe(value):
    """NaN and inf as null (JSON has no such numbers), numpy scalars as Python ones."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_outputs(folder: str | Path, *, config: EkfConfig, header: str,
                  per_second: dict[str, float], validation: list[dict], history: list[dict],
                  base_value: float, objective_label: str, summary: dict,
                  title: str = "", replace_folder: bool = False) -> dict[str, Path]:
    """Write the tuning's files in ``folder`` (created if missing); return their paths.

    The files are one :class:`~imekf.io.atomic.FileSet`: a full disk, Ctrl-C or SIGTERM
    while they are written leaves none of them (and the folder as it was). With
    ``replace_folder`` an earlier folder there is replaced whole.
    """
    folder = Path(folder)
    paths = {name: folder / name for name in OUTPUT_FILES}
    names = [name for name, _ in VALIDATION_COLUMNS]
    text = ("setting", "part", "scenario", "status")
    keys = ["generation", "evaluations", "elapsed_s", "best", "median", "best_so_far", "sigma"]
    with FileSet() as files:
        files.folder(folder, replace=replace_folder)
        with files.writing(paths["validation.csv"]) as temp:
            write_table(temp, {name: [row.get(name, "" if name in text else float("nan"))
                                      for row in validation] for name in names})
        with files.writing(paths["history.csv"]) as temp:
            write_table(temp, {k: [float(r[k]) for r in history] for k in keys})
        with files.writing(paths["convergence.png"]) as temp:
            plot_convergence(history, base_value, temp, objective_label, title)
        files.write_text(paths["summary.json"],
                         json.dumps(_json_safe(summary), indent=2, allow_nan=False) + "\n")
        files.write_text(paths["ekf.toml"], ekf_toml(config, header, per_second))
    return paths
