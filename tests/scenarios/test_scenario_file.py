"""Scenario files: the shipped ones load, errors name the key."""

import re

import pytest

from imekf.errors import ImekfError
from imekf.scenarios.scenario_file import library_names, load_scenario, scenario_from_mapping


@pytest.mark.parametrize("name", library_names())
def test_shipped_scenarios_load(name):
    scenario = load_scenario(name)
    assert scenario.name == name and scenario.description
    assert scenario.duration > scenario.steady_window > 0


def test_plant_scaling_changes_only_the_plant():
    scenario = load_scenario("hot-motor")
    assert scenario.plant_motor.rotor_resistance == pytest.approx(
        1.5 * scenario.motor.rotor_resistance)
    assert scenario.plant_motor.stator_resistance == pytest.approx(
        1.3 * scenario.motor.stator_resistance)


BASE = {"scenario": {"motor": "motulator-2.2kw", "duration": 1.0,
                     "speed_reference": {"times": [0.0], "values": [100.0]}}}


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda d: d["scenario"].update(motor="nope"), "unknown motor 'nope'"),
        (lambda d: d["scenario"].update(duraton=1.0), "unknown key 'duraton'"),
        (lambda d: d["scenario"].pop("duration"), "missing key 'duration'"),
        (lambda d: d["scenario"]["speed_reference"].update(times=[1.0, 0.5], values=[0, 1]),
         "must be increasing"),
        (lambda d: d["scenario"].update(plant_scaling={"rotor_resistanse": 1.5}),
         "did you mean 'rotor_resistance'"),
        (lambda d: d.update(drive={"inverter": {"model": "magic"}}),
         "s.toml [drive.inverter]: drive.inverter.model must be one of averaged, switched"),
        (lambda d: d.update(ekf={"discretization": "rk4"}), "ekf.discretization"),
        (lambda d: d.update(estimator={"mras_kp": -1.0}), "estimator.mras_kp"),
        (lambda d: d.update(drive={"estimator": "kalman"}), "drive.estimator must be one of"),
        (lambda d: d["scenario"].update(load_torque={"times": [0], "values": [1],
                                                     "unit": "kg"}), "unit must be"),
        (lambda d: d["scenario"].update(load_torque={"times": [0], "values": [1],
                                                     "unit": "rpm"}),
         "unit must be one of 'N m', 'rated', got 'rpm'"),
        (lambda d: d["scenario"]["speed_reference"].update(unit="rated"),
         "speed_reference]: unit must be one of 'rpm', got 'rated'"),
        (lambda d: d.update(drive={"sensing": {"adc_bits": "off"}}),
         's.toml [drive.sensing]: adc_bits must be an integer 2..32 or "none" (no '
         "quantisation), got 'off'"),
        (lambda d: d.update(drive={"controller": {"magnetizing_time": 0.1}}),
         "drive.controller.magnetizing_time (0.1 s) must not be shorter than flux_ramp_time "
         "(0.3 s)"),
        (lambda d: d.update(drive={"limits": {"torque_limt": 1.0}}),
         "s.toml [drive.limits]: unknown key 'torque_limt'"),
        (lambda d: d.update(drive={"inverter": {"dead_time": 1e-6}, "estimator": "mras",
                                   "sensing": 3}),
         "s.toml [drive]: key 'sensing' must be a table"),
    ],
)
def test_errors_name_the_problem(change, words):
    """Each error names the file, the table and the key."""
    import copy

    document = copy.deepcopy(BASE)
    change(document)
    with pytest.raises(ImekfError, match=re.escape(words)):
        scenario_from_mapping(document, "s.toml")


def test_a_drive_sample_period_carries_the_ekf_with_it():
    """[drive] sample_period alone sets the EKF's too; a contradicting [ekf] one is named."""
    document = {**BASE, "drive": {"sample_period": 2e-4},
                "ekf": {"process_noise_speed_density": 3000.0}}
    scenario = scenario_from_mapping(document, "s.toml")
    assert scenario.drive.sample_period == 2e-4
    assert scenario.drive.resolve(scenario.motor).estimator.ekf.sample_period == 2e-4
    document["ekf"] = {"sample_period": 1e-4}
    with pytest.raises(ImekfError, match="contradicts"):
        scenario_from_mapping(document, "s.toml")
def test_messages_name_the_file_once():
    import copy

    document = copy.deepcopy(BASE)
    document["scenario"]["speed_reference"] = {"times": [1.0, 0.5], "values": [0, 1]}
    with pytest.raises(ImekfError) as info:
        scenario_from_mapping(document, "test.toml")
    assert str(info.value).count("test.toml") == 1
    document = copy.deepcopy(BASE)
    document["scenario"]["steady_window"] = 5.0
    with pytest.raises(ImekfError) as info:
        scenario_from_mapping(document, "test.toml")
    assert str(info.value).startswith("test.toml: scenario.steady_window")


