"""The light commands load no compiled code and no heavy library they do not run.

Checked in a fresh interpreter (a subprocess), by what is in ``sys.modules``
afterwards; nothing is timed here (the times are in docs/performance.md).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("numba", "llvmlite", "matplotlib", "scipy", "pyarrow")

_PROBE = """
import contextlib, io, json, sys
from imekf.cli.main import build_parser, main
{body}
print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}})))
"""


def _loaded_after(body: str) -> set[str]:
    code = _PROBE.format(body=body)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize("body", [
    "build_parser()",
    "with contextlib.redirect_stdout(io.StringIO()):\n"
    "    try:\n        main(['--help'])\n    except SystemExit:\n        pass",
    "with contextlib.redirect_stdout(io.StringIO()):\n"
    "    for name in ('estimate', 'reproduce', 'compare', 'sweep', 'simulate'):\n"
    "        try:\n            main([name, '--help'])\n        except SystemExit:\n"
    "            pass",
    "with contextlib.redirect_stdout(io.StringIO()):\n"
    "    assert main(['motor', 'motulator-2.2kw']) == 0\n"
    "    assert main(['motor', 'paper-2.2kw']) == 0\n"
    "    assert main(['motor', '--list']) == 0",
], ids=["parser", "help", "command-help", "motor"])
def test_light_commands_load_nothing_heavy(body):
    loaded = _loaded_after(body)
    assert "imekf" in loaded
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_the_probe_sees_a_heavy_import():
    """The check above can fail: a command that plots loads matplotlib."""
    loaded = _loaded_after("import imekf.reports.plotting")
    assert "matplotlib" in loaded
