"""The pages of sweep and tune folders and of an identification: what they show is the
files' numbers (the metric summary is summary.json's, each map cell the median of its
runs, the settings and scores those of the tuning, the fits those of the identification),
the cells not run and without a finished run are said in words, the table of many runs is
capped with a note, and the sort menu keeps runs without a value last."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pyarrow as pa
import pytest
import result_folders as rf

from imekf.reports.html import document as doc
from imekf.reports.html.envelope import envelope, envelope_indices
from imekf.reports.html.identify_page import fit_figure, identify_page, read_identify_files
from imekf.reports.html.sortable import sorted_rows, table_figure
from imekf.reports.html.sweep_page import (
    MAX_TABLE_ROWS,
    map_figure,
    read_sweep_folder,
    run_rows,
    sweep_page,
)
from imekf.reports.html.tune_page import history_figure, read_tune_folder, tune_page
from imekf.reports.sweep_report import median_maps


def html_table(page: str, table_id: str) -> list[list[str]]:
    """The cells of the page's table ``table_id``, row by row (headings left out)."""
    found = re.search(f'<table id="{table_id}">(.*?)</table>', page, re.S)
    assert found, table_id
    body = found.group(1).split("<tbody>", 1)[1]
    return [[re.sub("<[^>]+>", "", cell) for cell in re.findall(r"<td[^>]*>(.*?)</td>", row)]
            for row in re.findall(r"<tr>(.*?)</tr>", body, re.S)]


# ------------------------------------------------------------------------------- sweep

@pytest.fixture()
def sweep_dir(tmp_path):
    return rf.sweep_folder(tmp_path / "sweep")


def test_the_sweep_page_shows_the_study_and_summary_json_numbers(sweep_dir):
    data = read_sweep_folder(sweep_dir)
    page = sweep_page(data, sweep_dir)
    assert "<title>imekf sweep: tiny-study</title>" in page
    assert "a made-up study" in page
    assert "<b>10 of 12 runs finished</b> (83.3 %): 1 diverged, 1 error, 1 failed, 7 ok." in page
    assert "2 runs not run yet" in page
    summary = json.loads((sweep_dir / "summary.json").read_text())
    rows = html_table(page, "metric-summary")
    assert [r[0] for r in rows] == rf.METRICS
    for row in rows:
        entry = summary["metrics"][row[0]]
        assert row[1:] == [doc.format_value(entry[k]) for k in ("runs", "median", "p05", "p95")]
    statuses = {r[0]: int(r[1]) for r in html_table(page, "statuses")}
    assert statuses == summary["status_counts"]
    axes = {r[0]: r for r in html_table(page, "axes")}
    assert axes["a"][1:] == ["percent", "grid, 3 values", "1, 2, 3", "heat maps&#x27; x"]
    assert axes["c"][4] == "one panel per value"
    # the empty cells in words, per map: as the PNG maps say them
    assert page.count("white: 2 cells not run; grey: 2 cells where no run finished (diverged, "
                      "error or no value).") == len(rf.METRICS)
    assert "white: 2 cells not run.</p>" in page  # the stability map
    assert 'id="session">The last call that finished computed 10 runs on 2 workers' in page
    assert "summary-behind" not in page and "runs-capped" not in page
    assert "# made up" in page  # study.toml
    assert '<a href="results.parquet">' in page


