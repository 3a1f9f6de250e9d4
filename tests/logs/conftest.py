"""Helpers for the imekf.io tests: small synthetic logs written as CSV text."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest

SAMPLE_PERIOD = 1e-4  # s


def log_columns(
    n: int = 20, *, layout: str = "alpha-beta", speed: bool = True, dt: float = SAMPLE_PERIOD
) -> dict[str, np.ndarray]:
    """Synthetic 50 Hz voltages (V) and currents (A) sampled every ``dt`` s."""
    t = np.arange(n) * dt
    angle = 2 * math.pi * 50.0 * t
    columns: dict[str, np.ndarray] = {"t": t}
    if layout in ("alpha-beta", "both"):
        columns["u_alpha"] = 300.0 * np.cos(angle)
        columns["u_beta"] = 300.0 * np.sin(angle)
        columns["i_alpha"] = 5.0 * np.cos(angle - 0.4)
        columns["i_beta"] = 5.0 * np.sin(angle - 0.4)
    if layout in ("phase", "both"):
        for quantity, amplitude, shift, offset in (("u", 300.0, 0.0, 7.0), ("i", 5.0, 0.4, 0.1)):
            for k, phase in enumerate("abc"):
                # ``offset`` is a zero-sequence part that the Clarke transform removes.
                columns[f"{quantity}_{phase}"] = (
                    amplitude * np.cos(angle - shift - 2 * math.pi * k / 3) + offset
                )
    if speed:
        columns["speed_rpm"] = np.linspace(1400.0, 1500.0, n)
    return columns


def as_cells(columns: Mapping[str, Sequence[float]]) -> dict[str, list[str]]:
    """The CSV text of every value (shortest round-trip repr), editable per cell."""
    return {name: [repr(float(v)) for v in values] for name, values in columns.items()}


def csv_text(cells: Mapping[str, Sequence[str]], header: Sequence[str] | None = None) -> str:
    """Render cells as CSV: a header line, then one line per row."""
    names = list(header) if header is not None else list(cells)
    rows = zip(*cells.values(), strict=True)
    return "\n".join([",".join(names), *(",".join(row) for row in rows)]) + "\n"


class LogFiles:
    """Writes test logs into a temporary directory (and builds their content)."""

    columns = staticmethod(log_columns)
    cells = staticmethod(as_cells)

    def __init__(self, directory: Path) -> None:
        self.directory = directory

    def write_text(self, text: str, name: str = "log.csv") -> Path:
        path = self.directory / name
        path.write_text(text, encoding="utf-8")
        return path

    def write_cells(
        self,
        cells: Mapping[str, Sequence[str]],
        name: str = "log.csv",
        header: Sequence[str] | None = None,
    ) -> Path:
        return self.write_text(csv_text(cells, header), name)

    def write(self, name: str = "log.csv", **kwargs: object) -> Path:
        return self.write_cells(as_cells(log_columns(**kwargs)), name)  # type: ignore[arg-type]


@pytest.fixture
def logs(tmp_path: Path) -> LogFiles:
    return LogFiles(tmp_path)
