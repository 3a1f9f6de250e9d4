"""Closed-loop drive tests: tracking, sensorless vs sensored, load, the paper's
experiment, the switched inverter, divergence, chunking, flying start.

Design numbers asserted here (defaults of imekf.simulation.drive):
speed loop alpha_s = 2 pi 5 Hz, so a reference step is followed as
alpha_s^2 / (s + alpha_s)^2 (within 2 % after 5.83 / alpha_s = 0.186 s) and a
load step T_L dips the speed by T_L / (e J alpha_s) (109 rpm for 14.6 N m on
the motulator machine); current loop alpha_c = 2 pi 200 Hz; flux ramp 0.3 s
with the forcing term, speed held at zero until 0.4 s.
"""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from imekf.control.config import ControllerConfig, LimitsConfig
from imekf.errors import DivergenceError
from imekf.estimators.ekf import EkfConfig
from imekf.inverter.config import InverterConfig
from imekf.simulation import drive as drive_module
from imekf.simulation.drive import DriveConfig, simulate_drive
from imekf.simulation.drive_config import DEFAULT_EKF, EstimatorConfig, SensingConfig
from imekf.simulation.profiles import Profile

T = 100e-6
ALPHA_S = 2 * math.pi * 5.0
STEP = Profile.steps(0.0, [(0.5, 1000.0)])  # rpm
RAMP_LOAD = dict(speed_reference=Profile.ramp(0.4, 0.9, 0.0, 1000.0),
                 load_torque=Profile.steps(0.0, [(1.0, 7.0)]))


def window(result, start, stop=math.inf):
    return (result.time >= start) & (result.time < stop)


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


@pytest.fixture(scope="module")
def sensored_step(loaded_motor):
    return simulate_drive(loaded_motor, DriveConfig(sensing=SensingConfig(sensorless=False)), STEP,
                          0.0, 1.0)


@pytest.fixture(scope="module")
def ramp_load_runs(loaded_motor):
    """Ramp to 1000 rpm, 7 N m at 1 s: sensored, sensorless, switched inverters."""
    runs = {}
    for name, config in {
        "sensored": DriveConfig(sensing=SensingConfig(sensorless=False)),
        "sensorless": DriveConfig(),
        "switched-sensored": DriveConfig(inverter=InverterConfig(model="switched"),
                                         sensing=SensingConfig(sensorless=False)),
        "switched": DriveConfig(inverter=InverterConfig(model="switched"),
                                sensing=SensingConfig(estimator_voltage="true-average")),
        "switched-commanded": DriveConfig(inverter=InverterConfig(model="switched")),
    }.items():
        runs[name] = simulate_drive(loaded_motor, config, duration=1.4, **RAMP_LOAD)
    return runs


def test_sensored_speed_step_follows_the_design(sensored_step):
    r = sensored_step
    after = window(r, 0.5)
    s = r.time[after] - 0.5
    design = 1000.0 * (1 - (1 + ALPHA_S * s) * np.exp(-ALPHA_S * s))
    assert np.max(np.abs(r.speed_rpm[after] - design)) < 10.0  # 1 % of the step
    settled = window(r, 0.5 + 5.83 / ALPHA_S + 0.01)
    assert np.max(np.abs(r.speed_rpm[settled] - 1000.0)) < 20.0  # the 2 % band
    assert np.max(r.speed_rpm) < 1000.0 * 1.005  # no overshoot
    assert np.max(np.abs(r.speed_rpm[window(r, 0.9)] - 1000.0)) < 2.0
    # held at zero while magnetising
    assert np.max(np.abs(r.speed_rpm[window(r, 0.0, 0.5)])) < 2.0


def test_sensored_flux_follows_its_ramp(sensored_step):
    r = sensored_step
    psi_ref = r.config.controller.flux_reference
    ramp = window(r, 0.02, 0.3)
    assert np.max(np.abs(r.flux_magnitude[ramp] - r.flux_reference[ramp])) < 0.01 * psi_ref
    held = window(r, 0.35)
    assert np.max(np.abs(r.flux_magnitude[held] - psi_ref)) < 0.003 * psi_ref
    # the current loop: the i_d step at the end of the ramp settles within 3 ms
    k = int(round(0.3 / T))
    i_d, i_d_ref = r.current_dq[:, 0], r.current_reference_dq[:, 0]
    jump = i_d_ref[k - 1] - i_d_ref[k + 1]
    assert jump > 1.0
    assert np.all(np.abs(i_d[k + 30:k + 200] - i_d_ref[k + 30:k + 200]) < 0.05 * jump)


