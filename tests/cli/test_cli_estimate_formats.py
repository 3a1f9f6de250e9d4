"""Round trips of the log formats a drive writes: `imekf simulate --log-format` writes the
run's log as a DSP (duty cycles, u_dc, ADC counts), per-unit, duty-cycle or two-phase log,
`imekf estimate` reads it back and gives the estimates of the run's own log.csv (the
voltage the closed loop's estimator was given) to 1e-9; where the reconstruction differs
from the plant's applied voltage, within the bound measured here. Bad logs and flags get
one `error:` line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from imekf.cli.main import main
from imekf.io.tables import read_table

MOTOR = "motulator-2.2kw"
FORMATS = ("dsp", "per-unit", "duty", "phase-currents")
SCENARIO = """[scenario]
name = "{name}"
description = "a start to 600 rpm: switched inverter, 2 us of dead time, {feed}"
motor = "motulator-2.2kw"
duration = 0.6
steady_window = 0.1
[scenario.speed_reference]
times = [0.0, 0.2, 0.5]
values = [0.0, 0.0, 600.0]
[scenario.load_torque]
times = [0.0]
values = [0.0]
[drive.inverter]
model = "switched"
dead_time = 2e-6
dead_time_compensation = true
[drive.sensing]
estimator_voltage = "{feed}"
[ekf]
speed_noise_follows_acceleration = false  # a log does not hold the acceleration commanded
"""


def _simulate(folder, scenario: str, formats) -> None:
    argv = ["simulate", scenario, "--estimator", "ekf", "--out", str(folder), "--no-progress",
            "--no-figures", "--no-html", "--duration", "0.6"]
    for name in formats:
        argv += ["--log-format", name]
    assert main(argv) == 0


def _estimate(log, out, *flags) -> None:
    assert main(["estimate", str(log), "--motor", MOTOR, "--out", str(out), "--no-progress",
                 "--no-html", "--digits", "17", *flags]) == 0


@pytest.fixture(scope="module")
def averaged(tmp_path_factory):
    """load-step's first 0.6 s, averaged inverter, the command fed to the estimator."""
    folder = tmp_path_factory.mktemp("averaged")
    _simulate(folder / "run", "load-step", FORMATS)
    _estimate(folder / "run" / "log.csv", folder / "plain.csv")
    return folder


@pytest.fixture(scope="module")
def switched(tmp_path_factory):
    """Switched inverter with dead time and its compensation: runs whose estimator was
    given the reconstruction, and the plant's true average."""
    folder = tmp_path_factory.mktemp("switched")
    for feed in ("reconstructed", "true-average"):
        scenario = folder / f"{feed}.toml"
        scenario.write_text(SCENARIO.format(name=feed, feed=feed))
        _simulate(folder / feed, str(scenario), ["dsp"])
        _estimate(folder / feed / "log.csv", folder / f"{feed}-plain.csv")
    return folder


def _format_flags(run, name):
    table = run / f"log-{name}.toml"
    return ["--log-format", str(table)] if table.exists() else []


def _speed_gap(a, b, since: float = 0.0) -> float:
    rows = a["t"] >= since
    return float(np.max(np.abs(a["speed_rpm_hat"][rows] - b["speed_rpm_hat"][rows])))


@pytest.mark.parametrize("name", FORMATS)
def test_each_format_round_trips_to_the_run_s_own_estimate(averaged, name, capsys):
    run = averaged / "run"
    _estimate(run / f"log-{name}.csv", averaged / f"{name}.csv", *_format_flags(run, name))
    err = capsys.readouterr().err
    if name in ("dsp", "duty"):
        assert "reconstructed from them with no dead time, threshold or on-state resistance "\
               "(none given)" in err
    plain, back = read_table(averaged / "plain.csv"), read_table(averaged / f"{name}.csv")
    peak = np.max(np.abs(plain["speed_rpm_hat"]))
    assert _speed_gap(back, plain) <= 1e-9 * peak
    np.testing.assert_allclose(back["psi_alpha_hat"], plain["psi_alpha_hat"], rtol=0,
                               atol=1e-9)
    # and the closed loop's own estimate, once its first row's difference has faded (a
    # record's row 0 is corrected with its current, the loop starts from the prior)
    traces = read_table(run / "traces.csv")
    assert _speed_gap(back, traces, since=0.5) < 0.05


