"""Software in the loop: the exported C closing the drive's loop, against the kernel.

One short run (``load-step`` cut to 0.7 s: magnetising to 0.4 s, then 0.3 s of the
start-up ramp, where the speed's process noise follows the commanded acceleration, with
a lag budget small enough that it binds), averaged inverter. With the scenario's sensing
(current noise, 12-bit ADC), where the loop amplifies any last-bit difference (the
kernel's own too: benchmarks/bench_sil.py, docs/export-c.md), the float64 C gives the
kernel's run bit for bit; with ideal sensing (no noise, no quantisation: a smooth loop)
the float32 C is compared, sample by sample.
"""

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from c_helpers import require

from imekf.cli.main import main
from imekf.export import sil, toolchain
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario

DURATION = 0.7
"""s: magnetising (0.4 s) and 0.3 s of the ramp."""
LAG_BUDGET_RPM = 0.1
"""The speed-noise rule's lag budget: the estimate lags the scenario's ramp (2400 rpm/s) by
0.4 rpm with the constant noise, within the default 3 rpm, so that the rule binds with
this budget only."""


@pytest.fixture(scope="module")
def drive():
    require(toolchain.HOST_CC)
    scenario = load_scenario("load-step").shortened(DURATION)
    assert scenario.drive.inverter.model == "averaged"
    assert scenario.drive.sensing.current_noise > 0.0 and scenario.drive.sensing.adc_bits
    ekf = scenario.drive.estimator.ekf.with_changes(ramp_lag_budget_rpm=LAG_BUDGET_RPM)
    return scenario.with_drive(estimator={"ekf": ekf})


@pytest.fixture(scope="module")
def ideal(drive):
    return drive.with_drive(sensing={"current_noise": 0.0, "adc_bits": None})


@pytest.fixture(scope="module")
def kernel_run(drive):
    return run_scenario(drive)


@pytest.fixture(scope="module")
def ideal_kernel_run(ideal):
    return run_scenario(ideal)


@pytest.fixture(scope="module")
def c_runs(drive, ideal):
    return {"ekf-c": run_scenario(drive, c_estimator=sil.c_builder("ekf-c")),
            "ekf-c32": run_scenario(ideal, c_estimator=sil.c_builder("ekf-c32"))}


def _flux_percent(a, b):
    return 100.0 * np.abs(a.estimated_flux_magnitude - b.estimated_flux_magnitude).max() \
        / a.estimated_flux_magnitude.max()


def test_the_run_ramps_with_the_speed_noise_rule_on(kernel_run):
    """What the comparisons below cover: the ramp has begun, and the rule has raised the
    speed's variance above its constant-noise value."""
    assert kernel_run.speed_reference_rpm[-1] > 400.0
    assert kernel_run.estimated_speed_rpm[-1] > 300.0
    magnetising, ramp = kernel_run.time < 0.4, kernel_run.time > 0.41
    assert kernel_run.covariance_diagonal[ramp, 4].min() > 10.0 * \
        kernel_run.covariance_diagonal[magnetising, 4][-1]


def test_float64_c_in_the_loop_is_the_kernel_in_the_loop_bit_for_bit(kernel_run, c_runs):
    c = c_runs["ekf-c"]
    assert len(c.time) == len(kernel_run.time) and not c.diverged
    np.testing.assert_array_equal(c.estimated_speed_rpm, kernel_run.estimated_speed_rpm)
    np.testing.assert_array_equal(c.estimated_flux_magnitude,
                                  kernel_run.estimated_flux_magnitude)
    np.testing.assert_array_equal(c.covariance_diagonal, kernel_run.covariance_diagonal)
    # the drive it closed: the plant's speed too
    np.testing.assert_array_equal(c.speed_rpm, kernel_run.speed_rpm)


def test_the_loop_amplifies_a_last_bit_difference(drive, kernel_run):
    """Why the test above asks for every bit: the kernel with its model's R_r one unit in
    the last place larger departs from itself by far more than 1e-9 rpm, with this
    sensing."""
    motor = drive.model
    nudged = replace(drive, model_motor=replace(
        motor, rotor_resistance=float(np.nextafter(motor.rotor_resistance, np.inf))))
    other = run_scenario(nudged)
    assert np.abs(other.estimated_speed_rpm - kernel_run.estimated_speed_rpm).max() > 1e-3


