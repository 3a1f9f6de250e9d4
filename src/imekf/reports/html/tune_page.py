"""The page of ``imekf tune``: what was tuned on, the tuned settings against the base,
the search history as a chart, the scores on the tuning and the validation data, and
the EKF file written.

Built from the tune folder's files alone (``summary.json``, ``history.csv``,
``ekf.toml``), so ``imekf report DIR`` rebuilds it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from imekf.io.atomic import atomic_write_text
from imekf.reports.html import document as doc

FILES = ("ekf.toml", "validation.csv", "history.csv", "convergence.png", "summary.json")
"""The files of a tune folder (the page links to them)."""
INPUTS = ("ekf.toml", "summary.json", "history.csv")
"""The files the page is built from."""
SCORE_COLUMNS = (
    ("objective", "objective"), ("speed_rms_rpm", "speed RMS (rpm)"),
    ("speed_max_rpm", "speed max (rpm)"), ("speed_mean_rpm", "speed mean (rpm)"),
    ("mean_nis", "mean NIS (2 if consistent)"),
    ("nis_above_95_share", "NIS > 5.99 share (0.05 if consistent)"),
    ("log_likelihood_per_sample", "log-likelihood per sample (nats)"),
    ("flux_angle_rms_deg", "flux angle RMS (deg)"),
)
"""The scores of a validation row the page shows, with their headings."""
BETTER = "#c8e6c9"
WORSE = "#ffcdd2"


@dataclass(frozen=True)
class TuneFolder:
    """What a tune folder's page is built from, checked.

    Attributes
    ----------
    summary : dict
        ``summary.json``.
    history : dict of str to ndarray
        ``history.csv``'s columns (one row per generation).
    ekf_text : str
        ``ekf.toml`` as written.
    """

    summary: dict
    history: dict
    ekf_text: str


def input_files(folder: Path) -> list[Path]:
    """Every file a tune folder's page is built from (for the output check)."""
    return [Path(folder) / name for name in INPUTS]


def read_tune_folder(folder: Path) -> TuneFolder:
    """The files of a tune folder, every value checked
    (:mod:`imekf.reports.html.result_files`); ``ekf.toml`` is read as an EKF file."""
    from imekf.estimators.config_file import read_ekf_config
    from imekf.reports.html.folder_files import read_json, read_text
    from imekf.reports.html.result_files import check_tune_summary, read_history

    folder = Path(folder)
    summary_path = folder / "summary.json"
    summary = check_tune_summary(read_json(summary_path), str(summary_path))
    history = read_history(folder / "history.csv")
    ekf = folder / "ekf.toml"
    text = read_text(ekf)
    read_ekf_config(ekf)  # the settings load as an EKF file (a refusal names its key)
    return TuneFolder(summary, history, text)


STOP_REASONS = {"budget": "the evaluation budget was used",
                "time-limit": "the time limit was reached",
                "interrupted": "interrupted (Ctrl-C, SIGINT)",
                "terminated": "terminated (SIGTERM)"}
"""Why a search stopped, in words (another reason is CMA-ES's own)."""


def stop_words(reason: str) -> str:
    """Why the search stopped, in words."""
    return STOP_REASONS.get(reason, f"CMA-ES stopped: {reason}")


def tuned_on(summary: Mapping) -> str:
    """What was tuned on, in words."""
    if "log" in summary:
        share = summary.get("tune_fraction")
        part = f"the first {100 * share:.0f} % of " if share is not None else ""
        return f"{part}the log {summary['log']} (motor {summary['motor']})"
    return "the scenarios " + ", ".join(summary["scenarios"])


def settings_rows(summary: Mapping) -> list[list]:
    """Rows (setting, unit, base, tuned, tuned / base, decades) of the tuned settings."""
    rows = []
    for name, entry in summary["tuned"].items():
        base = entry.get("base")
        value = entry["value"]
        if base is not None and base > 0 and value > 0:
            ratio, decades = value / base, f"{math.log10(value / base):+.2f}"
        else:
            ratio, decades = None, ""
        rows.append([name, entry["unit"], base, value, ratio, decades])
    return rows


