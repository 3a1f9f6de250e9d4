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
            assert any(_same_line(shown, p) for p in printed), shown
    # the plant the page compares with is the preset's
    from imekf.motor.motor_file import load_motor

    m = load_motor("paper-2.2kw")
    plant = re.search(r"against the plant's ([^(]*)\(", text).group(1)
    assert plant.split() == (f"{m.stator_resistance:.4g} ohm, {m.rotor_resistance:.4g} ohm, "
                             f"{1e3 * m.stator_inductance:.5g} mH, "
                             f"{1e3 * m.rotor_inductance:.5g} mH, "
                             f"{1e3 * m.magnetizing_inductance:.5g} mH").split()


NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
INTERVAL = re.compile(r"(?<=\+- )\d+(?:\.\d+)?(?:e[-+]?\d+)?|\d+(?:\.\d+)?(?= %\))")
"""A 95 % interval's half-width (after ``+-``) or its share (before ``%)``)."""

SPREAD = 0.01
"""How far a printed value may be from the page's, relative. The single-axis fit does not
print the same digits in every state of the compiled-code cache (an open fault,
docs/testing.md): 221.55 against 221.77 mH, a residual of 0.02028 against 0.02046 A."""
INTERVAL_FACTOR = 2.0
"""How far a printed interval may be from the page's, as a factor either way: with that
fault the intervals move more than the values (L_M's half-width 0.37 against 0.23 mH);
the words and every other character must be the page's."""


def _numbers(line: str) -> list[tuple[float, bool]]:
    """The line's numbers, each with whether it is an interval."""
    intervals = {m.start() for m in INTERVAL.finditer(line)}
    return [(float(m.group()), m.start() in intervals) for m in NUMBER.finditer(line)]


def _same_line(shown: str, printed: str) -> bool:
    """The page's line and a printed one: the same words, each value within SPREAD and
    each interval within INTERVAL_FACTOR."""
    if NUMBER.sub("#", shown) != NUMBER.sub("#", printed):
        return False
    for (a, interval), (b, _) in zip(_numbers(shown), _numbers(printed), strict=True):
        if interval:
            if not (a / INTERVAL_FACTOR <= b <= a * INTERVAL_FACTOR):
                return False
        elif abs(a - b) > SPREAD * max(abs(a), 1e-300):
            return False
    return True
