"""The first hour, timed: a fresh venv, ``pip install .``, a fresh HOME, each command cold.

    python benchmarks/bench_first_run.py [--json out.json] [--only simulate,compare,...]
                                         [--keep DIR]

What a new user meets, as the README has it, in this order:

1. ``pip install .`` of a clean copy of this checkout (its files as git sees them, so
   no ``build/`` folder of an earlier install) into a new venv (pip's download cache of the
   present HOME is used: the network is not what is measured);
2. with a new, empty HOME (so an empty ``~/.cache/imekf``: every loop compiled on its
   first use), each command run once, timed as a whole process:

   - ``imekf simulate load-step``;
   - ``imekf simulate load-step --estimator mras`` (cold for that estimator);
   - ``imekf compare`` (the shipped grid);
   - ``imekf tune --log LOG --motor motulator-2.2kw --budget 32`` (one generation of 32
     on a 3 s log written beforehand by ``benchmarks/tune_log.py`` with the present
     environment, outside the new HOME);
   - ``imekf reproduce``.

Each line gives the wall time, the target of the first-hour issue and whether it is
met, and the lines the command wrote on stderr that say a wait (``note: ...``). The
load average before and after is printed: on a shared machine the figures are longer
than on a quiet one.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

TARGETS = {"install": 90.0, "simulate": 8.0, "simulate-mras": 8.0, "compare": 60.0,
           "tune": 10.0, "reproduce": 10.0}
"""Targets, s (the first-hour issue; tune's is for its first generation)."""


def _run(command: list[str], env: dict, cwd: Path) -> tuple[float, int, list[str]]:
    start = time.perf_counter()
    done = subprocess.run(command, env=env, cwd=cwd, capture_output=True, text=True)
    took = time.perf_counter() - start
    notes = [line for line in done.stderr.splitlines() if line.startswith("note:")]
    if done.returncode != 0:
        notes.append(f"exit {done.returncode}: {done.stderr.strip().splitlines()[-1:]}")
    return took, done.returncode, notes


def _clean_copy(target: Path) -> Path:
    """The checkout's files as git sees them (tracked and new, ignored ones left out) in
    ``target``: a ``build/`` folder of an earlier install would hand its compiled cache
    to the build and make it look quick."""
    import shutil

    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard",
                             "-z"], cwd=ROOT, check=True, capture_output=True).stdout
    for name in filter(None, listed.decode().split("\0")):
        if (ROOT / name).is_file():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, target / name)
    return target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--only", help="comma-separated steps after the install "
                                       f"({', '.join(list(TARGETS)[1:])})")
    parser.add_argument("--keep", type=Path, help="work in this folder and keep it")
    args = parser.parse_args()
    wanted = set(args.only.split(",")) if args.only else set(TARGETS)
    folder = args.keep or Path(tempfile.mkdtemp(prefix="imekf-first-run-"))
    folder.mkdir(parents=True, exist_ok=True)
    venv, home, work = folder / "venv", folder / "home", folder / "work"
    home.mkdir(exist_ok=True)
    work.mkdir(exist_ok=True)
    result: dict = {"load_before": os.getloadavg(), "steps": []}

    def step(name: str, seconds: float, code: int, notes: list[str]) -> None:
        target = TARGETS[name]
        row = {"step": name, "seconds": round(seconds, 1), "target_s": target,
               "met": code == 0 and seconds <= target, "exit": code, "notes": notes}
        result["steps"].append(row)
        print(f"{name:14} {seconds:7.1f} s  (target {target:4.0f} s, "
              f"{'met' if row['met'] else 'NOT met'})", flush=True)
        for note in notes:
            print(f"{'':16}{note}", flush=True)

    log = work / "drive-3s.csv"
    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "tune_log.py"), str(log), "3"],
                   check=True, capture_output=True)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    source = _clean_copy(folder / "source")
    took, code, _ = _run([str(venv / "bin" / "pip"), "install", "-q", str(source)],
                         dict(os.environ), work)
    step("install", took, code, [])
    env = {key: value for key, value in os.environ.items()
           if not key.startswith(("IMEKF_", "NUMBA_", "XDG_"))}
    env.update(HOME=str(home), PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}",
               VIRTUAL_ENV=str(venv))
    imekf = str(venv / "bin" / "imekf")
    commands = {
        "simulate": [imekf, "simulate", "load-step", "--out", "sim"],
        "simulate-mras": [imekf, "simulate", "load-step", "--estimator", "mras", "--out",
                          "sim-mras"],
        "compare": [imekf, "compare", "--out", "compare"],
        "tune": [imekf, "tune", "--log", str(log), "--motor", "motulator-2.2kw",
                 "--budget", "32", "--out", "tune"],
        "reproduce": [imekf, "reproduce", "--out", "reproduce"],
    }
    for name, command in commands.items():
        if name in wanted:
            step(name, *_run(command, env, work))
    result["load_after"] = os.getloadavg()
    print(f"load average before {result['load_before'][0]:.2f}, "
          f"after {result['load_after'][0]:.2f} ({os.cpu_count()} cores)")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    if args.keep is None:
        import shutil

        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
