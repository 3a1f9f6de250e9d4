"""The recommended sensorless configuration: what it sets on an ideal and on a real
inverter, what it keeps, where a scenario file asks for it, and `imekf simulate`'s
default."""

import json

import pytest

from imekf.cli.main import main
from imekf.errors import ImekfError
from imekf.motor.motor_file import load_motor
from imekf.scenarios.scenario_file import load_scenario, scenario_from_mapping
from imekf.simulation.drive import DriveConfig
from imekf.simulation.recommended import (
    INJECTION_FRACTION,
    OFFSET_CALIBRATION_SAMPLES,
    RECOMMENDED_ESTIMATOR,
    recommended_drive,
)

MOTOR = load_motor("motulator-2.2kw")
SATURATED = load_motor("motulator-2.2kw-saturated")


def test_on_an_ideal_inverter_the_estimator_the_injection_and_the_calibration():
    sensored = DriveConfig().with_changes(sensing={"sensorless": False})
    drive = recommended_drive(sensored, MOTOR)
    assert drive.estimator.name == RECOMMENDED_ESTIMATOR and drive.sensing.sensorless
    flux = DriveConfig().resolve(MOTOR).controller.flux_reference
    assert drive.controller.flux_injection_amplitude == pytest.approx(
        INJECTION_FRACTION * flux / MOTOR.magnetizing_inductance)
    assert drive.sensing.offset_calibration_samples == OFFSET_CALIBRATION_SAMPLES
    assert drive.controller.magnetizing_boost and not sensored.controller.magnetizing_boost
    assert not drive.inverter.dead_time_compensation  # nothing to compensate
    assert drive.sensing.estimator_voltage == "commanded"


def test_on_a_real_inverter_the_drive_s_own_model_compensates():
    given = DriveConfig().with_changes(inverter={"model": "switched", "dead_time": 2e-6,
                                                 "compensation_dead_time": 1.5e-6})
    drive = recommended_drive(given, MOTOR)
    assert drive.inverter.dead_time_compensation
    assert drive.inverter.compensation_dead_time == 1.5e-6  # the user's, not the plant's
    assert drive.sensing.estimator_voltage == "reconstructed"


def test_what_the_drive_already_sets_is_kept():
    given = DriveConfig().with_changes(controller={"flux_injection_amplitude": 0.3},
                                       sensing={"offset_calibration_samples": 50})
    drive = recommended_drive(given, MOTOR)
    assert drive.controller.flux_injection_amplitude == 0.3
    assert drive.sensing.offset_calibration_samples == 50


def test_the_injection_follows_the_saturation_curve():
    """12.5 % of psi / L_M(psi) of the curve at the flux reference, not of the constant L_M."""
    drive = recommended_drive(DriveConfig(), SATURATED)
    flux = DriveConfig().resolve(SATURATED).controller.flux_reference
    assert drive.controller.flux_injection_amplitude == pytest.approx(
        INJECTION_FRACTION * flux / SATURATED.saturation.inductance(flux))
    assert drive.controller.flux_injection_amplitude != pytest.approx(
        INJECTION_FRACTION * flux / SATURATED.magnetizing_inductance, rel=1e-3)


def _file(drive_table: str) -> dict:
    import tomllib
    return tomllib.loads('[scenario]\nmotor = "motulator-2.2kw"\nduration = 0.5\n'
                        '[scenario.speed_reference]\ntimes = [0.0]\nvalues = [100.0]\n'
                        + drive_table)


@pytest.mark.parametrize("table, given", [("", False), ('[drive]\nestimator = "ekf"\n', True),
                                          ('[drive]\nestimator = "recommended"\n', False)])
def test_a_scenario_file_names_its_estimator_or_leaves_it_to_the_recommended(table, given):
    scenario = scenario_from_mapping(_file(table), "s.toml")
    assert scenario.estimator_given is given
    assert scenario.drive.estimator.name == "ekf"  # as written; simulate applies the rest


def test_the_paper_s_experiment_names_the_paper_s_filter():
    scenario = load_scenario("paper-startup")
    assert scenario.estimator_given and scenario.drive.estimator.name == "ekf"


def test_simulate_runs_the_recommended_configuration_unless_told(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "load-step", "--duration", "0.3", "--out", str(out),
                 "--no-progress", "--no-html", "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert f"estimator sensorless ({RECOMMENDED_ESTIMATOR})" in text
    assert "recommended: ekf-sat-rs-rr-load, flux injection 0.5" in text
    document = json.loads((out / "metrics.json").read_text())
    assert document["configuration"].startswith("recommended: ekf-sat-rs-rr-load")
    assert main(["simulate", "load-step", "--estimator", "ekf", "--duration", "0.3", "--out",
                 str(out), "--no-progress", "--no-html", "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert "estimator sensorless (ekf)" in text and "recommended" not in text


def test_the_recommended_name_is_no_registry_estimator():
    with pytest.raises(ImekfError, match="drive.estimator must be one of"):
        DriveConfig().with_changes(estimator={"name": "recommended"})


def test_the_load_state_is_a_faster_random_walk_than_ekf_load_s():
    from imekf.estimators.registry import EstimatorSettings
    from imekf.simulation.recommended import LOAD_TORQUE_NOISE_DENSITY

    drive = recommended_drive(DriveConfig(), MOTOR)
    settings = drive.estimator.settings
    assert settings.process_noise_load_torque_density == LOAD_TORQUE_NOISE_DENSITY
    assert LOAD_TORQUE_NOISE_DENSITY > EstimatorSettings().process_noise_load_torque_density
    assert settings.initial_covariance_stator_resistance == pytest.approx(
        (0.25 * MOTOR.stator_resistance) ** 2)
