"""Sub-commands beyond ``motor`` (estimate, simulate, reproduce, compare) register here."""

from __future__ import annotations


def register(sub) -> None:
    """Add the sub-command parsers to ``sub`` (an argparse sub-parsers action)."""
