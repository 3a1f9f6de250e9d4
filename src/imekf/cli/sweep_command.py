"""``imekf sweep``: run a study (many runs) here or on a Dask cluster, write its table
and figures. The engine is imported only when the command runs.

Before any work the command checks the flags (a ``--scheduler`` address by its form),
the output folder (:class:`imekf.io.output_paths.Outputs`, against the study file and
the files it names), then loads the study, refusing one larger than the caps of
:mod:`imekf.sweep.size` unless ``--allow-large``. Every chunk's part is written as it
finishes; a failure at any later point (a full disk, Ctrl-C, SIGTERM) keeps them and
leaves a folder that ``--resume`` continues.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from imekf.cli.argtypes import positive_int
from imekf.cli.progress import RunProgress
from imekf.errors import ImekfError

RESULT_FILES = ("study.json", "results.parquet", "summary.json")
"""Files the sweep writes in its folder besides ``study.toml``, the parts, the figures and
the page ``report.html``."""


def _study_text(name_or_path: str) -> str:
    from imekf.sweep import study_names, study_path

    path = study_path(name_or_path) if name_or_path in study_names() else Path(name_or_path)
    try:
        return path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError):
        return ""


def _note(text: str) -> None:
    print(f"note: {text}", file=sys.stderr)


def _check_out(args: argparse.Namespace) -> Path:
    """The output folder, checked against the study's input files (nothing is built)."""
    from imekf.io.output_paths import Outputs
    from imekf.sweep.study_file import study_inputs

    inputs, name = study_inputs(args.study)
    out = args.out if args.out is not None else f"imekf-sweep-{name}"
    files = list(RESULT_FILES)
    if not os.path.exists(os.path.join(out, "study.json")):  # a resumed study keeps its copy
        files.append("study.toml")
    if args.html:
        files.append("report.html")
    return Outputs(inputs).folder(out, "--out", files)


def _write_summary_and_figures(args, study, outcome, out: Path) -> list[Path]:
    """summary.json and the figures, all or none (the parts and the table are already
    written: a failure here leaves a folder that --resume finishes)."""
    from imekf.io.atomic import FileSet
    from imekf.reports.sweep_report import metric_summary, status_counts, write_figures
    from imekf.sweep.execute import table_schema

    table = outcome.table
    units = json.loads(table_schema(study).metadata[b"imekf.axis_units"])
    counts = status_counts(table)
    summary = {
        "study": study.name, "hash": study.source_hash, "runs_total": study.size,
        "runs_finished": table.num_rows, "status_counts": counts,
        "session": {"runs": outcome.ran, "wall_s": outcome.wall_seconds,
                    "compute_s": outcome.compute_seconds, "workers": outcome.workers,
                    "where": outcome.where, "chunk_runs": outcome.chunk_runs,
                    "runs_per_s": outcome.runs_per_second,
                    "overhead_share": outcome.overhead_share},
        "metrics": metric_summary(table, study.metrics),
    }
    with FileSet() as files:
        figures = [] if args.no_figures else write_figures(
            table, study.metrics, study.main_axes, out / "figures", units, study.name,
            study.axis_names, files=files)
        files.write_text(out / "summary.json",
                         json.dumps(summary, indent=2, default=str) + "\n")
    return figures


