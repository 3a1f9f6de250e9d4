"""Studies of many runs: parameter detuning, operating points, noise Monte Carlo.

A study file (:mod:`imekf.sweep.study_file`) names a base scenario (or a log),
grid and Monte Carlo axes and the metrics to keep; :func:`sweep` runs it on
this machine's cores or on a Dask cluster and returns one row per run.

Example (a notebook)::

    from imekf.sweep import load_study, sweep

    table = sweep(load_study("detuning-rr-lm"), limit=20)   # a pyarrow.Table
    frame = table.to_pandas()                                # if pandas is installed
"""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa

from imekf.sweep.execute import SweepOutcome, run_study
from imekf.sweep.study import Study
from imekf.sweep.study_file import load_study, study_names, study_path


def sweep(study: Study | str | Path, out: str | Path | None = None, **options) -> pa.Table:
    """Run a study and return its table (one row per run, sorted by run).

    Parameters
    ----------
    study : Study, str or Path
        A loaded study, a shipped study's name or a study file.
    out : path, optional
        Output folder to keep the parts and results in (see
        :mod:`imekf.sweep.execute`); None: in memory only.
    **options
        ``limit``, ``resume``, ``scheduler``, ``workers``, ``mode``, ``chunk``,
        ``progress``, ``note`` of :func:`imekf.sweep.execute.run_study`; ``limit`` and
        ``allow_large`` also reach :func:`load_study` when ``study`` is not loaded.

    Returns
    -------
    pyarrow.Table
        Columns run, draw, each axis, status, message and each metric.
    """
    allow_large = options.pop("allow_large", False)
    if not isinstance(study, Study):
        study = load_study(study, allow_large=allow_large, limit=options.get("limit"))
    return run_study(study, out, **options).table


__all__ = ["Study", "SweepOutcome", "load_study", "run_study", "study_names", "study_path",
           "sweep"]
