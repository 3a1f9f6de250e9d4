"""Tests of DriveConfig: validation naming the field, motor-dependent defaults."""

import math

import pytest

from imekf.errors import ParameterError
from imekf.estimators.ekf import EkfConfig
from imekf.simulation.drive import DriveConfig, no_load_rotor_flux


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"sample_period": 0.0}, "drive.sample_period"),
        ({"sample_period": "fast"}, "drive.sample_period"),
        ({"dc_link_voltage": -540.0}, "drive.dc_link_voltage"),
        ({"inverter": "ideal"}, "drive.inverter"),
        ({"estimator_voltage": "measured"}, "drive.estimator_voltage"),
        ({"dead_time": -1e-6}, "drive.dead_time"),
        ({"dead_time": 200e-6}, "drive.dead_time"),
        ({"current_noise": -0.1}, "drive.current_noise"),
        ({"adc_bits": 1}, "drive.adc_bits"),
        ({"adc_bits": 12.5}, "drive.adc_bits"),
        ({"adc_full_scale": 0.0}, "drive.adc_full_scale"),
        ({"adc_offset": (0.1,)}, "drive.adc_offset"),
        ({"adc_offset": (0.1, math.nan)}, "drive.adc_offset"),
        ({"sensorless": "yes"}, "drive.sensorless"),
        ({"current_bandwidth": -1.0}, "drive.current_bandwidth"),
        ({"speed_bandwidth": math.inf}, "drive.speed_bandwidth"),
        ({"torque_limit": 0.0}, "drive.torque_limit"),
        ({"current_limit": -2.0}, "drive.current_limit"),
        ({"flux_reference": 0.0}, "drive.flux_reference"),
        ({"flux_margin": 0.0}, "drive.flux_margin"),
        ({"flux_ramp_time": -0.1}, "drive.flux_ramp_time"),
        ({"magnetizing_time": math.nan}, "drive.magnetizing_time"),
        ({"ekf": {"process_noise_speed_density": 1.0}}, "drive.ekf"),
        ({"seed": -1}, "drive.seed"),
    ],
)
def test_invalid_settings_name_the_field(changes, field):
    with pytest.raises(ParameterError, match=field):
        DriveConfig(**changes)
    with pytest.raises(ParameterError, match=field):
        DriveConfig().with_changes(**changes)


def test_unknown_setting_is_named():
    with pytest.raises(ParameterError, match="bandwith"):
        DriveConfig().with_changes(bandwith=3.0)


def test_ekf_runs_at_the_drive_sample_period(loaded_motor):
    config = DriveConfig(sample_period=50e-6, ekf=EkfConfig(process_noise_speed_density=2.0))
    assert config.ekf.sample_period is None  # follows the drive's
    resolved = config.resolve(loaded_motor)
    assert resolved.ekf.sample_period == 50e-6  # and the resolved config says so
    assert resolved.ekf.process_noise_speed_density == 2.0


def test_defaults_from_the_nameplate(paper_motor, loaded_motor):
    paper = DriveConfig().resolve(paper_motor)
    loaded = DriveConfig().resolve(loaded_motor)
    assert paper.dc_link_voltage == 537.0  # sqrt(2) x 380 V
    assert loaded.dc_link_voltage == 566.0  # sqrt(2) x 400 V
    assert paper.torque_limit == pytest.approx(2 * paper_motor.rated_torque)
    assert loaded.current_limit == pytest.approx(1.5 * math.sqrt(2) * 5.0)
    assert loaded.adc_full_scale == pytest.approx(2.5 * math.sqrt(2) * 5.0)
    # no-load rotor flux at rated voltage: 0.86 Wb on the paper's motor (docs/motors.md)
    assert no_load_rotor_flux(paper_motor) == pytest.approx(0.86, abs=0.005)
    assert paper.flux_reference == pytest.approx(0.95 * no_load_rotor_flux(paper_motor))
    # explicit values are kept
    mine = DriveConfig(dc_link_voltage=540.0, flux_reference=0.8).resolve(paper_motor)
    assert (mine.dc_link_voltage, mine.flux_reference) == (540.0, 0.8)
    assert paper.voltage_limit == pytest.approx(537.0 / math.sqrt(3))


def test_voltage_limit_needs_a_resolved_config():
    with pytest.raises(ParameterError, match="dc_link_voltage"):
        _ = DriveConfig().voltage_limit


def test_one_sample_period_for_the_drive_and_its_ekf():
    config = DriveConfig(sample_period=2e-4)
    assert config.ekf.sample_period is None  # unset: it follows the drive's
    assert config.with_changes(sample_period=1e-4).sample_period == 1e-4
    assert DriveConfig(sample_period=2e-4, ekf=EkfConfig(sample_period=2e-4)).ekf \
        .sample_period == 2e-4
    with pytest.raises(ParameterError, match="contradicts"):
        DriveConfig(sample_period=2e-4, ekf=EkfConfig(sample_period=1e-4))


@pytest.mark.parametrize("name", ["sample_period", "dead_time", "current_noise"])
def test_a_boolean_is_not_a_number(name):
    with pytest.raises(ParameterError, match=f"drive.{name} must be a number"):
        DriveConfig(**{name: True})
