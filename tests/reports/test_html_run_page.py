"""The run page's data: which traces, how decimated, the envelope kept; the page:
self-contained, plotly embedded once, under 10 MB for a 3.5 s run, limits shown."""

import re

import numpy as np
import pytest

from imekf.reports.drive_report import TRACE_UNITS
from imekf.reports.html import document as doc
from imekf.reports.html.run_page import RUN_PANELS, linked_figure, panel_data, run_page

N = 35_000  # a 3.5 s run at 10 kHz


@pytest.fixture(scope="module")
def columns():
    """Every trace column of a run folder, as noise (the worst case for the page size)."""
    rng = np.random.default_rng(19)
    record = {name: rng.normal(size=N) for name in TRACE_UNITS}
    record["t"] = np.arange(N) * 1e-4
    for name in TRACE_UNITS:
        if name.startswith("p_"):
            record[name] = rng.uniform(1e-6, 1e-2, size=N)
    record["speed_rpm"] = np.full(N, 1500.0)
    record["speed_rpm_hat"] = np.full(N, 1500.0)
    record["speed_rpm_hat"][20_001] = 1530.0  # one sample 30 rpm off
    return record


def document(met=True):
    return {"metrics": {"flux_magnitude_ripple_percent": 0.5 if met else 3.0,
                        "steady_speed_rpm": 1500.0, "electrical_frequency_hz": 50.0},
            "limits": {"flux_magnitude_ripple_percent": {"text": "< 1 %", "lower": None,
                                                         "upper": 1.0, "met": met}},
            "assessment": {"verdict": "ok", "rule": "the rule"},
            "settings": {"scenario": "noise", "motor": "m", "steady_window_s": 0.5,
                         "drive": {"sensing": {"sensorless": True},
                                   "estimator": {"name": "ekf",
                                                 "ekf": {"process_noise_speed": 2.5}}}},
            "diverged": False}


def test_the_page_draws_every_panel_decimated_to_the_stated_maximum(columns):
    data = panel_data(columns, max_points=20_000)
    d = data["decimation"]
    assert (d.samples, d.bucket, d.points) == (N, 4, 17_500)
    assert d.step == pytest.approx(2e-4) and d.start == 0.0
    assert [p["title"] for p in data["panels"]] == [p.title for p in RUN_PANELS]
    drawn = {t["label"] for p in data["panels"] for t in p["traces"]}
    assert {"reference", "true", "estimated", "estimated - true", "true |psi_r|",
            "estimated psi_beta", "load", "i_q*", "sigma omega (el. rad/s)"} <= drawn
    assert data["missing"] == []
    for panel in data["panels"]:
        for trace in panel["traces"]:
            assert trace["y"].dtype == np.float32 and len(trace["y"]) == d.points


def test_derived_traces_are_taken_before_decimation_and_keep_the_spike(columns):
    data = panel_data(columns, max_points=20_000)
    error = data["panels"][1]["traces"][0]
    assert error["source"] == ("diff", "speed_rpm_hat", "speed_rpm")
    assert error["y"].max() == pytest.approx(30.0) and error["y"].min() == 0.0
    sigma = data["panels"][-1]["traces"][-1]["y"]
    assert sigma.max() == pytest.approx(np.sqrt(columns["p_omega"].max()), rel=1e-6)
    assert data["panels"][-1]["log"] is True


def test_missing_columns_are_named_not_invented(columns):
    old = {k: v for k, v in columns.items() if not k.startswith("p_") and k not in ("i_d",)}
    data = panel_data(old)
    titles = [p["title"] for p in data["panels"]]
    assert "estimator covariance: sqrt(P_ii)" not in titles
    assert any("i_d" in m for m in data["missing"])
    assert sum("sigma" in m for m in data["missing"]) == 5


def test_all_rows_share_one_zoomable_time_axis(columns):
    figure = linked_figure(panel_data(columns))
    n = len(RUN_PANELS)
    assert figure.layout["xaxis"].matches == f"x{n}"  # all follow the bottom row's axis
    for k in range(2, n):
        assert figure.layout[f"xaxis{k}"].matches == f"x{n}"
    assert figure.layout["yaxis7"].type == "log"
    assert figure.data[0].x0 == 0.0 and figure.data[0].dx == pytest.approx(2e-4)


def test_the_page_is_self_contained_and_under_10_mb(columns):
    html = run_page(columns, document())
    size = len(html.encode())
    assert size < 10e6, size
    js = doc.plotly_js()
    assert html.count(js[:400]) == 1  # plotly.js embedded exactly once
    ours = html.replace(js, "")  # the page without the bundle: nothing fetched from anywhere
    assert "src=" not in ours and "https://" not in ours and "http://" not in ours
    assert 'id="decimation"' in html and "buckets of 4 samples" in html
    assert "process_noise_speed" in html and "2.5" in html  # the settings


def test_metrics_table_shows_thresholds_and_verdicts(columns):
    small = {k: v[:2000] for k, v in columns.items()}
    good, bad = run_page(small, document(True)), run_page(small, document(False))
    assert "&lt; 1 %" in good and ">met<" in good and "NOT MET" not in good
    row = bad[bad.index("flux_magnitude_ripple_percent"):][:400]
    assert "NOT MET" in row and doc.VERDICT_COLOURS["NOT MET"] in row
    assert 'id="verdict"' in good


