"""The project's build backend: setuptools', which also asks for NumPy, SciPy and Numba
when it builds a wheel, for ``setup.py`` to compile the first commands' loops into it
(``imekf.cli.warm_up``). An editable install, an sdist, and a wheel built with
``IMEKF_BUILD_CACHE=0`` need setuptools only. The versions are the project's own
dependencies' (pyproject.toml)."""

import os
import re
import tomllib
from pathlib import Path

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403 -- the rest of the backend as setuptools'

COMPILED_WITH = ("numpy", "scipy", "numba")
"""The dependencies the warm-up imports (the physics: no plotting or file libraries)."""


def compiled_with() -> list[str]:
    """The requirements of :data:`COMPILED_WITH` as pyproject.toml's dependencies give them;
    none when ``IMEKF_BUILD_CACHE=0``."""
    if os.environ.get("IMEKF_BUILD_CACHE", "1").strip() == "0":
        return []
    project = tomllib.loads(Path("pyproject.toml").read_text(encoding="utf-8"))["project"]
    return [requirement for requirement in project["dependencies"]
            if re.match(r"[\w.-]+", requirement).group().lower() in COMPILED_WITH]


def get_requires_for_build_wheel(config_settings=None):
    return _setuptools.get_requires_for_build_wheel(config_settings) + compiled_with()
