"""Mutation testing of the numeric functions: fits and their intervals, splits, objectives,
summaries, verdicts (mutmut 3).

Command (from the project root of a checkout installed with ``pip install -e ".[test,bench]"``)::

    python benchmarks/mutation.py                # mutate, run, print the survival rates
    python benchmarks/mutation.py --report       # the rates of the last run, nothing run
    python benchmarks/mutation.py --survivors    # ... and the surviving mutants' names
    python benchmarks/mutation.py --diffs        # ... and each survivor's diff
    python benchmarks/mutation.py --only imekf.identify.designed   # one module (or a glob)
    python benchmarks/mutation.py --sample 900 --seed 1   # a seeded random sample of mutants
    python benchmarks/mutation.py --rerun-survivors   # the last run's survivors, tests added

:data:`SELECTION` names the functions mutated, module by module; mutmut's settings
(``[tool.mutmut]`` in pyproject.toml) name the files they live in, the test folders
(``tests/identify``, ``tests/tune``, ``tests/sweep``, ``tests/reports``,
``tests/metrics``) and the lines that are not mutated (raising, notes and progress:
message text). Each mutant runs only the tests of those folders that reached its
function in mutmut's first, recorded pass
(the fastest first, stopping at the first failure).
Each mutant runs in a fork of mutmut's process, so Numba's parallel loops use its
``workqueue`` threading layer (GNU OpenMP aborts in a fork). mutmut leaves decorated
functions alone: the Numba kernels (``@njit``) and properties are never mutated. One
mutant runs at a time (``--workers`` changes it).

``--rerun-survivors`` runs only the last run's survivors: mutmut forgets the results of
the functions whose tests changed, so the report keeps each other mutant's last status
(``mutants/mutation-results.json``, updated by every run and report that is not a
``--sample``, with ``--only`` for its modules; valid while tests are only added).

Survival rate: the mutants that no test killed (``survived``, and ``no tests``: the
function is reached by none) over all mutants of the selection; a mutant that times
out counts as killed. mutmut keeps its work in ``mutants/`` (git-ignored): a second
run re-runs the named mutants against the tests as they are then. The measured rates
and the survivors left are in docs/testing.md.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import random
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Functions mutated: module -> names (``Class.method`` for methods). Not here: plotting,
#: message text, file I/O, the CLI, input checks that only refuse, the Numba kernels, the
#: wrappers that only pass arguments on (the identification runs' simulations, the
#: tuning's and the sweep's drivers and schedulers: ``tune_log``, ``run_tasks``, ...) and
#: ``imekf.identify.designed._block_stats`` (called by nothing).
SELECTION: dict[str, tuple[str, ...]] = {
    "imekf.identify.circuit": (
        "Estimate.__post_init__", "InverseGamma.from_motor", "InverseGamma.t_circuit",
        "InverseGamma.motor",
    ),
    "imekf.identify.checks": (
        "current_noise", "turns", "test_axis", "held_levels", "_standstill_levels",
        "detect_kind",
    ),
    "imekf.identify.designed": (
        "fit_dc", "_single_axis_response", "fit_single_axis", "stator_frequency",
        "no_load_impedance", "fit_no_load", "pole_pairs_from_speed", "fit_mechanics",
    ),
    "imekf.identify.running": ("_filtered", "_theta", "fit_running"),
    "imekf.identify.runs": ("_adc_settings", "standstill_reference"),
    "imekf.identify.session": (
        "identify", "can_give_mechanics", "needs_pole_pairs", "_implausible", "_value",
    ),
    "imekf.tune": ("scaled", "consistent_scale", "TuneOutcome.row"),
    "imekf.tune.objective": ("Objective.from_metrics", "Objective.score", "penalised"),
    "imekf.tune.space": (
        "SearchSpace._half_widths", "SearchSpace.base_values", "SearchSpace.values",
        "SearchSpace.filter_arrays", "SearchSpace.config",
    ),
    "imekf.tune.log_source": ("LogSource._scored", "LogSource.space", "LogSource.score",
                              "LogSource.evaluate"),
    "imekf.tune.optimize": ("search",),
    "imekf.tune.scenario_source": ("ScenarioSource.score", "ScenarioSource.row_value",
                                   "ScenarioSource.evaluate", "ScenarioSource.nis_of"),
    "imekf.sweep.study": (
        "Distribution.draw", "Distribution.skip", "Distribution._sample", "MonteCarlo.draws",
        "Study.runs", "Study.iter_runs", "canonical_axis", "_scaled_motor", "_scaled_profile",
        "split_values", "drive_run", "log_run",
    ),
    "imekf.sweep.runs": ("_drive_row", "_log_row"),
    "imekf.sweep.execute": ("chunk_runs",),
    "imekf.sweep.size": ("estimate_size",),
    "imekf.metrics.drive": ("_fundamental", "windows", "drive_metrics"),
    "imekf.metrics.estimate": ("speed_error_summary",),
    "imekf.metrics.compare": ("cell_metrics", "convergence_time", "verdict"),
    "imekf.reports.sweep_report": ("metric_summary", "status_counts"),
}

KILLED = ("killed", "timeout")
SURVIVED = ("survived", "no tests")


def mangled(module: str, name: str) -> str:
    """mutmut's name of a function's mutants, without the number."""
    if "." in name:
        cls, method = name.split(".")
        return f"{module}.x\u01c1{cls}\u01c1{method}__mutmut_"
    return f"{module}.x_{name}__mutmut_"


def patterns(only: str | None = None) -> list[str]:
    """The mutant-name globs of the selection (of the modules matching ``only``)."""
    return [mangled(module, name) + "*" for module, names in SELECTION.items()
            if only is None or fnmatch.fnmatch(module, only) for name in names]


def module_of(mutant: str) -> str:
    """``imekf.identify.designed`` of ``imekf.identify.designed.x_fit_dc__mutmut_3``."""
    head = mutant.split("__mutmut_")[0]
    return head.rsplit(".", 1)[0]


def mutmut() -> list[str]:
    exe = shutil.which("mutmut", path=str(Path(sys.executable).parent)) or shutil.which("mutmut")
    return [exe] if exe else [sys.executable, "-m", "mutmut"]


def results() -> dict[str, str]:
    """Status of every mutant mutmut knows (``mutmut results --all true``)."""
    out = subprocess.run([*mutmut(), "results", "--all", "true"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    found = {}
    for line in out.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            found[name] = status
    return found


SAVED = ROOT / "mutants" / "mutation-results.json"
"""The statuses of the last report: mutmut forgets the results of every function whose
tests changed, so a re-run of the survivors after tests were added would leave the
mutants killed before as "not checked"; those keep their saved status (a mutant killed
by a test stays killed when tests are only added)."""


def merged(found: dict[str, str]) -> dict[str, str]:
    """``found`` with each "not checked" mutant given its saved status, if any."""
    saved = json.loads(SAVED.read_text(encoding="utf-8")) if SAVED.is_file() else {}
    return {k: saved.get(k, v) if v == "not checked" else v for k, v in found.items()}


def selected(found: dict[str, str], only: str | None) -> dict[str, str]:
    globs = patterns(only)
    return {k: v for k, v in found.items() if any(fnmatch.fnmatchcase(k, g) for g in globs)}


def report(found: dict[str, str], show_survivors: bool, diffs: bool) -> float:
    """Print the rates per module and overall; return the overall survival rate."""
    by_module: dict[str, Counter] = {}
    for name, status in found.items():
        by_module.setdefault(module_of(name), Counter())[status] += 1
    print(f"{'module':34s} {'mutants':>7s} {'killed':>7s} {'survived':>8s} {'no tests':>8s} "
          f"{'other':>6s} {'survival':>8s}")
    total = Counter()
    for module in sorted(by_module):
        c = by_module[module]
        total.update(c)
        print(_row(module, c))
    print(_row("overall", total))
    unchecked = total["not checked"]
    if unchecked:
        print(f"note: {unchecked} mutants not checked (an interrupted run): the rates count "
              "only those checked")
    if show_survivors or diffs:
        names = sorted(k for k, v in found.items() if v in SURVIVED)
        print(f"\nsurvivors ({len(names)}):")
        for name in names:
            print(f"  {name}  [{found[name]}]")
            if diffs:
                shown = subprocess.run([*mutmut(), "show", name], cwd=ROOT, capture_output=True,
                                       text=True).stdout
                print("    " + shown.strip().replace("\n", "\n    "))
    checked = sum(v for k, v in total.items() if k != "not checked")
    return sum(total[s] for s in SURVIVED) / checked if checked else float("nan")


def _row(label: str, c: Counter) -> str:
    checked = sum(v for k, v in c.items() if k != "not checked")
    killed = sum(c[s] for s in KILLED)
    other = checked - killed - c["survived"] - c["no tests"]
    rate = (c["survived"] + c["no tests"]) / checked if checked else float("nan")
    return (f"{label:34s} {checked:7d} {killed:7d} {c['survived']:8d} {c['no tests']:8d} "
            f"{other:6d} {100 * rate:7.1f}%")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--report", action="store_true", help="only report the last run")
    parser.add_argument("--survivors", action="store_true", help="list the survivors")
    parser.add_argument("--diffs", action="store_true", help="list the survivors with diffs")
    parser.add_argument("--only", help="modules matching this glob only")
    parser.add_argument("--sample", type=int, metavar="N",
                        help="run a seeded random sample of N of the selection's mutants "
                             "(they must exist: after a first run)")
    parser.add_argument("--seed", type=int, default=1, help="seed of --sample (default 1)")
    parser.add_argument("--rerun-survivors", action="store_true",
                        help="run again only the mutants that survived the last run (after "
                             "tests were added: a killed mutant stays killed)")
    parser.add_argument("--workers", type=int, default=1,
                        help="mutants run at once (default 1: one heavy process)")
    args = parser.parse_args(argv)
    globs = patterns(args.only)
    if not globs:
        parser.error(f"no module of the selection matches {args.only!r}")
    sample = None
    if args.sample is not None:
        known = sorted(selected(results(), args.only))
        if not known:
            parser.error("--sample needs the mutants of a first run (run without it once)")
        sample = sorted(random.Random(args.seed).sample(known, min(args.sample, len(known))))
        globs = sample
    if args.rerun_survivors:
        known = selected(merged(results()), args.only)
        globs = sorted(k for k, v in known.items() if v in SURVIVED)
        if not globs:
            print("no survivors to run again")
            args.report = True
    start = time.perf_counter()
    if not args.report:
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)  # mutmut puts its mutated copy of src/ first itself
        # each mutant runs in a fork of the process that ran the tests first: Numba's
        # parallel loops must not use GNU OpenMP there (a fork after it aborts)
        env["NUMBA_THREADING_LAYER"] = "workqueue"
        run = subprocess.run([*mutmut(), "run", "--max-children", str(args.workers), *globs],
                             cwd=ROOT, env=env)
        if run.returncode != 0:
            print(f"mutmut run failed (exit {run.returncode})", file=sys.stderr)
            return run.returncode
    found = selected(merged(results()), args.only)
    if sample is None:
        # the statuses found update the saved ones (all of them, or those of the modules
        # matching --only: a run of one module keeps what it killed)
        saved = json.loads(SAVED.read_text(encoding="utf-8")) if SAVED.is_file() else {}
        SAVED.write_text(json.dumps(saved | found), encoding="utf-8")
    if sample is not None:
        found = {k: v for k, v in found.items() if k in set(sample)}
        print(f"a sample of {len(found)} of the selection's mutants (seed {args.seed})")
    if not found:
        print("no results of the selection: run without --report first", file=sys.stderr)
        return 1
    rate = report(found, args.survivors, args.diffs)
    if not args.report:
        print(f"\nwall time {time.perf_counter() - start:.0f} s, {os.cpu_count()} cores, "
              f"{args.workers} mutant(s) at a time")
    print(f"overall survival rate {100 * rate:.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