def test_each_map_cell_is_the_median_of_its_runs_and_the_empty_cells_are_marked(sweep_dir):
    data = read_sweep_folder(sweep_dir)
    rows = rf.sweep_rows()
    metric = rf.METRICS[0]
    maps = median_maps(data.table, metric, ("a", "b"), "c", data.study["grid"])
    figure = map_figure(maps, ("a", "b"), "c", data.study["units"], "Viridis",
                        maps.colour_range(), metric, "median {value:.5g} over {runs} runs",
                        ".3g")
    values = [t for t in figure.data if t.name != "no run finished"]
    grey = [t for t in figure.data if t.name == "no run finished"]
    assert len(values) == 2 and [list(t.x) for t in values] == [["1", "2", "3"]] * 2
    for panel, c in zip(values, rf.GRID["c"], strict=True):
        for i, b in enumerate(rf.GRID["b"]):
            for j, a in enumerate(rf.GRID["a"]):
                cell = [r for r in rows if (r["a"], r["b"], r["c"]) == (a, b, c)]
                kept = [r[metric] for r in cell if r["status"] not in ("diverged", "error")]
                z = panel.z[i][j]
                text = panel.text[i][j]
                if not cell:
                    assert math.isnan(z) and text.endswith("not run")
                elif not kept:
                    assert math.isnan(z) and "none finished" in text
                else:
                    assert z == pytest.approx(float(np.median(kept)), rel=1e-12)
                    assert text.endswith(f"median {np.median(kept):.5g} over {len(cell)} runs")
    # grey: cell (a = 1, b = 20) in both panels (its run diverged, or stopped with an error)
    assert len(grey) == 2
    for trace in grey:
        marked = np.argwhere(np.asarray(trace.z, dtype=float) == 1.0).tolist()
        assert marked == [[1, 0]]


