"""The command-line contract, checked for one bad input.

Every bad input (a file, a TOML key, a flag, an output path) must give: exit
status 2; exactly one line on stderr, starting ``error: `` and naming the file
and the key or column; no traceback; no file created anywhere in the working
folder; no file changed (compared by SHA-256).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
from collections import Counter
from pathlib import Path

from imekf.cli.main import main

MOTOR_TOML = """\
[motor]
name = "t"
stator_resistance = 3.7
rotor_resistance = 2.1
stator_inductance = 0.245
rotor_inductance = 0.224
magnetizing_inductance = 0.22
pole_pairs = 2
inertia = 0.015
friction = 0.0

[motor.rated]
power = 2200
voltage = 400
current = 5.0
speed = 1438
frequency = 50
"""
"""A valid motor file (the motulator machine with L_m = 0.22 H) for the corpus to break."""

WAIT_NOTES = ("note: first run:", "note: compiling", "note: compiled in", "note: built in")
"""The lines by which a command says a wait (a first compile) before its work: a run that
fails later, in its work, has them before its error line."""

def error_lines(err: str) -> list[str]:
    """The lines of stderr but the blank ones and those that say a wait
    (:data:`WAIT_NOTES`)."""
    return [line for line in err.splitlines() if line.strip()
            and not line.startswith(WAIT_NOTES)]


CORPUS: Counter[str] = Counter()
"""Bad inputs tried in this process, by category (docs/cli-contract.md shows how to count)."""


def snapshot(folder: Path) -> dict[str, str]:
    """SHA-256 of every file (hidden ones included) under ``folder``; links by target."""
    state = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root, name)
            rel = str(path.relative_to(folder))
            if path.is_symlink():
                state[rel] = "link->" + os.readlink(path)
            elif path.is_file():
                state[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
            elif path.is_dir():
                state[rel] = "dir"
    return state


def fail_at_write(monkeypatch, nth: int, exc: BaseException) -> list[str]:
    """Make the ``nth`` file that imekf finishes writing (its temporary flushed before it
    takes its name: :mod:`imekf.io.atomic`) raise ``exc`` instead: a disk that fills up
    (``OSError(28, ...)``), Ctrl-C (``KeyboardInterrupt``) or SIGTERM (``Terminated``) at
    that file. Returns the names of the files flushed, the failing one last."""
    from imekf.io import atomic

    flushed: list[str] = []
    real = atomic._fsync_path

    def flush(path, *, directory=False):
        # a file is finished by its outermost writer: its own temporary, or its place in a
        # FileSet's new folder; a temporary within either is a nested writer's
        path = Path(path)
        depth = path.name.count(".tmp-") + any(".tmp-" in p.name for p in path.parents)
        if not directory and depth == 1:
            flushed.append(path.name)
            if len(flushed) == nth:
                raise exc
        return real(path, directory=directory)

    monkeypatch.setattr(atomic, "_fsync_path", flush)
    return flushed


def run_cli(argv: list[str], folder: Path | None = None) -> tuple[int, str, str]:
    """``main(argv)`` in-process, in ``folder`` if given (the working directory during
    the call): (status, stdout, stderr); argparse's exit is caught."""
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    if folder is not None:
        os.chdir(folder)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = main(argv)
            except SystemExit as exc:  # argparse
                status = exc.code if isinstance(exc.code, int) else 2
    finally:
        os.chdir(cwd)
    return status, out.getvalue(), err.getvalue()


def assert_refused(argv: list[str], folder: Path, names: list[str], category: str,
                   *, chdir: bool = True) -> str:
    """Run ``argv`` and check the contract; return the error line.

    Parameters
    ----------
    argv : list of str
        The command line (without ``imekf``); relative paths are taken from
        ``folder`` (the working directory during the call).
    folder : Path
        Where the inputs are and every output would go; must not change.
    names : list of str
        Words the error line must contain (the file, the key or column, the row).
    category : str
        Corpus category, for the count.
    """
    CORPUS[category] += 1
    before = snapshot(folder)
    status, out, err = run_cli(argv, folder if chdir else None)
    after = snapshot(folder)
    lines = error_lines(err)
    context = f"argv={argv}\nstderr={err!r}\nstdout={out[-500:]!r}"
    assert status == 2, context
    assert "Traceback" not in err, context
    assert len(lines) == 1, context
    assert lines[0].startswith("error: "), context
    for word in names:
        assert word in lines[0], f"{word!r} not named\n{context}"
    assert after == before, f"files changed or created\n{context}\n" \
        f"new: {sorted(set(after) - set(before))}"
    return lines[0]
