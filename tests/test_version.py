"""The version comes from one place, ``imekf.__version__``: pyproject.toml takes it from
there (setuptools' dynamic metadata), and CHANGELOG.md has a section for it."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import imekf

ROOT = Path(__file__).resolve().parents[1]


def test_pyproject_takes_the_version_from_the_package():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"], "a second version in pyproject.toml"
    assert "version" in project["project"]["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "imekf.__version__"}


def test_the_version_is_one_literal_of_the_package():
    source = (ROOT / "src" / "imekf" / "__init__.py").read_text()
    assert re.findall(r'^__version__ = "([^"]+)"$', source, re.MULTILINE) == [imekf.__version__]
    assert re.fullmatch(r"\d+\.\d+\.\d+", imekf.__version__)


def test_the_changelog_says_what_this_version_brought():
    headings = re.findall(r"^## (\S+)", (ROOT / "CHANGELOG.md").read_text(), re.MULTILINE)
    assert imekf.__version__ in headings
