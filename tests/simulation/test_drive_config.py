"""Tests of DriveConfig and of its sensing and estimator groups (simulation/drive_config.py):
validation naming the field, checks across groups, motor-dependent defaults."""

import math
import re

import pytest

from imekf.control.config import ControllerConfig, LimitsConfig
from imekf.errors import ParameterError
from imekf.estimators.ekf import EkfConfig
from imekf.inverter.config import InverterConfig
from imekf.motor.motor_file import load_motor
from imekf.simulation.drive import DriveConfig, no_load_rotor_flux
from imekf.simulation.drive_config import (
    DEFAULT_EKF,
    STANDSTILL_COVARIANCE,
    EstimatorConfig,
    SensingConfig,
)


def loaded_motor_for_periods():
    return load_motor("motulator-2.2kw")


@pytest.mark.parametrize(
    "group, changes, field",
    [
        ("sensing", {"estimator_voltage": "measured"}, "drive.sensing.estimator_voltage"),
        ("sensing", {"current_noise": -0.1}, "drive.sensing.current_noise"),
        ("sensing", {"current_noise": True}, "drive.sensing.current_noise must be a number"),
        ("sensing", {"adc_bits": 1}, "drive.sensing.adc_bits"),
        ("sensing", {"adc_bits": 12.5}, "drive.sensing.adc_bits"),
        ("sensing", {"adc_bits": 33}, "drive.sensing.adc_bits"),
        ("sensing", {"adc_full_scale": 0.0}, "drive.sensing.adc_full_scale"),
        ("sensing", {"adc_offset": (0.1,)}, "drive.sensing.adc_offset"),
        ("sensing", {"adc_offset": (0.1, math.nan)}, "drive.sensing.adc_offset"),
        ("sensing", {"offset_calibration_samples": -1},
         "drive.sensing.offset_calibration_samples"),
        ("sensing", {"sensorless": "yes"}, "drive.sensing.sensorless"),
        ("estimator", {"name": "kalman"}, "drive.estimator must be one of"),
        ("estimator", {"ekf": {"process_noise_speed_density": 1.0}}, "drive.ekf"),
        ("estimator", {"ekf": EkfConfig(zoh_reuse_tolerance=1.0)},
         "ekf.zoh_reuse_tolerance"),
        ("estimator", {"settings": {}}, "drive.estimator.settings"),
    ],
)
def test_invalid_sensing_and_estimator_settings_name_the_field(group, changes, field):
    cls = {"sensing": SensingConfig, "estimator": EstimatorConfig}[group]
    with pytest.raises(ParameterError, match=re.escape(field)):
        cls(**changes)
    with pytest.raises(ParameterError, match=re.escape(field)):
        DriveConfig().with_changes(**{group: changes})


def test_sensing_and_estimator_defaults():
    assert SensingConfig().adc_offset == (0.0, 0.0)
    assert SensingConfig(adc_offset=[1, 2]).adc_offset == (1.0, 2.0)  # a tuple of floats
    assert (SensingConfig().current_noise, SensingConfig().adc_bits) == (0.02, 12)
    assert EstimatorConfig().name == "ekf" and EstimatorConfig().ekf == DEFAULT_EKF
    assert DEFAULT_EKF.initial_covariance == STANDSTILL_COVARIANCE


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"sample_period": 0.0}, "drive.sample_period"),
        ({"sample_period": "fast"}, "drive.sample_period"),
        ({"sample_period": True}, "drive.sample_period must be a number"),
        ({"seed": -1}, "drive.seed"),
        ({"inverter": {"dead_time": 200e-6}}, "drive.inverter.dead_time (0.0002 s) must be "
                                              "shorter than sample_period (0.0001 s)"),
        ({"inverter": {"carrier_frequency": 5e3}}, "drive.inverter.carrier_frequency = 5000.0 "
                                                   "Hz contradicts sample_period = 0.0001 s"),
        ({"controller": {"flux_injection_frequency": 6e3}},
         "drive.controller.flux_injection_frequency (6000.0 Hz) must be below half the sample "
         "rate (5000 Hz)"),
        ({"controller": {"flux_injection_amplitude": 3.0}, "limits": {"current_limit": 5.0}},
         "drive.controller.flux_injection_amplitude (3.0 A) must not exceed half the current "
         "limit (2.5 A, drive.limits.current_limit)"),
        ({"estimator": {"ekf": EkfConfig(sample_period=2e-4)}}, "contradicts"),
        ({"inverter": SensingConfig()}, "drive.inverter must be of type InverterConfig"),
    ],
)
def test_checks_across_groups_are_the_drives(changes, field):
    with pytest.raises(ParameterError, match=re.escape(field)):
        DriveConfig().with_changes(**changes)