def history_figure(history: Mapping[str, np.ndarray], base_value: float | None,
                   objective: str):
    """The search: best and median objective of each generation, the best so far, and the
    base settings' objective (a dashed line); a log axis when the values span more than a
    factor of 20."""
    import plotly.graph_objects as go

    g = history["generation"]
    figure = go.Figure()
    figure.add_trace(go.Scatter(x=g, y=history["median"], mode="lines", name="median of the "
                                "generation", line=dict(color="#999999", width=1)))
    figure.add_trace(go.Scatter(x=g, y=history["best"], mode="markers", name="best of the "
                                "generation", marker=dict(color="#1f77b4", size=6)))
    figure.add_trace(go.Scatter(x=g, y=history["best_so_far"], mode="lines", name="best so far",
                                line=dict(color="#d62728", width=2, shape="hv")))
    if base_value is not None:
        figure.add_hline(y=base_value, line=dict(color="#000000", dash="dash", width=1),
                         annotation_text=f"base settings ({base_value:.4g})",
                         annotation_position="top right")
    values = [v for v in (*history["best"], *history["median"], base_value or math.nan)
              if math.isfinite(v) and v > 0]
    log = bool(values) and max(values) / min(values) > 20
    figure.update_xaxes(title_text="generation", dtick=1 if len(g) <= 20 else None)
    figure.update_yaxes(title_text=objective, type="log" if log else None)
    figure.update_layout(height=420, template="plotly_white", hovermode="x",
                         margin=dict(l=80, r=30, t=30, b=50),
                         legend=dict(orientation="h", y=1.08, x=0))
    return figure


def score_rows(validation: Sequence[Mapping]) -> tuple[list[list], list[str | None], bool]:
    """Rows of the scores (setting, part, [scenario,] scores..., status), the colour of each
    row's status (a tuned row green where its objective beats the base's on the same part,
    red where it does not), and whether the rows name scenarios."""
    scenarios = any(row.get("scenario") for row in validation)
    base = {(r["part"], r.get("scenario", "")): r.get("objective") for r in validation
            if r["setting"] == "default"}
    rows, colours = [], []
    for row in validation:
        where = [row["part"], *([row.get("scenario", "")] if scenarios else [])]
        rows.append([row["setting"], *where, *(row.get(k) for k, _ in SCORE_COLUMNS),
                     row["status"]])
        colour = None
        other = base.get((row["part"], row.get("scenario", "")))
        mine = row.get("objective")
        if row["setting"] == "tuned" and other is not None and mine is not None:
            colour = BETTER if mine < other else WORSE
        colours.append(colour)
    return rows, colours, scenarios


def verdict(validation: Sequence[Mapping]) -> str:
    """One sentence: the objective of the base and the tuned settings on the validation
    part (summed over held-out scenarios when there are several)."""
    def total(setting: str) -> float | None:
        values = [r.get("objective") for r in validation
                  if r["setting"] == setting and r["part"] == "validation"]
        if not values or any(v is None for v in values):
            return None
        return float(np.mean(values))

    base, tuned = total("default"), total("tuned")
    if base is None or tuned is None:
        return "No validation score of both settings (a held-out run did not finish)."
    change = 100.0 * (tuned - base) / base if base else math.nan
    return (f"On the validation data the tuned settings score {tuned:.4g} against the base "
            f"settings' {base:.4g} ({change:+.1f} %; lower is better).")


