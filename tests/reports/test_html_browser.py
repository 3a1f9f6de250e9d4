"""The pages in a real browser: headless Chromium opens report.html from its file (no
server, no network), no console error or exception, the plots are drawn with every
trace, zooming one row zooms them all, and the screenshot is not blank.

Under CI=true Chromium must be there (.ci/run installs the Debian package); elsewhere
the tests skip, saying why."""

from pathlib import Path

import pytest
from browser_page import screenshot_spread, visit

PLOTS = "[...document.querySelectorAll('.js-plotly-plot')]"
QUERIES = {
    "plots": f"{PLOTS}.map(d => d.id)",
    "traces": f"{PLOTS}.map(d => d.data.length)",
    "drawn_lines": "[...document.querySelectorAll('.scatterlayer .trace path.js-line')]"
                   ".filter(p => (p.getAttribute('d') || '').length > 20).length",
    "decimation": "(document.getElementById('decimation') || {}).textContent || ''",
    "metrics_rows": "document.querySelectorAll('#metrics tbody tr').length",
}


def _check_page(page: Path, shot: Path, **kwargs):
    seen = visit(page, QUERIES | kwargs.pop("queries", {}), **kwargs)
    assert seen.problems == [], seen.problems
    shot.write_bytes(seen.screenshot)
    spread, inked = screenshot_spread(seen.screenshot)
    assert spread > 0.05 and inked > 0.02, (spread, inked)  # not a blank page
    return seen


def test_without_chromium_ci_fails_and_elsewhere_skips(monkeypatch):
    import shutil

    import browser_page

    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None)
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true but no Chromium"):
        browser_page.chromium_or_skip()
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception, match="no Chromium on this machine"):
        browser_page.chromium_or_skip()


def test_a_page_with_an_error_is_caught(tmp_path):
    """The detector works: a console error and an exception are both reported."""
    page = tmp_path / "bad.html"
    page.write_text("<html><body><p id='x'>x</p><script>console.error('boom');"
                    "missing_function();</script></body></html>")
    seen = visit(page, {}, ready="true")
    assert any("boom" in p for p in seen.problems)
    assert any("missing_function" in p for p in seen.problems)


def test_run_page_in_chromium(quick_run_folder, tmp_path):
    from imekf.io.tables import read_table
    from imekf.reports.html.run_page import panel_data

    data = panel_data(read_table(quick_run_folder / "traces.csv"))
    expected = sum(len(p["traces"]) for p in data["panels"])
    zoom = (f"(async () => {{ const d = {PLOTS}[0]; "
            "await Plotly.relayout(d, {'xaxis7.range': [0.94, 0.97]}); "
            "return [1, 2, 3, 4, 5, 6, 7].map(k => d._fullLayout['xaxis' + (k > 1 ? k : '')]"
            ".range); })()")
    seen = _check_page(quick_run_folder / "report.html", tmp_path / "run.png",
                       queries={"zoomed": zoom})
    r = seen.results
    assert r["plots"] == ["traces-plot", "detail-plot", "event-plot-0"]  # load step at 0.95 s
    assert r["traces"][0] == expected == 23
    assert r["drawn_lines"] >= expected  # every line has a path
    assert "samples" in r["decimation"] and r["metrics_rows"] >= 8
    # linked axes: zooming the bottom row zoomed every row to the same window
    assert len(r["zoomed"]) == 7
    for lo, hi in r["zoomed"]:
        assert (lo, hi) == pytest.approx((0.94, 0.97))


CENTRE = "(() => {{ const r = {}.getBoundingClientRect(); return [r.x + r.width / 2, " \
         "r.y + r.height / 2]; }})()"
MENU = "document.querySelector('#comparison-table .updatemenu-header')"
HIGH_FIRST = ("[...document.querySelectorAll('#comparison-table .updatemenu-dropdown-button')]"
              ".find(b => b.textContent == 'speed err RMS (rpm) (high first)')")
RMS_CELLS = "document.getElementById('comparison-table').data[0].cells.values[3]"