@pytest.mark.parametrize(
    "name, group",
    [("dead_time", "inverter"), ("current_noise", "sensing"), ("speed_bandwidth", "controller"),
     ("torque_limit", "limits"), ("ekf", "estimator")],
)
def test_a_setting_given_without_its_group_is_refused_with_it(name, group):
    with pytest.raises(ParameterError) as caught:
        DriveConfig().with_changes(**{name: 1.0})
    assert str(caught.value) == (f"drive setting {name} belongs in drive.{group}: "
                                 f"with_changes({group}={{{name!r}: ...}})")
    with pytest.raises(TypeError):
        DriveConfig(**{name: 1.0})


def test_with_changes_takes_a_groups_changes_or_a_new_group():
    config = DriveConfig().with_changes(inverter={"dead_time": 1e-6, "model": "switched"},
                                        limits=LimitsConfig(torque_limit=5.0))
    assert (config.inverter.dead_time, config.inverter.model) == (1e-6, "switched")
    assert config.limits == LimitsConfig(torque_limit=5.0)
    assert config.sensing == SensingConfig()  # the others kept
    with pytest.raises(ParameterError, match="unknown drive.inverter setting"):
        DriveConfig().with_changes(inverter={"dead_tme": 1e-6})


def test_with_settings_names_settings_by_their_place():
    config = DriveConfig().with_settings({"sample_period": 2e-4, "seed": 7,
                                          "estimator": "mras", "inverter.dead_time": 1e-6,
                                          "sensing.current_noise": 0.0})
    assert (config.sample_period, config.seed, config.estimator.name) == (2e-4, 7, "mras")
    assert (config.inverter.dead_time, config.sensing.current_noise) == (1e-6, 0.0)
    with pytest.raises(ParameterError, match=re.escape(
            "unknown drive setting dead_time (it belongs in drive.inverter: "
            "drive.inverter.dead_time)")):
        DriveConfig().with_settings({"dead_time": 1e-6})


def test_unknown_setting_is_named():
    with pytest.raises(ParameterError, match="bandwith"):
        DriveConfig().with_changes(bandwith=3.0)


def test_ekf_runs_at_the_drive_sample_period(loaded_motor):
    config = DriveConfig(sample_period=50e-6, estimator=EstimatorConfig(
        ekf=EkfConfig(process_noise_speed_density=2.0)))
    assert config.estimator.ekf.sample_period is None  # follows the drive's
    resolved = config.resolve(loaded_motor)
    assert resolved.estimator.ekf.sample_period == 50e-6  # and the resolved config says so
    assert resolved.estimator.ekf.process_noise_speed_density == 2.0


def test_defaults_from_the_nameplate(paper_motor, loaded_motor):
    paper = DriveConfig().resolve(paper_motor)
    loaded = DriveConfig().resolve(loaded_motor)
    assert paper.inverter.dc_link_voltage == 537.0  # sqrt(2) x 380 V
    assert loaded.inverter.dc_link_voltage == 566.0  # sqrt(2) x 400 V
    assert paper.limits.torque_limit == pytest.approx(2 * paper_motor.rated_torque)
    assert loaded.limits.current_limit == pytest.approx(1.5 * math.sqrt(2) * 5.0)
    assert loaded.limits.overcurrent_trip == pytest.approx(2.2 * math.sqrt(2) * 5.0)
    assert loaded.sensing.adc_full_scale == pytest.approx(2.5 * math.sqrt(2) * 5.0)
    # no-load rotor flux at rated voltage: 0.86 Wb on the paper's motor (docs/motors.md)
    assert no_load_rotor_flux(paper_motor) == pytest.approx(0.86, abs=0.005)
    assert paper.controller.flux_reference == pytest.approx(
        0.95 * no_load_rotor_flux(paper_motor))
    # explicit values are kept
    mine = DriveConfig(inverter=InverterConfig(dc_link_voltage=540.0),
                       controller=ControllerConfig(flux_reference=0.8)).resolve(paper_motor)
    assert (mine.inverter.dc_link_voltage, mine.controller.flux_reference) == (540.0, 0.8)
    assert paper.voltage_limit == pytest.approx(537.0 / math.sqrt(3))


def test_voltage_limit_needs_a_resolved_config():
    with pytest.raises(ParameterError, match="drive.inverter.dc_link_voltage"):
        _ = DriveConfig().voltage_limit


def test_one_sample_period_for_the_drive_and_its_ekf():
    config = DriveConfig(sample_period=2e-4)
    assert config.estimator.ekf.sample_period is None  # unset: it follows the drive's
    assert config.with_changes(sample_period=1e-4).sample_period == 1e-4
    at_2e4 = EstimatorConfig(ekf=EkfConfig(sample_period=2e-4))
    assert DriveConfig(sample_period=2e-4, estimator=at_2e4).estimator.ekf \
        .sample_period == 2e-4
    with pytest.raises(ParameterError, match="contradicts"):
        DriveConfig(sample_period=2e-4,
                    estimator=EstimatorConfig(ekf=EkfConfig(sample_period=1e-4)))
    # a resolved config's EKF period follows a new drive period
    resolved = DriveConfig().resolve(loaded_motor_for_periods())
    assert resolved.with_changes(sample_period=2e-4).estimator.ekf.sample_period is None