def test_diverged_run_says_so(columns):
    small = {k: v[:2000] for k, v in columns.items()}
    d = document() | {"diverged": True, "divergence_message": "EKF covariance non-finite"}
    assert "EKF covariance non-finite" in run_page(small, d)


def test_settings_are_flattened_and_json_safe():
    pairs = dict(doc.flatten({"a": {"b": 1, "c": {"d": [1, 2]}}, "e": "x"}))
    assert pairs == {"a.b": 1, "a.c.d": [1, 2], "e": "x"}
    table = doc.settings_table({"a": {"c": {"d": [1, 2]}}, "e": "x", "f": {}})
    rows = re.findall(r"<tr><td>(.*?)</td><td>(.*?)</td></tr>", table)
    assert rows == [("a.c.d", "[1, 2]"), ("e", "x"), ("f", "{}")]  # lists and {} as JSON
    assert doc.format_value(float("nan")) == "n/a" and doc.format_value(None) == "n/a"


def test_load_steps_get_full_resolution_windows(columns):
    from imekf.reports.html.run_page import event_data, find_events

    record = dict(columns)
    load = np.zeros(N)
    load[15_000:15_010] = np.linspace(0.0, 14.6, 10)  # a 1 ms ramp, as load-step has
    load[15_010:25_000] = 14.6
    record["load_torque"] = load
    record["speed_reference_rpm"] = np.full(N, 1438.0)
    events = find_events(record)
    assert [round(t, 4) for t, _ in events] == [1.5001, 2.5]
    assert events[0][1] == "load step, 0 -> 14.6" and events[1][1] == "load step, 14.6 -> 0"
    window = event_data(record, events[0][0])
    d = window["decimation"]
    assert not d.decimated and d.samples == 400  # 40 ms at 10 kHz, every sample
    torque = next(p for p in window["panels"] if p["title"] == "torque")
    load_drawn = next(t["y"] for t in torque["traces"] if t["label"] == "load")
    np.testing.assert_array_equal(load_drawn, load[14_801:15_201].astype(np.float32))
    html = run_page(record, document())
    assert "t = 1.5 s: load step, 0 -&gt; 14.6" in html and 'id="event-plot-1"' in html


def test_the_title_names_the_estimator_and_the_feedback():
    from imekf.reports.html.run_page import run_title

    assert run_title(document()) == "noise: m, sensorless (ekf)"
    sensored = document()
    sensored["settings"]["drive"] = {"sensing": {"sensorless": False},
                                     "estimator": {"name": "mras"}}
    assert run_title(sensored) == "noise: m, sensored (mras estimating)"
    flat = document()  # one flat table of drive settings
    flat["settings"]["drive"] = {"sensorless": False, "estimator": "ekf-rr"}
    assert run_title(flat) == "noise: m, sensored (ekf-rr estimating)"


def test_the_title_and_the_estimator_line_come_from_the_runs_estimator_entry(columns):
    from imekf.reports.html.run_page import run_title

    small = {k: v[:2000] for k, v in columns.items()}
    d = document() | {"estimator": {"name": "ekf-rr", "description": "EKF + R_r, speed "
                                    "measured", "reads_measured_speed": True,
                                    "mode": "speed-sensored (ekf-rr reads the measured speed)"}}
    assert run_title(d) == "noise: m, speed-sensored (ekf-rr reads the measured speed)"
    html = run_page(small, d)
    assert "<h1>noise: m, speed-sensored (ekf-rr reads the measured speed)</h1>" in html
    assert ("Estimator <code>ekf-rr</code>: EKF + R_r, speed measured (it reads the measured "
            "speed: not a sensorless result).") in html


def test_a_run_that_failed_its_reference_says_what_and_why(columns):
    small = {k: v[:2000] for k, v in columns.items()}
    d = document() | {"failed_reference": True, "failure_message": "the motor ran away: ...; "
                      "likely causes, most likely first: (1) the inverter's dead time"}
    html = run_page(small, d)
    assert '<p class="banner" id="failure">The run failed its reference: the motor ran ' \
           "away: ...; likely causes, most likely first: (1) the inverter&#x27;s dead time" \
           in html
    assert 'id="failure"' not in run_page(small, document())


def test_the_extra_states_table_says_final_truth_and_error(columns):
    from imekf.reports.html.run_page import extra_state_rows

    d = document() | {"extra_states": {
        "stator_resistance": {"symbol": "R_s", "unit": "ohm", "column": "stator_resistance_ohm",
                              "final": 4.8, "truth": 4.7, "error": 2.1276, "error_unit": "%",
                              "window_s": [3.0, 3.5]},
        "load_torque": {"symbol": "T_L", "unit": "N m", "column": "load_torque_nm",
                        "final": 7.0, "truth": None, "error": None, "error_unit": "N m",
                        "window_s": [1.2, 1.2]}}}
    assert extra_state_rows(d) == [
        ["R_s", 4.8, 4.7, "ohm", "+2.13 %", "mean of t = 3 - 3.5 s"],
        ["T_L", 7.0, "", "N m", "", "t = 1.2 s, the last row"]]
    html = run_page({k: v[:2000] for k, v in columns.items()}, d)
    assert '<table id="extra-states">' in html
