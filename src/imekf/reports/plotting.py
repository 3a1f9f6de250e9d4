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


def save_figure(fig, path: str | Path, dpi: int = 120, laid_out: bool = False) -> Path:
    """Save a figure atomically (the format follows the suffix) and close it: whole when
    it is ``laid_out`` (``fig.tight_layout()`` done), else trimmed to what is drawn
    (``bbox_inches="tight"``, which draws it twice: about 0.3 s more for a figure of ten
    panels)."""
    path = Path(path)
    with atomic_write(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches=None if laid_out else "tight")
    plt.close(fig)
    return path


__all__ = ["FIGURE_SUFFIXES", "plt", "save_figure"]