def test_the_logged_channels_hold_the_run_s_quantities(averaged):
    """Checked against the run's traces by the equations written out here: the averaged
    inverter applies u_dc (2 d_a - d_b - d_c) / 3 in alpha; alpha = i_a; whole counts of
    the 12-bit ADC, mid-scale 2048 at zero."""
    run = averaged / "run"
    traces, dsp = read_table(run / "traces.csv"), read_table(run / "log-dsp.csv")
    u_alpha = dsp["VDC"] * (2 * dsp["DUTY_A"] - dsp["DUTY_B"] - dsp["DUTY_C"]) / 3
    np.testing.assert_allclose(u_alpha, traces["u_alpha"], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(dsp["IA_ADC"], np.round(dsp["IA_ADC"]))  # whole counts
    assert 0 <= dsp["IA_ADC"].min() and dsp["IA_ADC"].max() <= 4095
    table = (run / "log-dsp.toml").read_text()
    line = next(line for line in table.splitlines() if line.startswith("i_a ="))
    lsb = float(line.split("scale = ")[1].split(",")[0])
    np.testing.assert_allclose(lsb * (dsp["IA_ADC"] - 2048), traces["i_alpha_measured"],
                               rtol=0, atol=1e-12)
    pu = read_table(run / "log-per-unit.csv")
    base = dsp["VDC"][0] / math.sqrt(3)  # the voltage base: u_dc / sqrt(3)
    np.testing.assert_allclose(pu["u_alpha"] * base, read_table(run / "log.csv")["u_alpha"],
                               rtol=1e-12, atol=1e-12)


def test_the_reconstruction_with_the_dead_time_given_is_the_loop_s(switched, capsys):
    run = switched / "reconstructed"
    flags = _format_flags(run, "dsp")
    _estimate(run / "log-dsp.csv", switched / "dt.csv", *flags, "--dead-time", "2e-6")
    assert "with dead time 2 us, threshold 0 V, on-state resistance 0 ohm (current-sign " \
           "band 0.1 A)" in capsys.readouterr().err
    plain = read_table(switched / "reconstructed-plain.csv")
    back = read_table(switched / "dt.csv")
    assert _speed_gap(back, plain) <= 1e-9 * np.max(np.abs(plain["speed_rpm_hat"]))
    # a log gets no dead time unless given: the compensated duty cycles taken as applied
    _estimate(run / "log-dsp.csv", switched / "none.csv", *flags)
    assert _speed_gap(read_table(switched / "none.csv"), plain) > 100.0


def test_the_reconstruction_against_the_plant_s_applied_voltage(switched):
    """The dead time of the switched plant's edges against the drive's reconstruction
    (the current sign held over the period, a 0.1 A linear zone): measured 0.51 V RMS
    (8.8 V at most, near the zero crossings) of a 127 V peak, and speed estimates
    12.5 rpm apart at most after 0.1 s, 0.05 rpm on average over the last 0.1 s."""
    from imekf.inverter.reconstruction import VoltageErrors, applied_voltages
    from imekf.logs.log_format import read_log_format
    from imekf.logs.reading import read_log

    run = switched / "true-average"
    log = read_log(run / "log-dsp.csv", log_format=read_log_format(run / "log-dsp.toml"))
    rebuilt = applied_voltages(log.duty_cycles, log.dc_link_voltage, log.phase_current,
                               log.sample_period, VoltageErrors(dead_time=2e-6))
    plain = read_table(run / "log.csv")  # the plant's true average
    error = rebuilt - np.column_stack([plain["u_alpha"], plain["u_beta"]])
    assert np.sqrt(np.mean(error**2)) < 1.0
    _estimate(run / "log-dsp.csv", switched / "ta.csv", *_format_flags(run, "dsp"),
              "--dead-time", "2e-6")
    back = read_table(switched / "ta.csv")
    truth = read_table(switched / "true-average-plain.csv")
    assert _speed_gap(back, truth, since=0.1) < 20.0
    last = back["t"] >= 0.5
    assert abs(np.mean(back["speed_rpm_hat"][last] - truth["speed_rpm_hat"][last])) < 0.5


def _refused(argv, folder, words, capsys) -> None:
    before = sorted(p.name for p in folder.iterdir())
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and "Traceback" not in err
    for word in words:
        assert word in err, err
    assert sorted(p.name for p in folder.iterdir()) == before


def test_a_dead_time_for_a_log_of_voltages_is_refused(averaged, capsys):
    run = averaged / "run"
    _refused(["estimate", str(run / "log.csv"), "--motor", MOTOR, "--out",
              str(run / "x.csv"), "--dead-time", "2e-6"], run,
             ["log.csv", "dead_time given, but the log holds voltages"], capsys)


def test_a_wrong_map_and_counts_out_of_range_get_one_error_line(averaged, tmp_path, capsys):
    run = averaged / "run"
    table = tmp_path / "wrong.toml"
    table.write_text((run / "log-dsp.toml").read_text().replace("IA_ADC", "I_A"))
    _refused(["estimate", str(run / "log-dsp.csv"), "--log-format", str(table), "--motor",
              MOTOR, "--out", str(tmp_path / "e.csv")], tmp_path,
             ["log-dsp.csv", "column 'I_A'", "wrong.toml [log]", "not in the header"], capsys)
    text = (run / "log-dsp.csv").read_text().splitlines()
    cells = text[5].split(",")
    cells[5] = "4096"
    text[5] = ",".join(cells)
    (tmp_path / "bad.csv").write_text("\n".join(text) + "\n")
    _refused(["estimate", str(tmp_path / "bad.csv"), "--log-format", str(run / "log-dsp.toml"),
              "--motor", MOTOR, "--out", str(tmp_path / "e.csv")], tmp_path,
             ["bad.csv", "column 'IA_ADC', data row 5", "out of range 0 .. 4095"], capsys)


def test_simulate_refuses_an_unknown_format_before_running(tmp_path, capsys):
    _refused(["simulate", "load-step", "--out", str(tmp_path / "r"), "--log-format", "scope",
              "--no-progress"], tmp_path, ["--log-format scope", "dsp"], capsys)