def test_a_table_of_many_runs_shows_the_head_of_each_order_of_all_of_them(tmp_path):
    grid = {"a": [float(k) for k in range(30)], "b": [float(k) for k in range(20)]}
    study = rf.sweep_study(runs=600, grid=grid)
    rng = np.random.default_rng(1)
    rows = [{"run": k, "draw": 0, "a": float(k // 20), "b": float(k % 20), "c": 0.0,
             "status": "ok", "message": "", rf.METRICS[0]: float(rng.normal(5, 2)),
             rf.METRICS[1]: float(rng.normal(2, 1))} for k in range(600)]
    rows[17][rf.METRICS[0]] = math.nan
    table = rf.results_table(rows)
    folder = tmp_path / "big"
    folder.mkdir()
    (folder / "study.json").write_text(json.dumps(study))
    import pyarrow.parquet as pq

    pq.write_table(table, folder / "results.parquet")
    data = read_sweep_folder(folder)
    page = sweep_page(data, folder)
    assert f"The table shows {MAX_TABLE_ROWS} of the 600 runs" in page
    shown, columns = run_rows(data.table, data.study)
    figure = table_figure(shown, columns, MAX_TABLE_ROWS)
    assert len(figure.data[0].cells.values[0]) == MAX_TABLE_ROWS
    labels = [b.label for b in figure.layout.updatemenus[0].buttons]
    high = figure.layout.updatemenus[0].buttons[labels.index(f"{rf.METRICS[0]} (high first)")]
    low = figure.layout.updatemenus[0].buttons[labels.index(rf.METRICS[0])]
    k = [c.key for c in columns].index(rf.METRICS[0])
    values = [r[rf.METRICS[0]] for r in rows if not math.isnan(r[rf.METRICS[0]])]
    for button, best in ((high, max(values)), (low, min(values))):
        cells = button.args[0]["cells.values"][0]
        assert len(cells[k]) == MAX_TABLE_ROWS
        assert cells[k][0] == doc.format_value(best)  # of all 600 runs, not of the first 250
    assert "n/a" not in low.args[0]["cells.values"][0][k]  # the run without a value: last
    assert "No summary.json" in page


def test_runs_without_a_value_sort_last_both_ways():
    rows = [{"x": 2.0}, {"x": None}, {"x": math.nan}, {"x": -1.0}, {"x": 5.0}]
    for descending, expected in ((False, [-1.0, 2.0, 5.0]), (True, [5.0, 2.0, -1.0])):
        order = [r["x"] for r in sorted_rows(rows, "x", descending)]
        assert order[:3] == expected
        assert order[3] is None and math.isnan(order[4])


def test_a_study_with_one_main_axis_draws_distributions(tmp_path):
    folder = rf.sweep_folder(tmp_path / "one")
    study = json.loads((folder / "study.json").read_text())
    study["main_axes"] = ["a"]
    (folder / "study.json").write_text(json.dumps(study))
    page = sweep_page(read_sweep_folder(folder), folder)
    assert "<h2>Distributions</h2>" in page and "<h2>Heat maps</h2>" not in page
    assert "each metric against a" in page


def test_a_summary_behind_the_table_is_said(sweep_dir):
    summary = json.loads((sweep_dir / "summary.json").read_text())
    summary["runs_finished"] = 8
    (sweep_dir / "summary.json").write_text(json.dumps(summary))
    page = sweep_page(read_sweep_folder(sweep_dir), sweep_dir)
    assert "summary.json counts 8 finished runs, results.parquet holds 10" in page


# -------------------------------------------------------------------------------- tune

@pytest.fixture()
def tune_dir(tmp_path):
    return rf.tune_folder(tmp_path / "tuned")


def test_the_tune_page_shows_what_was_tuned_the_settings_the_history_and_scores(tune_dir):
    data = read_tune_folder(tune_dir)
    page = tune_page(data, tune_dir)
    assert ("<title>imekf tune: speed_rms on the first 70 % of the log drive.csv (motor "
            "motulator-2.2kw)</title>") in page
    settings = {r[0]: r for r in html_table(page, "settings-tuned")}
    assert list(settings) == list(rf.TUNED)
    for name, (tuned, base, unit) in rf.TUNED.items():
        assert settings[name][1:5] == [doc.escape(unit), doc.format_value(base),
                                       doc.format_value(tuned), doc.format_value(tuned / base)]
        assert settings[name][5] == f"{math.log10(tuned / base):+.2f}"
    assert doc.escape("On the validation data the tuned settings score 3.7 against the base "
                      "settings' 6.7 (-44.8 %; lower is better).") in page
    scores = html_table(page, "scores")
    assert [r[:3] for r in scores] == [["default", "tuning", "6.2"],
                                       ["default", "validation", "6.7"],
                                       ["tuned", "tuning", "4.2"], ["tuned", "validation", "3.7"]]
    assert scores[0][-2] == "n/a"  # no flux angle on a log
    assert page.count(f'style="background:{doc.VERDICT_COLOURS["ok"]}">ok') == 2  # tuned rows
    assert "search box (decades each side)" in page and "the evaluation budget was used" in page
    assert "STOPPED EARLY" not in page and "not-improved" not in page
    assert 'id="ekf-file"># imekf tune: made up' in page
    figure = history_figure(data.history, 6.2, "speed_rms")
    by_name = {t.name: t for t in figure.data}
    assert list(by_name["best of the generation"].y) == rf.HISTORY["best"]
    assert list(by_name["best so far"].y) == rf.HISTORY["best_so_far"]
    assert list(by_name["median of the generation"].y) == rf.HISTORY["median"]
    assert figure.layout.shapes[0].y0 == 6.2  # the base settings' objective


def test_a_search_stopped_early_and_not_improved_is_said(tmp_path):
    summary = rf.tune_summary()
    summary.update(stop_reason="interrupted", stopped_early=True, improved=False)
    for entry in summary["tuned"].values():
        entry.pop("base")
    folder = rf.tune_folder(tmp_path / "t", summary)
    page = tune_page(read_tune_folder(folder), folder)
    assert ("STOPPED EARLY: the search was interrupted (Ctrl-C, SIGINT) after 3 generations"
            in page)
    assert "No candidate beat the base settings" in page
    row = html_table(page, "settings-tuned")[0]
    assert row[2] == "n/a" and row[4] == "n/a" and row[5] == ""  # no base recorded


def test_a_tuning_on_scenarios_names_them_and_the_held_out_ones(tmp_path):
    summary = rf.tune_summary()
    for key in ("log", "motor", "rows", "tune_fraction"):
        summary.pop(key)
    summary.update(scenarios=["load-step", "low-speed"], held_out=["reversal"], scheduler=None)
    for row in summary["validation"]:
        row["scenario"] = "load-step" if row["part"] == "tuning" else "reversal"
    folder = rf.tune_folder(tmp_path / "t", summary)
    page = tune_page(read_tune_folder(folder), folder)
    assert "imekf tune: speed_rms on the scenarios load-step, low-speed</title>" in page
    assert ["held-out scenarios", "reversal"] in html_table(page, "tuning")
    assert html_table(page, "scores")[1][:3] == ["default", "validation", "reversal"]


# ---------------------------------------------------------------------------- identify

@pytest.fixture()
def motor_file(tmp_path):
    return rf.identify_files(tmp_path / "id")


def test_the_identify_page_shows_the_fits_numbers(motor_file):
    files = read_identify_files(motor_file)
    page = identify_page(files, motor_file)
    assert "<title>imekf identify: t (m.toml)</title>" in page
    identified = {r[0]: r for r in html_table(page, "identified")}
    assert identified["L_sigma = sigma L_s"][1:6] == ["25.1", "0.02", "mH", "0.08 %",
                                                      "single-axis"]
    assert identified["R_s"][1:4] == ["3.71", "0.05", "ohm"]
    assert identified["L_M"][2] == "" and identified["L_M"][4] == "not determined"
    assert identified["R_R"][-1] == "POORLY DETERMINED"
    assert 'id="poorly-determined">Poorly determined (interval wider than 10 %): ' \
           "rotor_resistance" in page
    motor = {r[0]: r[1] for r in html_table(page, "motor")}
    assert motor["stator_resistance"] == "3.7" and motor["magnetizing_inductance"] == "220"
    assert motor["pole_pairs"] == "2"
    assert "Residual RMS 0.0215 A." in page and "Residual RMS 0.0203 A." in page
    assert html_table(page, "test-dc-values")[1][:4] == ["inverter voltage error", "14.3",
                                                         "0.04", "V"]
    assert "400 samples: every sample drawn" in page
    assert 'id="motor-file">[motor]' in page and "Not drawn" not in page


def test_a_test_of_many_samples_keeps_its_extremes_at_their_times(motor_file):
    files = read_identify_files(motor_file)
    traces = files.traces["single-axis"]
    figure = fit_figure("single-axis", traces, 100)
    measured = figure.data[0]
    assert measured.name == "measured" and len(measured.x) == 100
    assert max(measured.y) == pytest.approx(traces["measured_a"].max(), rel=1e-6)
    assert min(measured.y) == pytest.approx(traces["measured_a"].min(), rel=1e-6)
    k = int(np.argmax(traces["measured_a"]))
    assert traces["t"][k] in list(measured.x)  # drawn at its own time
    dc = fit_figure("dc", files.traces["dc"], 6000).data[0]
    assert dc.mode == "markers" and list(dc.x) == list(files.traces["dc"]["t"])


def test_an_identification_without_its_currents_lists_them_as_not_drawn(motor_file):
    (motor_file.parent / "m-fits.parquet").unlink()
    page = identify_page(read_identify_files(motor_file), motor_file)
    assert "Not drawn (no m-fits.parquet): the currents of dc, single-axis." in page


# ------------------------------------------------------------------------------ helpers

@pytest.mark.parametrize("bucket", [1, 3, 7, 50])
def test_envelope_indices_point_at_the_envelope(bucket):
    values = np.random.default_rng(bucket).normal(size=1003)
    index = envelope_indices(values, bucket)
    assert np.array_equal(values[index], envelope(values, bucket))
    assert np.all(np.diff(index) >= 0) and index[-1] <= values.size - 1


def test_the_statuses_and_kinds_read_are_the_commands():
    from imekf.identify.checks import KINDS
    from imekf.reports.html.result_files import IDENTIFY_KINDS, STATUSES
    from imekf.sweep.runs import STATUSES as RUN_STATUSES

    assert STATUSES == RUN_STATUSES and IDENTIFY_KINDS == KINDS


def test_the_results_table_of_a_run_without_a_message_column_type(tmp_path):
    """An all-empty message column stored as nulls is read as empty text."""
    folder = rf.sweep_folder(tmp_path / "s")
    import pyarrow.parquet as pq

    table = pq.read_table(folder / "results.parquet")
    table = table.set_column(table.column_names.index("message"), "message",
                             pa.nulls(table.num_rows))
    pq.write_table(table, folder / "results.parquet")
    data = read_sweep_folder(folder)
    assert data.table.column("message").to_pylist() == [""] * table.num_rows
