"""What the tests of the docs share: the logs of docs/identify.md, made by its Python."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from doc_pages import python_blocks


@pytest.fixture(scope="session")
def identification_logs(tmp_path_factory) -> Path:
    """docs/identify.md's Python, run as printed: a folder with its dc.csv,
    single-axis.csv and no-load.csv (the logs its commands read)."""
    (block,) = [b for key, b in python_blocks().items() if key.startswith("docs/identify.md")]
    folder = tmp_path_factory.mktemp("identification-logs")
    # in a process of its own, as a user runs it
    subprocess.run([sys.executable, "-c", block.text], cwd=folder, check=True, timeout=600)
    assert sorted(p.name for p in folder.iterdir()) == ["dc.csv", "no-load.csv",
                                                        "single-axis.csv"]
    return folder