def tune_page(data: TuneFolder, folder: Path | None = None) -> str:
    """The HTML of a tune folder's page."""
    s = data.summary
    title = f"imekf tune: {s['objective']} on {tuned_on(s)}"
    body = [f"<h1>{doc.escape(title)}</h1>"]
    if s["stopped_early"]:
        body.append('<p class="banner" id="stopped">STOPPED EARLY: the search was '
                    f"{doc.escape(stop_words(s['stop_reason']))} after {s['generations']} "
                    "generations; the settings are the best found so far.</p>")
    if not s["improved"]:
        body.append('<p class="banner" id="not-improved">No candidate beat the base settings '
                    "on the tuning part: the base settings are kept.</p>")
    facts = [["objective", s["objective"]],
             ["on the tuning part", f"base {doc.format_value(s.get('objective_default'))}, "
                                    f"tuned {doc.format_value(s.get('objective_tuned'))}"]]
    if "log" in s:
        facts += [["log", s["log"]], ["motor", s["motor"]], ["rows", s.get("rows")],
                  ["tuned on", f"the first {100 * s['tune_fraction']:.0f} %, validated on the "
                               "rest" if s.get("tune_fraction") is not None else ""]]
    else:
        facts += [["tuning scenarios", ", ".join(s["scenarios"])],
                  ["held-out scenarios", ", ".join(s.get("held_out", [])) or "none"]]
    facts += [["sample period (s)", s["sample_period_s"]],
              ["search", f"{s.get('optimizer', 'CMA-ES')}, population {s['population']}, "
                         f"budget {s['budget']}, seed {s['seed']}"],
              ["evaluations", f"{s['evaluations']} in {s['generations']} generations"],
              ["stopped because", stop_words(s["stop_reason"])],
              ["Q, R, P0 scaled together by", s["nis_scale"]]]
    if s.get("search_wall_s") is not None:
        facts.append(["search time (s)", s["search_wall_s"]])
    if s.get("box_decades"):
        facts.append(["search box (decades each side)",
                      f"Q and R {doc.format_value(s['box_decades'].get('noise'))}, P0 "
                      f"{doc.format_value(s['box_decades'].get('p0'))}"])
    body += ["<h2>What was tuned</h2>", doc.table([], facts, table_id="tuning")]
    body += ["<h2>Settings: base and tuned</h2>",
             doc.table(["setting", "unit", "base", "tuned", "tuned / base", "decades"],
                       settings_rows(s), table_id="settings-tuned"),
             '<p class="note">The process noise per second (a spectral density; the EKF\'s Q '
             "per step is density x sample period), R and P0 as variances. The tuned values "
             "include the common scale of Q, R and P0 that puts the mean NIS on the tuning "
             "part at 2 (it changes no estimate).</p>"]
    history = data.history
    body.append("<h2>Search history</h2>")
    if len(history["generation"]):
        body += [f'<p class="note">{len(history["generation"])} generations, '
                 f'{int(history["evaluations"][-1])} evaluations. Hover for the values, drag '
                 "to zoom, double-click to reset.</p>",
                 doc.figure_div(history_figure(history, s.get("objective_default"),
                                               f"{s['objective']} on the tuning part"),
                                "history-plot")]
    else:
        body.append('<p class="note">No generation finished before the search stopped.</p>')
    rows, colours, scenarios = score_rows(s["validation"])
    body += ["<h2>Scores: tuning and validation</h2>",
             f'<p id="verdict">{doc.escape(verdict(s["validation"]))}</p>',
             doc.table(["setting", "part", *(["scenario"] if scenarios else []),
                        *(h for _, h in SCORE_COLUMNS), "status"], rows, colours,
                       table_id="scores"),
             '<p class="note">The base settings ("default") and the tuned ones on the part the '
             "search scored (tuning) and on the data it never saw (validation); a tuned row is "
             "green where its objective beats the base's on the same data, red where not. "
             "n/a: not measured (a log has no true flux angle).</p>"]
    body += ["<h2>The EKF file</h2>",
             '<p class="note">Use it with <code>imekf estimate LOG --motor M --config '
             "ekf.toml</code> or as a scenario's <code>[ekf]</code> table.</p>",
             '<pre id="ekf-file">' + doc.escape(data.ekf_text) + "</pre>"]
    if folder is not None:
        links = doc.file_links(folder, FILES)
        if links:
            body += ["<h2>Files of the tuning</h2>", links]
    body.append('<p class="note">Rebuild this page from the folder: '
                "<code>imekf report DIR</code>.</p>")
    return doc.page(title, body)


def write_tune_page(folder: str | Path) -> Path:
    """Build ``report.html`` of a tune folder from its files (atomically)."""
    folder = Path(folder)
    page = tune_page(read_tune_folder(folder), folder)
    path = folder / "report.html"
    atomic_write_text(path, page)
    return path
