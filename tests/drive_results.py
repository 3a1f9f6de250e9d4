"""Made-up drive runs for tests of what reads a DriveResult (metrics, reports)."""

import dataclasses

import numpy as np

from imekf.simulation.drive import DriveResult


def made_result(rows: int, given: dict) -> DriveResult:
    """A DriveResult of ``rows`` rows: the ``given`` fields, every other array zero
    (shape (rows, 2) for the two-column quantities, else (rows,))."""
    values = {}
    for f in dataclasses.fields(DriveResult):
        if f.name in given:
            values[f.name] = given[f.name]
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            two = f.name.endswith(("_dq", "current", "voltage"))
            values[f.name] = np.zeros((rows, 2)) if two else np.zeros(rows)
    return DriveResult(**values)