def test_float32_c_within_half_an_rpm_and_a_tenth_percent_of_flux(ideal_kernel_run, c_runs):
    c = c_runs["ekf-c32"]
    assert len(c.time) == len(ideal_kernel_run.time) and not c.diverged
    difference = np.abs(c.estimated_speed_rpm - ideal_kernel_run.estimated_speed_rpm).max()
    assert 1e-6 < difference < 0.5  # float32 indeed, and close
    assert _flux_percent(ideal_kernel_run, c) < 0.1


def test_the_comparison_sees_the_speed_noise_rule(drive, kernel_run, c_runs):
    """The C built with the rule off departs from the kernel during the ramp, by far more
    than the bound above; and the loop compiled for the C holds no address: a second
    library runs in the same compiled loop."""
    from imekf.simulation.drive_loop import run_drive

    def rule_off(motor, config):
        return sil.build_c_filter(motor, config.with_changes(
            speed_noise_follows_acceleration=False), "float64")

    before = [s for s in run_drive.signatures if "CInLoop" in str(s)]
    off = run_scenario(drive, c_estimator=rule_off)
    assert np.abs(off.estimated_speed_rpm - kernel_run.estimated_speed_rpm).max() > 1e-3
    assert [s for s in run_drive.signatures if "CInLoop" in str(s)] == before


def test_the_same_path_runs_without_the_jit(tmp_path):
    """Under NUMBA_DISABLE_JIT=1 the C is called through plain ctypes: 40 periods, equal to
    the plain-Python kernel."""
    require(toolchain.HOST_CC)
    code = (
        "import numpy as np\n"
        "from imekf.export import sil\n"
        "from imekf.scenarios.scenario import run_scenario\n"
        "from imekf.scenarios.scenario_file import load_scenario\n"
        "s = load_scenario('load-step').shortened(0.004).with_drive("
        "sensing={'current_noise': 0.0, 'adc_bits': None})\n"
        "a = run_scenario(s)\n"
        "b = run_scenario(s, c_estimator=sil.c_builder('ekf-c'))\n"
        "print(len(a.time), np.abs(a.estimated_current - b.estimated_current).max(),"
        " np.abs(a.covariance_diagonal - b.covariance_diagonal).max())\n")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1",
           "PYTHONPATH": str(Path(__file__).resolve().parents[2] / "src")}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows, current, covariance = done.stdout.split()
    assert int(rows) == 40 and float(current) < 1e-12 and float(covariance) < 1e-15


def test_simulate_and_compare_run_the_c(tmp_path, capsys, c_runs):
    assert main(["simulate", "load-step", "--estimator", "ekf-c32", "--duration", "0.05",
                 "--out", str(tmp_path / "run"), "--no-progress", "--no-figures",
                 "--no-html"]) == 0
    out = capsys.readouterr().out
    assert "the paper's EKF as its exported C (float32" in out
    assert "estimator sensorless (ekf-c32)" in out
    estimator = json.loads((tmp_path / "run" / "metrics.json").read_text())["estimator"]
    assert estimator["name"] == "ekf-c32" and estimator["mode"] == "sensorless (ekf-c32)"
    assert estimator["description"].endswith("run as its exported C (float32)")
    assert main(["compare", "--scenarios", "load-step", "--estimators", "ekf", "ekf-c",
                 "--duration", "0.05", "--out", str(tmp_path / "cmp"), "--no-progress",
                 "--no-figures", "--no-html"]) == 0
    table = (tmp_path / "cmp" / "comparison.md").read_text()
    assert "| load-step | ekf-c |" in table and "| load-step | ekf |" in table


@pytest.mark.parametrize("command", [
    ["simulate", "load-step", "--estimator", "ekf-c"],
    ["compare", "--scenarios", "load-step", "--estimators", "ekf", "ekf-c32"]])
def test_no_compiler_is_an_error_before_any_work(tmp_path, capsys, monkeypatch, command):
    monkeypatch.setattr(sil.shutil, "which", lambda name: None)
    out = tmp_path / "out"
    assert main([*command, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: no C compiler found")
    assert not out.exists()
