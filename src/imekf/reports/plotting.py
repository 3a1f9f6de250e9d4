"""Matplotlib set-up shared by the reports: a non-interactive backend and atomic saving."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.backend_bases import FigureCanvasBase  # noqa: E402

from imekf.io.atomic import atomic_write  # noqa: E402

FIGURE_SUFFIXES = tuple(sorted("." + k for k in FigureCanvasBase.get_supported_filetypes()))
"""File suffixes matplotlib can save a figure as (``.png``, ``.pdf``, ``.svg``, ...)."""


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    """Save a figure atomically (the format follows the suffix) and close it."""
    path = Path(path)
    with atomic_write(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


__all__ = ["FIGURE_SUFFIXES", "plt", "save_figure"]
