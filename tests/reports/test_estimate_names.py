"""The figure and the page of ``imekf estimate --plot`` name the estimator that ran and
draw its extra states (from its descriptors)."""

import numpy as np

from imekf.estimators.ekf import EkfConfig, EstimateResult


def made_estimate(estimator: str, extras: dict) -> EstimateResult:
    n = 400
    t = np.arange(n) * 1e-4
    angle = 2 * np.pi * 25 * t
    states = np.column_stack([np.cos(angle), np.sin(angle), 0.9 * np.cos(angle),
                              0.9 * np.sin(angle), np.full(n, 150.0)])
    return EstimateResult(time=t, stator_current=states[:, :2], rotor_flux=states[:, 2:4],
                          electrical_speed=states[:, 4], covariance_diagonal=np.ones((n, 5)),
                          innovation=np.zeros((n, 2)), pole_pairs=2,
                          config=EkfConfig(sample_period=1e-4), estimator=estimator,
                          extra_states=extras)


def test_the_figure_names_the_estimator_and_draws_its_extra_states(tmp_path, monkeypatch):
    from imekf.reports.estimate_report import plot_estimate
    from imekf.reports.plotting import plt

    figures = []
    close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig: (figures.append(fig), close(fig)))
    resistance = np.linspace(3.7, 4.1, 400)
    plot_estimate(made_estimate("ekf-rs", {"stator_resistance": resistance}),
                  tmp_path / "e.png", measured_rpm=np.full(400, 1500.0))
    (figure,) = figures
    axes = figure.axes
    assert len(axes) == 4 and axes[0].get_title() == "estimates of ekf-rs"
    labels = [line.get_label() for ax in axes for line in ax.get_lines()]
    assert "estimated (ekf-rs)" in labels and "measured" in labels
    assert "psi_alpha (ekf-rs)" in labels and "estimated R_s (ekf-rs)" in labels
    assert axes[3].get_ylabel() == "R_s (ohm)"
    np.testing.assert_array_equal(axes[3].get_lines()[0].get_ydata(), resistance)
    assert not any("EKF" in text for text in labels + [ax.get_title() for ax in axes])


def test_the_page_draws_the_extra_states_under_their_columns(tmp_path):
    from imekf.reports.html.estimate_page import write_estimate_page

    result = made_estimate("ekf-load", {"load_torque": np.full(400, 7.0)})
    page = write_estimate_page(tmp_path / "e.html", result, np.zeros((400, 2)), None,
                               {"log": "log.csv"}, "summary", "log.csv, estimator ekf-load")
    html = page.read_text()
    assert "T_L: estimated by ekf-load" in html and "log.csv, estimator ekf-load" in html
    assert "Not in this record" in html  # no measured speed in this log
    assert "T_L: estimated by ekf-load: estimated T_L" not in html.split("Not in this")[1][:500]