def test_result_is_consistent(sensored_step):
    r = sensored_step
    n = len(r.time)
    assert n == 10000 and not r.diverged and r.diverged_at is None
    for name in ("stator_current", "rotor_flux", "estimated_flux", "voltage_reference",
                 "applied_voltage", "sampled_current", "current_dq", "current_reference_dq"):
        assert getattr(r, name).shape == (n, 2), name
    assert r.covariance_diagonal.shape == (n, 5)
    # averaged inverter: the voltage applied over period k is the reference of k - 1
    assert np.allclose(r.applied_voltage[1:], r.voltage_reference[:-1], atol=1e-9)
    assert np.all(np.hypot(*r.voltage_reference.T) <= r.config.voltage_limit * (1 + 1e-12))
    # 12-bit ADC: the sampled current is within noise of the truth
    assert rms(r.sampled_current - r.stator_current) < 0.05
    assert np.allclose(r.speed_rpm, r.electrical_speed * 60 / (2 * math.pi * 2))
    assert np.all(np.abs(r.flux_angle_error) <= math.pi)


def test_sensorless_matches_sensored(ramp_load_runs):
    """Steady state at 1000 rpm, 7 N m: true speed RMS error under 3 rpm (sensored
    0.5), flux angle error RMS under 0.5 degree, estimated speed RMS error under 3 rpm."""
    sensored, sensorless = ramp_load_runs["sensored"], ramp_load_runs["sensorless"]
    for r in (sensored, sensorless):
        steady = window(r, 1.25)
        assert rms(r.speed_rpm[steady] - 1000.0) < 3.0
    assert rms(sensored.speed_rpm[window(sensored, 1.25)] - 1000.0) < 0.5
    steady = window(sensorless, 1.25)
    assert rms(np.degrees(sensorless.flux_angle_error[steady])) < 0.5
    assert rms(sensorless.speed_error_rpm[steady]) < 3.0
    # during the ramp the true speed of both stays within 25 rpm of each other
    ramp = window(sensorless, 0.4, 1.2)
    assert np.max(np.abs(sensorless.speed_rpm[ramp] - sensored.speed_rpm[ramp])) < 25.0
    flux = sensorless.flux_magnitude[steady].mean()
    assert flux == pytest.approx(sensored.flux_magnitude[steady].mean(), rel=0.01)


def test_rated_load_step_is_held_sensorless(loaded_motor):
    """14.6 N m at 1400 rpm: the dip is near the designed 109 rpm, the speed is
    back within 1 % 0.3 s later and stays there."""
    r = simulate_drive(loaded_motor, DriveConfig(), Profile.ramp(0.4, 0.9, 0.0, 1400.0),
                       Profile.steps(0.0, [(1.2, 14.6)]), 1.9)
    dip = 1400.0 - r.speed_rpm[window(r, 1.2)].min()
    assert 60.0 < dip < 1.5 * 109.0
    assert np.all(np.abs(r.speed_rpm[window(r, 1.5)] - 1400.0) < 14.0)
    assert abs(r.speed_rpm[window(r, 1.7)].mean() - 1400.0) < 1.0
    assert r.torque[window(r, 1.7)].mean() == pytest.approx(14.6, rel=0.01)