def test_steps_without_a_ramp_in_toml():
    import copy

    document = copy.deepcopy(BASE)
    document["scenario"]["load_torque"] = {"times": [0.0, 1.0, 1.0], "values": [0, 0, 1],
                                           "unit": "rated"}
    scenario = scenario_from_mapping(document, "s.toml")
    assert scenario.load_torque.times == (0.0, 1.0, 1.0)
    assert scenario.load_torque(1.5) == pytest.approx(scenario.motor.rated_torque)


def test_ideal_sensors_and_the_drive_sample_period_in_toml():
    import copy

    document = copy.deepcopy(BASE)
    document["drive"] = {"sensing": {"adc_bits": "none", "current_noise": 0.0},
                         "sample_period": 125e-6}
    document["ekf"] = {"discretization": "euler"}
    scenario = scenario_from_mapping(document, "s.toml")
    drive = scenario.drive
    assert drive.sensing.adc_bits is None and drive.sensing.current_noise == 0.0
    assert drive.sample_period == 125e-6
    assert drive.resolve(scenario.motor).estimator.ekf.sample_period == 125e-6
    # an [ekf] period contradicting the drive's is refused, naming both
    document["ekf"] = {"sample_period": 100e-6}
    with pytest.raises(ImekfError, match=r"ekf\.sample_period = 0\.0001 s contradicts"):
        scenario_from_mapping(document, "s.toml")
    document["ekf"] = {}
    document["drive"]["sample_period"] = "fast"
    with pytest.raises(ImekfError, match=r"s\.toml \[drive\]: drive\.sample_period"):
        scenario_from_mapping(document, "s.toml")


def test_magnetise_from_zero_is_the_issue_case():
    scenario = load_scenario("magnetise-from-zero")
    drive = scenario.drive
    assert scenario.motor.name == "paper-2.2kw"
    assert drive.sample_period == 125e-6 and drive.sensing.adc_bits is None
    assert drive.sensing.current_noise == 0.0 and drive.inverter.model == "averaged"
    assert drive.controller.flux_ramp_time == 0.0 and drive.controller.magnetizing_time == 0.2
    assert drive.limits.breakdown_factor == 1.0  # the default, as for every scenario


def test_a_zoh_reuse_tolerance_is_refused_for_the_closed_loop():
    """The closed loop runs the exact ZOH step: an [ekf] zoh_reuse_tolerance is named and
    refused, not silently left unused (0, the default, is accepted)."""
    import copy

    document = copy.deepcopy(BASE)
    document["ekf"] = {"zoh_reuse_tolerance": 0.0}
    scenario_from_mapping(document, "s.toml")
    document["ekf"] = {"zoh_reuse_tolerance": 1.0}
    with pytest.raises(ImekfError, match=r"s\.toml \[ekf\]: ekf\.zoh_reuse_tolerance = 1\.0: the "
                                         r"closed loop runs the exact ZOH step"):
        scenario_from_mapping(document, "s.toml")


@pytest.mark.parametrize(
    "key, value, place",
    [
        ("dead_time", 2e-6, "[drive.inverter]"),
        ("dc_link_voltage", 540.0, "[drive.inverter]"),
        ("adc_bits", "none", "[drive.sensing]"),
        ("sensorless", False, "[drive.sensing]"),
        ("speed_bandwidth", 31.4, "[drive.controller]"),
        ("voltage_utilisation", 0.9, "[drive.controller]"),
        ("torque_limit", 20.0, "[drive.limits]"),
        ("overspeed_trip", 2000.0, "[drive.limits]"),
    ],
)
def test_a_setting_in_drive_itself_is_refused_with_its_table(key, value, place):
    document = {**BASE, "drive": {"sample_period": 1e-4, key: value}}
    with pytest.raises(ImekfError) as caught:
        scenario_from_mapping(document, "s.toml")
    assert str(caught.value) == f"s.toml [drive]: {key} belongs in {place}"


def test_the_inverter_model_in_drive_itself_is_refused_with_its_key():
    document = {**BASE, "drive": {"inverter": "switched"}}
    with pytest.raises(ImekfError) as caught:
        scenario_from_mapping(document, "s.toml")
    assert str(caught.value) == "s.toml [drive]: inverter belongs in [drive.inverter] as model"


def test_drive_tables_set_their_sub_configurations():
    document = {**BASE, "drive": {
        "sample_period": 2e-4, "seed": 3, "estimator": "mras",
        "inverter": {"model": "switched", "dead_time": 1e-6},
        "sensing": {"adc_bits": "none", "current_noise": 0.0},
        "controller": {"speed_bandwidth": 20.0},
        "limits": {"torque_limited": False}}}
    drive = scenario_from_mapping(document, "s.toml").drive
    assert (drive.sample_period, drive.seed, drive.estimator.name) == (2e-4, 3, "mras")
    assert (drive.inverter.model, drive.inverter.dead_time) == ("switched", 1e-6)
    assert drive.sensing.adc_bits is None and drive.sensing.current_noise == 0.0
    assert drive.controller.speed_bandwidth == 20.0 and not drive.limits.torque_limited
    assert drive.estimator.ekf.sample_period is None  # follows the drive's
