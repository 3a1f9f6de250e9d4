"""Small folders as ``imekf sweep``, ``imekf tune`` and ``imekf identify`` write them, made
here from known numbers (no run), for the tests of their pages and of ``imekf report``.

- :func:`sweep_folder`: a study of 3 x 2 grid points (``a`` x ``b``) times a facet axis
  ``c`` of 2 values (12 runs), of which the first :data:`SWEEP_FINISHED` ran (a study cut
  by ``--limit``): one failed, one diverged (its metrics NaN), one stopped with an error;
  ``study.json``, ``results.parquet`` (the command's schema and metadata), ``summary.json``
  (its numbers from :mod:`imekf.reports.sweep_report`, as the command's) and
  ``study.toml``;
- :func:`tune_folder`: ``summary.json``, ``history.csv`` (3 generations) and ``ekf.toml``;
- :func:`identify_files`: ``m.toml`` (a motor file), ``m-fits.json`` (a DC and a
  single-axis test) and ``m-fits.parquet``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from contract_check import MOTOR_TOML

from imekf.io.tables import write_table
from imekf.reports.sweep_report import metric_summary, status_counts

STUDY_HASH = "0123456789abcdef"
SWEEP_FINISHED = 10
"""Runs of the 12 in the results: the last two (a = 3, b = 20, in both panels c = 1, 2)
were not run."""
GRID = {"a": [1.0, 2.0, 3.0], "b": [10.0, 20.0], "c": [1.0, 2.0]}
METRICS = ["speed_error_rms_rpm_steady", "flux_angle_error_deg"]


def sweep_study(runs: int = 12, grid: dict | None = None, main_axes=("a", "b"),
                count: int = 1, draws: dict | None = None) -> dict:
    """The document of ``study.json``."""
    grid = GRID if grid is None else grid
    return {"name": "tiny-study", "description": "a made-up study", "imekf_version": "0.1.0",
            "hash": STUDY_HASH, "runs": runs, "grid": grid,
            "monte_carlo": {"count": count, "seed": 0, "axes": draws or {}},
            "metrics": METRICS, "main_axes": list(main_axes), "failure_tolerance_rpm": 72.0,
            "units": {"a": "percent", "b": "rpm", "c": ""}}


def sweep_rows(finished: int = SWEEP_FINISHED) -> list[dict]:
    """The rows of the runs (the last axis varies fastest, as the study's runs)."""
    rows = []
    run = 0
    for a in GRID["a"]:
        for b in GRID["b"]:
            for c in GRID["c"]:
                rows.append({"run": run, "draw": 0, "a": a, "b": b, "c": c, "status": "ok",
                             "message": "", METRICS[0]: 10 * a + b / 10 + c,
                             METRICS[1]: a * c})
                run += 1
    # a = 1: run 1 (b = 10, c = 2) failed with values; runs 2 and 3 (b = 20) without any
    rows[1].update(status="failed", message="lost control: steady speed 1 rpm against 600")
    rows[2].update(status="diverged", message="the estimate stopped being finite at t = 0.1 s",
                   **{m: math.nan for m in METRICS})
    rows[3].update(status="error", message="plant motor invalid", **{m: math.nan for m in METRICS})
    return rows[:finished]


def results_table(rows: list[dict], digest: str = STUDY_HASH) -> pa.Table:
    """The rows as the command's Parquet table (its column types and metadata)."""
    schema = pa.schema([pa.field("run", pa.int64()), pa.field("draw", pa.int64()),
                        pa.field("a", pa.float64()), pa.field("b", pa.float64()),
                        pa.field("c", pa.float64()), pa.field("status", pa.string()),
                        pa.field("message", pa.string()),
                        *(pa.field(m, pa.float64()) for m in METRICS)],
                       metadata={"imekf.study": "tiny-study", "imekf.study_hash": digest,
                                 "imekf.axis_units": json.dumps({"a": "percent"})})
    return pa.Table.from_pylist(rows, schema=schema)


def sweep_summary(table: pa.Table, runs: int = 12) -> dict:
    """``summary.json`` as the command writes it."""
    return {"study": "tiny-study", "hash": STUDY_HASH, "runs_total": runs,
            "runs_finished": table.num_rows, "status_counts": status_counts(table),
            "session": {"runs": table.num_rows, "wall_s": 1.5, "compute_s": 2.8, "workers": 2,
                        "where": "threads", "chunk_runs": 1,
                        "runs_per_s": table.num_rows / 1.5, "overhead_share": 0.07},
            "metrics": metric_summary(table, METRICS)}


def sweep_folder(folder: Path, finished: int = SWEEP_FINISHED) -> Path:
    """A sweep folder of :func:`sweep_rows` (module docstring)."""
    folder.mkdir(parents=True, exist_ok=True)
    table = results_table(sweep_rows(finished))
    (folder / "study.json").write_text(json.dumps(sweep_study(), indent=2) + "\n")
    (folder / "study.toml").write_text('[study]\nname = "tiny-study"\n# made up\n')
    pq.write_table(table, folder / "results.parquet")
    (folder / "summary.json").write_text(json.dumps(sweep_summary(table), indent=2) + "\n")
    return folder


TUNED = {"q_current": (0.3, 0.2, "A^2/s"), "q_flux": (2e-7, 1e-6, "Wb^2/s"),
         "q_speed": (900.0, 2500.0, "(rad/s)^2/s"), "r_current": (5e-4, 1e-2, "A^2"),
         "p0_current": (3e-3, 1e-2, "A^2"), "p0_flux": (4e-2, 1e-2, "Wb^2"),
         "p0_speed": (4e3, 1e2, "(rad/s)^2")}
"""Coordinate -> (tuned, base, unit)."""
HISTORY = {"generation": [1, 2, 3], "evaluations": [8, 16, 24], "elapsed_s": [0.5, 0.9, 1.3],
           "best": [6.1, 4.2, 4.6], "median": [9.5, 6.5, 5.0], "best_so_far": [6.1, 4.2, 4.2],
           "sigma": [0.9, 0.85, 0.8]}


def validation_row(setting: str, part: str, objective: float) -> dict:
    return {"setting": setting, "part": part, "from_s": 0.07 if part == "tuning" else 0.73,
            "to_s": 0.7 if part == "tuning" else 1.0, "objective": objective,
            "speed_rms_rpm": objective, "speed_max_rpm": 3 * objective,
            "speed_mean_rpm": 0.1 * objective, "mean_nis": 2.0 if setting == "tuned" else 0.4,
            "nis_above_95_share": 0.05, "log_likelihood_per_sample": 4.4,
            "flux_angle_rms_deg": None, "status": "ok"}


def tune_summary() -> dict:
    """``summary.json`` of a tuning on a log, as the command writes it."""
    return {
        "log": "drive.csv", "motor": "motulator-2.2kw", "rows": 10000, "sample_period_s": 1e-4,
        "tune_fraction": 0.7, "objective": "speed_rms", "objective_weights": [1.0, 0.1],
        "optimizer": "CMA-ES (cma)", "population": 8, "budget": 24, "seed": 1,
        "time_limit_s": None, "stop_reason": "budget", "stopped_early": False,
        "evaluations": 24, "generations": 3, "search_wall_s": 1.3, "objective_default": 6.2,
        "objective_tuned": 4.2, "improved": True, "nis_scale": 0.0225,
        "tuned": {k: {"value": v, "unit": u, "base": b} for k, (v, b, u) in TUNED.items()},
        "box_decades": {"noise": 3.0, "p0": 2.0},
        "validation": [validation_row("default", "tuning", 6.2),
                       validation_row("default", "validation", 6.7),
                       validation_row("tuned", "tuning", 4.2),
                       validation_row("tuned", "validation", 3.7)],
    }


EKF_TOML = """\
# imekf tune: made up
[ekf]
sample_period = 0.0001  # s
discretization = "zoh"
process_noise_current_density = 0.3  # A^2/s
measurement_noise = 0.0005  # A^2
"""


def tune_folder(folder: Path, summary: dict | None = None) -> Path:
    """A tune folder (module docstring)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.json").write_text(json.dumps(summary or tune_summary(), indent=2) + "\n")
    write_table(folder / "history.csv", {k: np.asarray(v, dtype=float) for k, v in
                                         HISTORY.items()})
    (folder / "ekf.toml").write_text(EKF_TOML)
    return folder


def estimate(value: float, half_width: float | None, unit: str, good: bool = True) -> dict:
    return {"value": value, "half_width": half_width, "unit": unit, "well_determined": good}


def fits_document() -> dict:
    """``m-fits.json``: a DC and a single-axis test (R_R poorly determined)."""
    return {
        "motor_file": "m.toml", "name": "t", "confidence": 0.95, "split": "equal",
        "split_description": "L_ls = L_lr", "tests": [
            {"kind": "dc", "source": "dc.csv", "residual_rms_a": 0.0215, "samples": 400,
             "parameters": {"stator_resistance": estimate(3.71, 0.05, "ohm"),
                            "voltage_error": estimate(14.3, 0.04, "V")},
             "notes": ["2 levels"]},
            {"kind": "single-axis", "source": "sa.csv", "residual_rms_a": 0.0203,
             "samples": 3000,
             "parameters": {"leakage_inductance": estimate(0.0251, 2e-5, "H"),
                            "rotor_resistance": estimate(2.05, 0.5, "ohm", good=False),
                            "magnetizing_inductance": estimate(0.2195, 4e-4, "H")},
             "notes": []}],
        "identified": {
            "stator_resistance": {**estimate(3.71, 0.05, "ohm"), "origin": "dc"},
            "leakage_inductance": {**estimate(0.0251, 2e-5, "H"), "origin": "single-axis"},
            "rotor_resistance": {**estimate(2.05, 0.5, "ohm", good=False),
                                 "origin": "single-axis"},
            "magnetizing_inductance": {**estimate(0.2195, None, "H"), "origin": "single-axis"},
            "voltage_error": {**estimate(14.3, 0.04, "V"), "origin": "dc"}},
        "notes": ["pole pairs 2 given"], "poorly_determined": ["rotor_resistance"],
    }


def fit_columns() -> dict[str, np.ndarray]:
    """``m-fits.parquet``: the DC test's 400 samples (two levels, a gap between them), the
    single-axis test's 3000 (steps)."""
    t_dc = np.concatenate([1.0 + 1e-4 * np.arange(200), 3.0 + 1e-4 * np.arange(200)])
    dc = np.concatenate([np.full(200, 2.5), np.full(200, 5.0)])
    t_sa = 1e-4 * np.arange(3000)
    sa = np.where((np.arange(3000) // 500) % 2 == 0, 1.5, 5.0)
    ripple = 0.01 * np.sin(np.arange(3400))
    return {"test": np.array(["dc"] * 400 + ["single-axis"] * 3000, dtype=object),
            "t": np.concatenate([t_dc, t_sa]),
            "measured_a": np.concatenate([dc, sa]) + ripple,
            "model_a": np.concatenate([dc, sa])}


def identify_files(folder: Path) -> Path:
    """The motor file of an identification and its fits (module docstring); returns the
    motor file."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "m.toml").write_text(MOTOR_TOML)
    (folder / "m-fits.json").write_text(json.dumps(fits_document(), indent=2) + "\n")
    write_table(folder / "m-fits.parquet", fit_columns())
    return folder / "m.toml"