def test_paper_experiment(paper_motor):
    """The paper's start-up: sensorless, averaged inverter, 12-bit ADC, 0.02 A
    noise, no load, a 1 s ramp to 1500 rpm after magnetising.

    Limits from the brief (what `imekf reproduce` measures is in docs/drive.md):
    flux ripple under 1 %, steady-state speed error RMS
    under 3 rpm, start-up maximum speed error under 30 rpm (speed errors are
    estimate minus truth). Q of the speed is (0.71 rad/s)^2 per step: with
    the EkfConfig default (0.5 rad/s)^2 the filter lags the 1500 rpm/s ramp by
    about 17 rpm and the start-up maximum is about 27 rpm. The paper's filter keeps
    this constant Q, as the shipped `paper-startup` does (the speed noise that follows
    the acceleration off; with it the ramp's widened filter leaves a flux transient
    that decays with tau_r = 1.43 s and puts 1.14 % of ripple into this window).
    """
    config = DriveConfig(sensing=SensingConfig(current_noise=0.02, adc_bits=12),
                         estimator=EstimatorConfig(ekf=DEFAULT_EKF.with_changes(process_noise_speed_density=5000.0,
                                                      speed_noise_follows_acceleration=False)))
    r = simulate_drive(paper_motor, config, Profile.ramp(0.4, 1.4, 0.0, 1500.0), 0.0, 2.2)
    steady = window(r, 1.7)
    flux = r.flux_magnitude[steady]
    ripple = (flux.max() - flux.min()) / flux.mean()
    assert ripple < 0.01
    assert rms(r.speed_error_rpm[steady]) < 3.0
    assert np.max(np.abs(r.speed_error_rpm[window(r, 0.0, 1.7)])) < 30.0
    flux_error = np.abs(r.estimated_flux_magnitude[steady] - flux) / flux
    assert flux_error.mean() < 0.005
    assert rms(r.speed_rpm[steady] - 1500.0) < 3.0
    # the voltage limit (537 V link: 310 V) holds the steady state
    u = np.hypot(*r.voltage_reference[steady].T)
    assert u.mean() < r.config.voltage_limit * 0.98


def test_switched_inverter_stays_close_to_averaged(ramp_load_runs):
    averaged = ramp_load_runs["sensored"]
    steady = window(averaged, 1.25)
    for name in ("switched-sensored", "switched"):
        r = ramp_load_runs[name]
        assert r.speed_rpm[steady].mean() == pytest.approx(1000.0, abs=2.0), name
        assert r.flux_magnitude[steady].mean() == pytest.approx(
            averaged.flux_magnitude[steady].mean(), rel=0.005), name
        # dead time: the average voltage differs from the reference by about
        # 2 us / 100 us x 566 V = 11 V per phase
        error = np.hypot(*(r.applied_voltage[1:] - r.voltage_reference[:-1]).T)[steady[1:]]
        assert 5.0 < error.mean() < 20.0, name
    # fed the commanded voltage, the EKF sees the dead-time error: a bias, not a failure
    r = ramp_load_runs["switched-commanded"]
    assert r.speed_rpm[steady].mean() == pytest.approx(1000.0, rel=0.03)
    assert r.flux_magnitude[steady].mean() == pytest.approx(
        averaged.flux_magnitude[steady].mean(), rel=0.06)


ABSURD_EKF = EkfConfig(process_noise_speed_density=1e24)


UNPROTECTED = DriveConfig(limits=LimitsConfig(overcurrent_trip=0.0, overspeed_trip=0.0))
"""The drive with its trips off (they would end these runs before the estimator fails)."""


def test_divergence_raises_with_index_and_time(loaded_motor):
    with pytest.raises(DivergenceError, match="rows counted from 1") as info:
        simulate_drive(loaded_motor, UNPROTECTED.with_changes(estimator={"ekf": ABSURD_EKF}),
                       500.0, 0.0, 0.5)
    assert info.value.sample_index > 0
    assert info.value.time == pytest.approx(info.value.sample_index * T)


def test_divergence_as_a_result(loaded_motor):
    r = simulate_drive(loaded_motor, UNPROTECTED.with_changes(estimator={"ekf": ABSURD_EKF}),
                       500.0, 0.0,
                       0.5, raise_on_divergence=False)
    assert r.diverged and r.diverged_at > 0
    assert len(r.time) == r.diverged_at
    assert f"row {r.diverged_at + 1} (rows counted from 1" in r.divergence_message
    assert np.all(np.isfinite(r.estimated_flux))


def test_chunks_resume_exactly_and_report_progress(loaded_motor, monkeypatch):
    config = DriveConfig(seed=7)
    whole = simulate_drive(loaded_motor, config, STEP, 0.0, 0.6)
    fractions = []
    monkeypatch.setattr(drive_module, "CHUNK_TIME", 0.0137)
    chunked = simulate_drive(loaded_motor, config, STEP, 0.0, 0.6, progress=fractions.append)
    assert np.array_equal(whole.stator_current, chunked.stator_current)
    assert np.array_equal(whole.estimated_flux, chunked.estimated_flux)
    assert np.array_equal(whole.voltage_reference, chunked.voltage_reference)
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and len(fractions) == 44