def _cmd_sweep(args: argparse.Namespace) -> int:
    from imekf.sweep import load_study, study_names, study_path

    if args.list or args.study is None:
        if args.study is None and not args.list:
            raise ImekfError("give a study name or .toml file (imekf sweep --list)")
        for name in study_names():
            study = load_study(name)
            print(f"{name:20} {study.description}")
            print(f"{'':20} {study.size} runs; {study_path(name)}")
        return 0
    from imekf.reports.sweep_report import status_counts
    from imekf.sweep.execute import check_scheduler_address, finished_runs, run_study

    if args.scheduler is not None:
        check_scheduler_address(args.scheduler, "--scheduler")
    out = _check_out(args)
    study = load_study(args.study, allow_large=args.allow_large, limit=args.limit)
    progress = RunProgress("sweep") if args.progress else None
    where = args.scheduler or f"{args.workers or 'all'} local {args.mode}"
    runs = study.size if args.limit is None else min(args.limit, study.size)
    print(f"study {study.name} (hash {study.source_hash}): {study.description}")
    print(f"{runs} of {study.size} runs on {where}; results in {out}")
    try:
        outcome = run_study(study, out, limit=args.limit, resume=args.resume,
                            scheduler=args.scheduler, workers=args.workers, mode=args.mode,
                            chunk=args.chunk, progress=progress,
                            study_text=_study_text(args.study), note=_note)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM (Terminated): say what is kept, re-raise
        if progress is not None:
            print(file=sys.stderr)  # end the progress line before the boundary's one line
        kept = finished_runs(out) if (out / "study.json").exists() else 0
        if kept:  # on stdout: stderr gets the boundary's one line
            print(f"note: interrupted: {kept} finished runs kept in {out}; continue with: "
                  f"imekf sweep {args.study} --out {out} --resume")
        raise  # the error boundary gives exit status 130 (143 for SIGTERM)
    except OSError:
        if (out / "study.json").exists():
            print(f"note: the finished runs are kept in {out}; once the cause is fixed, "
                  f"continue with: imekf sweep {args.study} --out {out} --resume")
        raise
    table = outcome.table
    counts = status_counts(table)
    try:
        figures = _write_summary_and_figures(args, study, outcome, out)
    except OSError:
        print(f"note: all {table.num_rows} finished runs are kept in {out}; once the cause "
              f"is fixed, write the summary with: imekf sweep {args.study} --out {out} "
              "--resume")
        raise
    print(f"finished {table.num_rows}/{study.size} runs ("
          + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + ")")
    if outcome.ran:
        print(f"this call: {outcome.ran} runs in {outcome.wall_seconds:.1f} s "
              f"({outcome.runs_per_second:.2f} runs/s, {outcome.workers} workers, "
              f"{outcome.chunk_runs} runs per chunk, overhead share "
              f"{100 * outcome.overhead_share:.1f} %)")
    print(f"\ntable:   {out / 'results.parquet'} (parts: {out / 'parts'})")
    print(f"summary: {out / 'summary.json'}")
    if figures:
        print("figures: " + ", ".join(str(f) for f in figures))
    if args.html:  # the page after the results: if it fails, imekf report DIR builds it
        from imekf.reports.html import page_after_results
        from imekf.reports.html.sweep_page import write_sweep_page

        print(f"page:    {page_after_results(out, lambda: write_sweep_page(out))}")
    if table.num_rows < study.size:
        print(f"{study.size - table.num_rows} runs left: imekf sweep {args.study} --out {out} "
              "--resume")
    return 0


def register(sub) -> None:
    """Add the ``sweep`` parser to ``sub`` (an argparse sub-parsers action)."""
    p = sub.add_parser(
        "sweep",
        help="run a study of many runs (detuning, operating points, noise Monte Carlo)",
        description="Run every run of a study file (a base scenario or log, grid and Monte "
                    "Carlo axes, metrics) on this machine's cores or on a Dask cluster; "
                    "write one Parquet table (a row per run), heat maps, a stability map and "
                    "the interactive page report.html. "
                    "Finished chunks are kept: --resume continues an interrupted study.",
    )
    p.add_argument("study", nargs="?", help="study .toml file or shipped name "
                                            "(see imekf sweep --list)")
    p.add_argument("--list", action="store_true", help="list the shipped studies")
    p.add_argument("--out", metavar="DIR", help="output folder (default imekf-sweep-NAME)")
    p.add_argument("--limit", type=positive_int, metavar="N",
                   help="run only the first N runs of the study (a quick look)")
    p.add_argument("--resume", action="store_true",
                   help="continue the study in --out (only the runs missing there)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask distributed cluster (e.g. tcp://10.0.0.5:8786)")
    p.add_argument("--workers", type=positive_int, metavar="N",
                   help="local threads or processes (default: one per core)")
    p.add_argument("--mode", choices=["threads", "processes"], default="threads",
                   help="local threads over the compiled loop (default) or processes")
    p.add_argument("--chunk", type=positive_int, metavar="RUNS",
                   help="runs per chunk (default: about 1 s of work per chunk)")
    p.add_argument("--allow-large", action="store_true",
                   help="run a study larger than the default caps (100,000 runs, 2 GiB of "
                        "memory or of disk: imekf.sweep.size)")
    p.add_argument("--no-figures", action="store_true",
                   help="write the table without the PNG figures")
    p.add_argument("--no-html", dest="html", action="store_false",
                   help="do not write the interactive page report.html")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="do not print progress")
    p.set_defaults(handler=_cmd_sweep)
