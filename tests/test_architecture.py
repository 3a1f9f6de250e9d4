"""The layers of docs/architecture.md, held by import-linter's contracts (pyproject.toml)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _lint_imports(config: Path, where: Path = ROOT) -> subprocess.CompletedProcess:
    """lint-imports with ``config``, the package found from ``where``."""
    command = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) \
        or shutil.which("lint-imports")
    if command is None:
        pytest.fail("lint-imports not found: install the test extra (import-linter)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(where), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([command, str(config), "--no-cache"], cwd=where, env=env,
                          capture_output=True, text=True, timeout=300)


def test_import_contracts_hold():
    result = _lint_imports(ROOT / "pyproject.toml")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


def test_a_broken_layer_is_caught(tmp_path):
    """The contract is live: with the layers reversed it must report the real imports."""
    text = (ROOT / "pyproject.toml").read_text()
    start = text.index('    "imekf.cli",')
    stop = text.index('    "imekf.errors",\n') + len('    "imekf.errors",\n')
    layers = text[start:stop].splitlines(keepends=True)
    broken = text[:start] + "".join(reversed(layers)) + text[stop:]
    config = tmp_path / "pyproject.toml"
    config.write_text(broken)
    result = _lint_imports(config)
    assert result.returncode != 0
    assert "BROKEN" in result.stdout


def test_a_circle_is_caught(tmp_path):
    """The no-circle contract is live: a package whose two modules import each other (one
    of them inside a function, as a circle is usually hidden) is reported."""
    package = tmp_path / "circled"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "page.py").write_text("def write():\n    from circled.report import LABELS\n")
    (package / "report.py").write_text("from circled.page import write\nLABELS = {}\n")
    text = (ROOT / "pyproject.toml").read_text()
    start = text.index("[tool.importlinter]")
    contract = text.index('name = "No circle')
    stop = text.index("[[tool.importlinter.contracts]]", contract)
    config = tmp_path / "pyproject.toml"
    config.write_text(text[start:text.index("[[tool.importlinter.contracts]]", start)]
                      .replace('root_package = "imekf"', 'root_package = "circled"')
                      + "[[tool.importlinter.contracts]]\n"
                      + text[contract:stop].replace('["imekf"]', '["circled"]'))
    result = _lint_imports(config, tmp_path)
    assert result.returncode != 0, result.stdout + result.stderr
    assert "BROKEN" in result.stdout
    assert ".report -> .page" in result.stdout or ".page -> .report" in result.stdout
