"""docs/identify.md's example: its Python makes the logs, its command prints what the
page shows (every line of the page's block is in the output)."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "identify.md"


def test_the_documented_identification_prints_what_the_page_shows(identification_logs,
                                                                   tmp_path):
    """The page's Python (run by the fixture, as printed) made the logs; its command on
    them prints every line the page shows."""
    text = DOC.read_text()
    for log in identification_logs.iterdir():
        shutil.copy(log, tmp_path)
    found = re.search(r"then `(imekf identify [^`]+)` prints", text)
    # in a process of its own, as a user runs it
    done = subprocess.run([sys.executable, "-c", "from imekf.cli.main import entry; entry()",
                           *found.group(1).split()[1:], "--no-progress"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    status, out, err = done.returncode, done.stdout, done.stderr
    assert status == 0, err
    block = text[found.end():].split("\n\n", 2)[1]
    printed = [" ".join(line.split()) for line in out.splitlines()]
    for line in block.splitlines():
        shown = " ".join(line.split())
        if shown != "...":
            assert shown in printed, f"{shown!r} not printed; the output:\n{out}"  # spaces aside
    # the plant the page compares with is the preset's
    from imekf.motor.motor_file import load_motor

    m = load_motor("paper-2.2kw")
    plant = re.search(r"against the plant's ([^(]*)\(", text).group(1)
    assert plant.split() == (f"{m.stator_resistance:.4g} ohm, {m.rotor_resistance:.4g} ohm, "
                             f"{1e3 * m.stator_inductance:.5g} mH, "
                             f"{1e3 * m.rotor_inductance:.5g} mH, "
                             f"{1e3 * m.magnetizing_inductance:.5g} mH").split()

