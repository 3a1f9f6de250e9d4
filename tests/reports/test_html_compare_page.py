"""The compare page's data: the sort menu's orders, verdict colours, runs on one axis."""


import numpy as np
import pytest

from imekf.reports.compare_report import COLUMNS
from imekf.reports.html import document as doc
from imekf.reports.html.compare_page import compare_page, joined_record, table_figure, verdict_grid


def row(scenario, estimator, verdict, rms):
    r = {k: 0.0 for k, _, _ in COLUMNS}
    r.update(scenario=scenario, estimator=estimator, verdict=verdict, extra_error="-",
             speed_error_rms_rpm=rms, diverged=verdict == "diverged")
    return r


ROWS = [row("a", "ekf", "ok", 2.0), row("a", "mras", "failed", 50.0),
        row("b", "ekf", "biased", 7.5), row("b", "mras", "diverged", float("nan"))]


def _button(figure, label):
    return next(b for b in figure.layout.updatemenus[0].buttons if b.label.strip() == label)


def test_the_sort_menu_orders_each_column_with_na_last():
    figure = table_figure(ROWS)
    heading = dict((k, h) for k, h, _ in COLUMNS)["speed_error_rms_rpm"]
    column = [k for k, _, _ in COLUMNS].index("speed_error_rms_rpm")
    low = _button(figure, heading).args[0]["cells.values"][0][column]
    high = _button(figure, f"{heading} (high first)").args[0]["cells.values"][0][column]
    assert low == ["2.00", "7.50", "50.00", "n/a"]
    assert high == ["50.00", "7.50", "2.00", "n/a"]
    n_buttons = len(figure.layout.updatemenus[0].buttons)
    assert n_buttons == 2 * len(COLUMNS)


def test_verdict_cells_are_coloured_and_follow_the_sort():
    figure = table_figure(ROWS)
    v = [k for k, _, _ in COLUMNS].index("verdict")
    fill = figure.data[0].cells.fill.color[v]
    assert list(fill) == [doc.VERDICT_COLOURS[r["verdict"]] for r in ROWS]
    args = _button(figure, "verdict").args[0]
    verdicts = args["cells.values"][0][v]
    assert verdicts == sorted(r["verdict"] for r in ROWS)
    assert args["cells.fill.color"][0][v] == [doc.VERDICT_COLOURS[x] for x in verdicts]
    grid = verdict_grid(ROWS)
    assert grid.count("<tr>") == 3 and doc.VERDICT_COLOURS["diverged"] in grid  # head + 2


def test_runs_of_a_scenario_share_one_axis_and_a_short_run_is_padded():
    t = np.arange(100) * 1e-4
    full = {"t": t, "speed_rpm": np.ones(100), "speed_rpm_hat": np.ones(100),
            "speed_reference_rpm": np.ones(100)}
    short = {k: v[:40] for k, v in full.items()}
    joined = joined_record({"ekf": full, "mras": short})
    assert len(joined["t"]) == 100
    assert np.isnan(joined["mras/speed_rpm"][40:]).all()
    assert not np.isnan(joined["mras/speed_rpm"][:40]).any()


def test_the_page_has_a_plot_per_scenario_and_says_when_traces_are_missing():
    t = np.arange(5000) * 1e-4
    run = {"t": t, "speed_rpm": np.sin(t), "speed_rpm_hat": np.sin(t) + 0.01,
           "speed_reference_rpm": np.zeros_like(t)}
    html = compare_page(ROWS, {"scenarios": [{"scenario": "a", "description": "first",
                                              "motor": "m", "duration_s": 0.5}]},
                        {"a": {"ekf": run, "mras": run}}, max_points=1000)
    assert 'id="scenario-plot-0"' in html and 'id="scenario-plot-1"' not in html
    assert "No traces of this scenario" in html and "first" in html
    assert "buckets of 10 samples" in html
    assert html.count(doc.plotly_js()[:400]) == 1
    assert len(html.encode()) < 10e6


def test_sort_key_puts_non_numbers_last():
    figure = table_figure([row("a", "x", "ok", float("inf")), row("b", "y", "ok", 1.0)])
    column = [k for k, _, _ in COLUMNS].index("speed_error_rms_rpm")
    heading = dict((k, h) for k, h, _ in COLUMNS)["speed_error_rms_rpm"]
    assert _button(figure, heading).args[0]["cells.values"][0][column][0] == "1.00"


@pytest.mark.parametrize("bad", [[{"scenario": "a"}], {"not": "a list"}])
def test_a_malformed_comparison_file_names_file_and_row(tmp_path, bad):
    import json

    from imekf.errors import InputDataError
    from imekf.reports.html.compare_page import read_compare_folder

    (tmp_path / "comparison.json").write_text(json.dumps(bad))
    with pytest.raises(InputDataError, match="comparison.json"):
        read_compare_folder(tmp_path)


def test_the_sensored_estimators_have_their_own_verdicts_table_and_plots():
    """ekf-rr reads the measured speed: its verdicts and its table stand apart (not ranked
    with the sensorless estimators), its plot row is marked, its error drawn on its own row;
    a row's ``sensored`` flag is taken, the registry asked for a row without one."""
    from imekf.reports.html.compare_page import scenario_panels

    rows = ROWS + [row("a", "ekf-rr", "ok", 1.0) | {"sensored": True},
                   row("b", "current-model", "ok", 0.5)]
    grid = verdict_grid(rows)
    sensorless, sensored = grid.split('<table id="verdicts-sensored">')
    assert '<table id="verdicts">' in sensorless and "<h3>Sensorless</h3>" in sensorless
    assert "ekf-rr" not in sensorless and "current-model" not in sensorless
    assert "<th>ekf-rr</th><th>current-model</th>" in sensored
    assert "<h3>Sensored: reads the measured speed" in sensorless  # its heading, before it
    html = compare_page(rows, {}, {})
    assert 'id="comparison-table"' in html and 'id="comparison-table-sensored"' in html
    names = ["ekf-rr", "ekf", "mras"]
    panels = scenario_panels(names, {r["estimator"]: r for r in rows if r["scenario"] == "a"})
    assert [p.title for p in panels] == [
        "ekf (sensorless): speed (ok)", "mras (sensorless): speed (failed)",
        "ekf-rr (sensored: reads the measured speed): speed (ok)",
        "speed estimation error, estimated - true (sensorless)",
        "speed estimation error, estimated - true (sensored: reads the measured speed)"]
    assert [tr.label for tr in panels[3].traces] == ["ekf", "mras"]
    assert [tr.label for tr in panels[4].traces] == ["ekf-rr"]
