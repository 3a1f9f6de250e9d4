"""The layers of docs/architecture.md, held by import-linter's contracts (pyproject.toml)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _lint_imports(config: Path) -> subprocess.CompletedProcess:
    command = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) \
        or shutil.which("lint-imports")
    if command is None:
        pytest.fail("lint-imports not found: install the test extra (import-linter)")
    return subprocess.run([command, "--config", str(config), "--no-cache"], cwd=ROOT,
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