def test_compare_page_in_chromium(quick_compare_folder, tmp_path):
    queries = {"table": "document.querySelectorAll('#comparison-table .table').length",
               "sort_menu": "document.querySelectorAll('#comparison-table "
                            ".updatemenu-container').length",
               "verdict_cells": "document.querySelectorAll('#verdicts td').length",
               "before": RMS_CELLS,
               # a user opens the sort menu and picks a column, high values first
               "open_menu": ("click", CENTRE.format(MENU)),
               "pick": ("click", CENTRE.format(HIGH_FIRST)),
               "after": RMS_CELLS,
               "menu_shows": f"{MENU}.textContent"}
    seen = _check_page(quick_compare_folder / "report.html", tmp_path / "compare.png",
                       queries=queries, height=3000)
    r = seen.results
    assert r["plots"] == ["comparison-table", "scenario-plot-0", "scenario-plot-1"]
    assert r["traces"] == [1, 8, 8]  # table; per scenario 2 x 3 speed lines + 2 errors
    assert r["drawn_lines"] >= 16
    assert r["table"] == 1 and r["sort_menu"] == 1
    assert r["verdict_cells"] == 2 * 3
    assert r["menu_shows"] == "speed err RMS (rpm) (high first)"
    numbers = [float(v) for v in r["before"] if v != "n/a"]
    assert [float(v) for v in r["after"] if v != "n/a"] == sorted(numbers, reverse=True)


RUNS_MENU = "document.querySelector('#runs-table .updatemenu-header')"
RUNS_HIGH_FIRST = ("[...document.querySelectorAll('#runs-table .updatemenu-dropdown-button')]"
                   ".find(b => b.textContent == 'speed_error_rms_rpm_steady (high first)')")
RUNS_CELLS = "document.getElementById('runs-table').data[0].cells.values[5]"


def test_sweep_page_in_chromium(tmp_path):
    import result_folders

    from imekf.reports.html.sweep_page import write_sweep_page

    folder = result_folders.sweep_folder(tmp_path / "sweep")
    queries = {"before": RUNS_CELLS, "open_menu": ("click", CENTRE.format(RUNS_MENU)),
               "pick": ("click", CENTRE.format(RUNS_HIGH_FIRST)), "after": RUNS_CELLS,
               "heat_maps": "document.querySelectorAll('.heatmaplayer .hm image').length"}
    seen = _check_page(write_sweep_page(folder), tmp_path / "sweep.png", queries=queries,
                       height=3600)
    r = seen.results
    assert r["plots"] == ["map-plot-0", "map-plot-1", "map-plot-stability", "runs-table"]
    # two panels (c = 1, 2) a map, each with the grey cells where no run finished
    assert r["traces"] == [4, 4, 2, 1]
    assert r["heat_maps"] == 4 + 4 + 2
    numbers = [float(v) for v in r["before"] if v != "n/a"]
    assert [float(v) for v in r["after"] if v != "n/a"] == sorted(numbers, reverse=True)


def test_tune_page_in_chromium(tmp_path):
    import result_folders

    from imekf.reports.html.tune_page import write_tune_page

    folder = result_folders.tune_folder(tmp_path / "tuned")
    seen = _check_page(write_tune_page(folder), tmp_path / "tune.png")
    assert seen.results["plots"] == ["history-plot"] and seen.results["traces"] == [3]
    assert seen.results["drawn_lines"] >= 2  # the median and the best so far


def test_identify_page_in_chromium(tmp_path):
    import result_folders

    from imekf.reports.html.identify_page import write_identify_page

    motor_file = result_folders.identify_files(tmp_path / "id")
    seen = _check_page(write_identify_page(motor_file), tmp_path / "identify.png", height=3000)
    assert seen.results["plots"] == ["fit-plot-0", "fit-plot-1"]
    assert seen.results["traces"] == [3, 3]
    assert seen.results["drawn_lines"] >= 3  # the single-axis test's (the DC test: markers)