def test_flying_start_and_model_mismatch(loaded_motor, sensored_step):
    """Start on a motor already turning at 1000 rpm, magnetised; the controller
    and EKF believe a rotor resistance 20 % high."""
    state = np.concatenate([sensored_step.stator_current[-1], sensored_step.rotor_flux[-1],
                            [sensored_step.electrical_speed[-1]]])
    model = loaded_motor.with_changes(rotor_resistance=1.2 * loaded_motor.rotor_resistance)
    r = simulate_drive(loaded_motor, DriveConfig(controller=ControllerConfig(flux_ramp_time=0.0,
                                                                             magnetizing_time=0.0)),
                       1000.0, 3.0, 0.4, model_motor=model, plant_initial_state=state,
                       estimator_initial_state=state)
    assert np.all(np.abs(r.speed_rpm - 1000.0) < 30.0)
    assert abs(r.speed_rpm[window(r, 0.3)].mean() - 1000.0) < 5.0


def test_runs_uncompiled():
    """The same loop with NUMBA_DISABLE_JIT=1 (pure Python) gives the same result
    (without sensor noise and ADC: the quantiser would turn rounding differences
    of 1e-13 A into whole codes, and the loop amplifies them)."""
    code = (
        "import numpy as np\n"
        "from imekf.motor.motor_file import load_motor\n"
        "from imekf.simulation import DriveConfig, simulate_drive\n"
        "m = load_motor('motulator-2.2kw')\n"
        "for inverter in ('averaged', 'switched'):\n"
        "    config = DriveConfig().with_settings({\n"
        "        'inverter.model': inverter, 'controller.flux_ramp_time': 0.01,\n"
        "        'controller.magnetizing_time': 0.01, 'sensing.current_noise': 0.0,\n"
        "        'sensing.adc_bits': None})\n"
        "    r = simulate_drive(m, config, 300.0, 0.0, 0.02)\n"
        "    print(repr(float(r.speed_rpm[-1])), repr(float(r.flux_magnitude[-1])))\n"
    )
    outputs = []
    for disable in ("1", "0"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        outputs.append(np.array(done.stdout.split(), dtype=float))
    assert np.allclose(outputs[0], outputs[1], rtol=1e-6, atol=1e-9)


# --------------------------------------------------------------------------- runaway verdict


def test_runaway_of_a_badly_wrong_estimator_model_is_flagged(loaded_motor):
    """Model Rs x5, Rr x0.2 of the real motor, half rated load: without its trips the
    motor runs away (thousands of rpm, backwards) while the estimates look steady, and
    the result says so; with them (the default) the drive trips on overspeed first."""
    m = loaded_motor
    model = m.with_changes(stator_resistance=5 * m.stator_resistance,
                           rotor_resistance=0.2 * m.rotor_resistance)
    reference = Profile.ramp(0.4, 1.0, 0.0, 1400.0)
    protected = simulate_drive(m, DriveConfig(), reference, 0.5 * m.rated_torque, 1.5,
                               model_motor=model, raise_on_divergence=False)
    assert protected.tripped and protected.verdict == "tripped" and protected.failed_reference
    assert "overspeed" in protected.fault and "rows counted from 1" in protected.fault
    assert np.abs(protected.speed_rpm).max() < 300.0
    bad = simulate_drive(m, UNPROTECTED, reference, 0.5 * m.rated_torque, 1.5,
                         model_motor=model, raise_on_divergence=False)
    assert not bad.diverged
    assert np.abs(bad.speed_rpm).max() > 2 * 1400.0
    assert bad.runaway and bad.failed_reference and bad.verdict == "runaway"
    assert bad.runaway_limit_rpm == pytest.approx(drive_module.RUNAWAY_SPEED_FACTOR * 1400.0)
    good = simulate_drive(m, DriveConfig(), reference, 0.5 * m.rated_torque, 1.5,
                          raise_on_divergence=False)
    assert good.verdict == "ok" and not good.runaway and not good.failed_reference
    assert good.final_speed_error_rpm < 50.0
    assert good.tracking_limit_rpm == pytest.approx(drive_module.TRACKING_LIMIT_FRACTION
                                                    * 1400.0)


