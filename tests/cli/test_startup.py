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


_THP_PROBE = """
import contextlib, ctypes, io
ctypes.CDLL(None).prctl(41, 0, 0, 0, 0)  # as a fresh shell: the flag is inherited
from imekf.cli.main import main
with contextlib.redirect_stdout(io.StringIO()):
    main(['motor', '--list'])
print(ctypes.CDLL(None).prctl(42, 0, 0, 0, 0))  # PR_GET_THP_DISABLE
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux's")
@pytest.mark.parametrize(("keep", "disabled"), [(None, "1"), ("1", "0")])
def test_the_command_opts_out_of_huge_pages(keep, disabled):
    """``imekf`` turns transparent huge pages off for its process (their compaction
    stalls on first touch), unless IMEKF_HUGE_PAGES=1."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "IMEKF_HUGE_PAGES"}
    if keep is not None:
        env["IMEKF_HUGE_PAGES"] = keep
    done = subprocess.run([sys.executable, "-c", _THP_PROBE], capture_output=True, text=True,
                          timeout=120, check=True, env=env)
    assert done.stdout.strip().splitlines()[-1] == disabled
