"""The contract for TOML files: motor files, EKF configuration files, scenario files.

Generated bad inputs (types, ranges, missing and extra keys, encodings, sizes),
each through the command that reads the file, each checked by
:func:`contract_check.assert_refused` (exit 2, one ``error:`` line naming the file
and the key, no traceback, nothing written, inputs unchanged by hash).
"""

from __future__ import annotations

import re

import pytest
from contract_check import MOTOR_TOML, assert_refused, run_cli
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

MOTOR = MOTOR_TOML
MOTOR_KEYS = ["stator_resistance", "rotor_resistance", "stator_inductance", "rotor_inductance",
              "magnetizing_inductance", "pole_pairs", "inertia", "friction"]
RATED_KEYS = ["power", "voltage", "current", "speed", "frequency"]
# TOML values of the wrong type for a number: boolean, string, list, inline table, date
WRONG_TYPES = ["true", "false", '"1s"', '"3.7"', "[1.0]", "{ value = 1.0 }", "1979-05-27"]


def with_value(text: str, key: str, value: str) -> str:
    """``text`` with the first ``key = ...`` line set to ``key = value``."""
    new, count = re.subn(rf"(?m)^{key} = .*$", f"{key} = {value}", text, count=1)
    assert count == 1, key
    return new


def without(text: str, key: str) -> str:
    new, count = re.subn(rf"(?m)^{key} = .*\n", "", text, count=1)
    assert count == 1, key
    return new


def write(folder, name: str, text: str | bytes):
    path = folder / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------- motor files


def test_good_motor_file_and_one_with_a_byte_order_mark_are_read(tmp_path):
    for name, data in (("m.toml", MOTOR.encode()), ("bom.toml", b"\xef\xbb\xbf" + MOTOR.encode())):
        path = write(tmp_path, name, data)
        status, out, err = run_cli(["motor", str(path)])
        assert status == 0, err
        assert "3.7" in out


@pytest.mark.parametrize("key", MOTOR_KEYS + RATED_KEYS)
@pytest.mark.parametrize("value", WRONG_TYPES)
def test_motor_value_of_the_wrong_type(tmp_path, key, value):
    write(tmp_path, "m.toml", with_value(MOTOR, key, value))
    assert_refused(["motor", "m.toml"], tmp_path, ["m.toml", key], "motor file: types")


@pytest.mark.parametrize("key", MOTOR_KEYS + RATED_KEYS)
@pytest.mark.parametrize("value", ["-1.0", "nan", "inf", "-inf"])
def test_motor_value_out_of_range(tmp_path, key, value):
    write(tmp_path, "m.toml", with_value(MOTOR, key, value))
    assert_refused(["motor", "m.toml"], tmp_path, ["m.toml", key], "motor file: ranges")


@pytest.mark.parametrize("key, value", [(k, "0.0") for k in MOTOR_KEYS + RATED_KEYS
                                        if k != "friction"]
                         + [("pole_pairs", "2.5"), ("pole_pairs", "0"),
                            ("magnetizing_inductance", "0.3")])
def test_motor_zero_or_inconsistent(tmp_path, key, value):
    write(tmp_path, "m.toml", with_value(MOTOR, key, value))
    assert_refused(["motor", "m.toml"], tmp_path, ["m.toml", key], "motor file: ranges")


@pytest.mark.parametrize("changes", [
    {"stator_inductance": "3e200", "rotor_inductance": "3e200", "magnetizing_inductance": "2e200"},
    {"stator_resistance": "1e-320"}, {"rotor_resistance": "1e-320"},
    {"power": "1e308", "speed": "1e-10"},
])
def test_motor_values_whose_derived_quantities_overflow(tmp_path, changes):
    text = MOTOR
    for key, value in changes.items():
        text = with_value(text, key, value)
    write(tmp_path, "m.toml", text)
    assert_refused(["motor", "m.toml"], tmp_path, ["m.toml"], "motor file: ranges")


@pytest.mark.parametrize("key", MOTOR_KEYS + RATED_KEYS)
def test_motor_missing_key(tmp_path, key):
    write(tmp_path, "m.toml", without(MOTOR, key))
    assert_refused(["motor", "m.toml"], tmp_path, ["m.toml", key], "motor file: missing keys")


@pytest.mark.parametrize("text, word", [
    (MOTOR + "\n[other]\nx = 1\n", "other"),                      # unknown top-level table
    (MOTOR.replace("[motor]\n", "[motor]\ncolour = 1\n"), "colour"),
    (MOTOR.replace("pole_pairs", "pole_pair"), "pole_pair"),
    (MOTOR + "efficiency = 0.9\n", "efficiency"),                 # lands in [motor.rated]
    (MOTOR.replace("[motor.rated]", "[motor.rating]"), "rating"),
    ('motor = 5\n', "motor"),                                      # a number, not a table
    ('motor = "paper-2.2kw"\n', "motor"),                          # a string, not a table
    (MOTOR.split("[motor.rated]")[0] + 'rated = "x"\n', "rated"),
    ("[motors]\nx = 1\n", "motors"),
    ("", "[motor]"),
])
def test_motor_missing_or_extra_tables_and_keys(tmp_path, text, word):
    write(tmp_path, "m.toml", text)
    assert_refused(["motor", "m.toml"], tmp_path, ["m.toml", word], "motor file: extra keys")


@pytest.mark.parametrize("data, word", [
    (MOTOR.encode("utf-16"), "UTF-8"),
    (MOTOR.replace('"t"', '"Müller"').encode("latin-1"), "UTF-8"),
    (bytes(range(256)) * 4, "m.toml"),
    (b"\x89PNG\r\n\x1a\n" + b"\0" * 64, "m.toml"),
    (MOTOR[:60].encode(), "m.toml"),                               # cut off mid-file
    (b"[motor\nname = 1", "TOML"),
    (MOTOR.replace("= 3.7", "= 3,7").encode(), "TOML"),            # decimal comma
    (MOTOR.replace("[motor.rated]", "[motor]").encode(), "TOML"),  # table defined twice
])
def test_motor_file_encodings_and_garbage(tmp_path, data, word):
    write(tmp_path, "m.toml", data)
    assert_refused(["motor", "m.toml"], tmp_path, ["m.toml", word], "motor file: encodings")


def test_motor_file_too_large(tmp_path):
    write(tmp_path, "m.toml", MOTOR + "# padding\n" * 200_000)
    assert_refused(["motor", "m.toml"], tmp_path, ["m.toml", "bytes"], "motor file: sizes")


@pytest.mark.parametrize("ref, word", [
    ("missing.toml", "missing.toml"), ("paper-2.2kv", "paper-2.2kv"), ("sub", "sub"),
])
def test_motor_reference_not_a_file_or_preset(tmp_path, ref, word):
    (tmp_path / "sub").mkdir()
    assert_refused(["motor", ref], tmp_path, [word], "motor file: paths")


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(MOTOR_KEYS + RATED_KEYS),
       value=st.one_of(st.booleans().map(lambda b: "true" if b else "false"),
                       st.text(alphabet="abcxyz019 .", max_size=8).map(lambda s: f'"{s}"'),
                       st.floats(max_value=-1e-9, allow_nan=False).map(repr),
                       st.lists(st.integers(-5, 5), max_size=3).map(str),
                       st.integers(max_value=0).map(str)))
def test_motor_property_any_bad_value_is_named(tmp_path_factory, key, value):
    folder = tmp_path_factory.mktemp("m")
    if key == "friction" and value.lstrip("-").isdigit() and int(value) == 0:
        value = "-1"  # zero friction is valid
    write(folder, "m.toml", with_value(MOTOR, key, value))
    assert_refused(["motor", "m.toml"], folder, ["m.toml", key], "motor file: types (generated)")


def test_motor_file_through_estimate_is_checked_before_the_log(tmp_path):
    write(tmp_path, "m.toml", with_value(MOTOR, "inertia", "true"))
    (tmp_path / "log.csv").write_text("t,u_alpha\n")   # bad too: the motor is reported first
    assert_refused(["estimate", "log.csv", "--motor", "m.toml", "--out", "e.csv"], tmp_path,
                   ["m.toml", "inertia"], "motor file: types")


# --------------------------------------------------------------------------- EKF config files

EKF = """\
[ekf]
sample_period = 1e-4
discretization = "zoh"
process_noise_current_density = 4.0
process_noise_flux_density = 1e-4
process_noise_speed_density = 2500.0
measurement_noise = 2.5e-3
initial_covariance = [1, 1, 0.1, 0.1, 40000]
initial_state = [0, 0, 0, 0, 0]
"""
EKF_NUMBERS = ["sample_period", "process_noise_current_density", "process_noise_flux_density",
               "process_noise_speed_density", "measurement_noise"]
EKF_LISTS = ["initial_covariance", "initial_state"]


@pytest.fixture()
def log_folder(tmp_path):
    """A folder with a small valid log (the EKF config is read before it is)."""
    lines = ["t,u_alpha,u_beta,i_alpha,i_beta"]
    lines += [f"{k * 1e-4:.4f},1,0,0.1,0" for k in range(20)]
    (tmp_path / "log.csv").write_text("\n".join(lines) + "\n")
    return tmp_path


def estimate_with_config(text) -> list[str]:
    return ["estimate", "log.csv", "--motor", "motulator-2.2kw", "--config", "ekf.toml",
            "--out", "e.csv", "--no-progress"]


@pytest.mark.parametrize("key", EKF_NUMBERS + ["discretization"] + EKF_LISTS)
@pytest.mark.parametrize("value", WRONG_TYPES[:6])
def test_ekf_value_of_the_wrong_type(log_folder, key, value):
    if key == "discretization" and value.startswith('"'):
        value = "1.0"
    if key in EKF_LISTS and value == "[1.0]":
        value = "[1, 2, 3, 4]"
    write(log_folder, "ekf.toml", with_value(EKF, key, value))
    assert_refused(estimate_with_config(EKF), log_folder, ["ekf.toml", key], "EKF file: types")


@pytest.mark.parametrize("key", EKF_NUMBERS)
@pytest.mark.parametrize("value", ["0.0", "-1e-4", "nan", "inf"])
def test_ekf_value_out_of_range(log_folder, key, value):
    write(log_folder, "ekf.toml", with_value(EKF, key, value))
    assert_refused(estimate_with_config(EKF), log_folder, ["ekf.toml", key], "EKF file: ranges")


@pytest.mark.parametrize("key, value", [
    ("initial_covariance", "[1, 1, 0.1, 0.1]"), ("initial_covariance", "[1, 1, 0.1, 0.1, 4, 5]"),
    ("initial_covariance", "[1, 1, 0.1, 0.1, -4]"), ("initial_covariance", '[1, 1, 0.1, 0.1, "x"]'),
    ("initial_covariance", "[1, 1, 0.1, 0.1, true]"), ("initial_covariance", "[]"),
    ("initial_state", "[0, 0, 0, 0]"), ("initial_state", "[0, 0, 0, 0, nan]"),
    ("initial_state", "[[0], 0, 0, 0, 0]"), ("discretization", '"trapezoid"'),
    ("discretization", '""'),
])
def test_ekf_lists_and_choices(log_folder, key, value):
    write(log_folder, "ekf.toml", with_value(EKF, key, value))
    assert_refused(estimate_with_config(EKF), log_folder, ["ekf.toml", key], "EKF file: ranges")


@pytest.mark.parametrize("text, word", [
    (EKF + "gain = 3\n", "gain"),
    (EKF.replace("measurement_noise", "measurement_nois"), "measurement_nois"),
    (EKF + "[drive]\nsensorless = true\n", "drive"),
    ("ekf = 5\n", "ekf"),
    ('ekf = "zoh"\n', "ekf"),
    ("[ekff]\n", "ekff"),
    ("", "[ekf]"),
    ("\ufeff" + EKF + "x = 1\n", "x"),           # a BOM is read, the key still refused
])
def test_ekf_missing_or_extra(log_folder, text, word):
    write(log_folder, "ekf.toml", text)
    assert_refused(estimate_with_config(EKF), log_folder, ["ekf.toml", word],
                   "EKF file: extra keys")


def test_ekf_sample_period_disagreeing_with_the_flag_or_the_log(log_folder):
    write(log_folder, "ekf.toml", with_value(EKF, "sample_period", "2e-4"))
    assert_refused(estimate_with_config(EKF) + ["--sample-period", "1e-4"], log_folder,
                   ["ekf.toml", "sample_period"], "EKF file: ranges")
    # the config's period is checked against the log's (not silently replaced by it)
    assert_refused(estimate_with_config(EKF), log_folder, ["log.csv", "sample_period"],
                   "EKF file: ranges")


@pytest.mark.parametrize("data", [EKF.encode("utf-16"), b"\xff\xfe\0\0", EKF[:30].encode()])
def test_ekf_encodings(log_folder, data):
    write(log_folder, "ekf.toml", data)
    assert_refused(estimate_with_config(EKF), log_folder, ["ekf.toml"], "EKF file: encodings")


@pytest.mark.parametrize("ref", ["nothere.toml", "."])
def test_ekf_config_path(log_folder, ref):
    argv = estimate_with_config(EKF)
    argv[argv.index("ekf.toml")] = ref
    assert_refused(argv, log_folder, [ref], "EKF file: paths")


# --------------------------------------------------------------------------- scenario files

SCENARIO = """\
[scenario]
name = "s"
description = "a test"
motor = "motulator-2.2kw"
duration = 0.5
steady_window = 0.1
plant_initial_speed_rpm = 0.0

[scenario.speed_reference]
times = [0.0, 0.2]
values = [0.0, 100.0]

[scenario.load_torque]
times = [0.0]
values = [0.0]
unit = "rated"

[scenario.plant_scaling]
rotor_resistance = 1.2

[drive.inverter]
model = "averaged"
dead_time = 2e-6

[drive.sensing]
sensorless = true
current_noise = 0.01
adc_bits = 12
adc_offset = [0.0, 0.0]

[drive.controller]
current_bandwidth = 200.0

[ekf]
discretization = "zoh"

[estimator]
mras_kp = 150.0
"""
SCENARIO_NUMBERS = ["duration", "steady_window", "plant_initial_speed_rpm"]
DRIVE_NUMBERS = ["dead_time", "current_noise", "current_bandwidth"]


def simulate(name="s.toml") -> list[str]:
    return ["simulate", name, "--out", "run", "--no-progress"]


def test_good_scenario_file_runs(tmp_path):
    write(tmp_path, "s.toml", SCENARIO)
    status, out, err = run_cli(simulate(str(tmp_path / "s.toml"))[:2]
                               + ["--out", str(tmp_path / "run"), "--no-progress",
                                  "--no-figures", "--no-html"])
    assert status == 0, err
    assert (tmp_path / "run" / "metrics.json").exists()


@pytest.mark.parametrize("key", SCENARIO_NUMBERS + DRIVE_NUMBERS + ["mras_kp"])
@pytest.mark.parametrize("value", ["true", '"0.5 s"', "[0.5]", "{ s = 0.5 }"])
def test_scenario_number_of_the_wrong_type(tmp_path, key, value):
    write(tmp_path, "s.toml", with_value(SCENARIO, key, value))
    assert_refused(simulate(), tmp_path, ["s.toml", key], "scenario file: types")


@pytest.mark.parametrize("key, value", [
    ("motor", "5"), ("motor", "true"), ("name", "[1]"), ("description", "2"),
    ("sensorless", "1"), ("sensorless", '"yes"'), ("model", "1"), ("adc_bits", "12.5"),
    ("adc_bits", "true"), ("adc_offset", "[0.0]"), ("adc_offset", '["a", "b"]'),
    ("adc_offset", "0.0"), ("unit", "1"), ("times", '"0, 0.2"'), ("values", "[true, 100.0]"),
    ("rotor_resistance", "true"), ("discretization", "1"),
])
def test_scenario_other_types(tmp_path, key, value):
    write(tmp_path, "s.toml", with_value(SCENARIO, key, value))
    assert_refused(simulate(), tmp_path, ["s.toml", key], "scenario file: types")


@pytest.mark.parametrize("text, words", [
    ("[scenario]\nmotor = 'motulator-2.2kw'\nduration = 1.0\nspeed_reference = 100.0\n"
     "drive = 5\n", ["drive"]),
    (SCENARIO.replace("[drive.sensing]\n", "[drive.sensing]\nfoo = 1\n"), ["foo"]),
    (SCENARIO.replace("[drive.sensing]\n", "[drive]\nfoo = 1\n[drive.sensing]\n"), ["foo"]),
    (SCENARIO.replace("[drive.sensing]\n", "[drive]\nadc_bits = 12\n[drive.sensing]\n"),
     ["[drive]", "adc_bits belongs in [drive.sensing]"]),
    (SCENARIO + "[extra]\n", ["extra"]),
    (SCENARIO.replace("[estimator]\n", "[estimator]\nmras_kq = 1.0\n"), ["mras_kq"]),
    (SCENARIO.replace("unit = \"rated\"", "unit = \"rated\"\nshape = 1"), ["shape"]),
    (SCENARIO.replace("[scenario.plant_scaling]\n", "[scenario.plant_scaling]\npole_pairs = 2\n"),
     ["pole_pairs"]),
    (without(SCENARIO, "motor"), ["motor"]),
    (without(SCENARIO, "duration"), ["duration"]),
    (SCENARIO.replace("[scenario.speed_reference]\ntimes = [0.0, 0.2]\nvalues = [0.0, 100.0]\n",
                      ""), ["speed_reference"]),
    (SCENARIO.replace("times = [0.0, 0.2]\n", ""), ["times"]),
    ("scenario = 'x'\n", ["scenario"]),
    ("", ["[scenario]"]),
])
def test_scenario_missing_or_extra(tmp_path, text, words):
    write(tmp_path, "s.toml", text)
    assert_refused(simulate(), tmp_path, ["s.toml", *words], "scenario file: extra keys")


@pytest.mark.parametrize("key, value, word", [
    ("duration", "0.0", "duration"), ("duration", "-1.0", "duration"),
    ("duration", "1e12", "duration"),          # would need petabytes
    ("duration", "1e-6", "duration"),          # shorter than a few sample periods
    ("duration", "nan", "duration"), ("steady_window", "5.0", "steady_window"),
    ("steady_window", "0.0", "steady_window"), ("plant_initial_speed_rpm", "inf", "plant_init"),
    ("rotor_resistance", "-1.0", "rotor_resistance"), ("rotor_resistance", "0.0", "rotor_res"),
    ("values", "[0.0]", "speed_reference"), ("times", "[0.2, 0.0]", "speed_reference"),
    ("unit", '"kg"', "unit"), ("model", '"magic"', "model"),
    ("dead_time", "-1e-6", "dead_time"), ("adc_bits", "0", "adc_bits"),
    ("current_bandwidth", "0.0", "current_bandwidth"), ("mras_kp", "-1.0", "mras_kp"),
    ("discretization", '"rk4"', "discretization"), ("motor", '"no-such-motor"', "no-such-motor"),
    ("motor", '"missing.toml"', "missing.toml"),
])
def test_scenario_values_out_of_range(tmp_path, key, value, word):
    write(tmp_path, "s.toml", with_value(SCENARIO, key, value))
    assert_refused(simulate(), tmp_path, ["s.toml", word], "scenario file: ranges")


def test_scenario_motor_file_relative_to_the_scenario_is_named(tmp_path):
    write(tmp_path, "bad-motor.toml", with_value(MOTOR, "inertia", "true"))
    write(tmp_path, "s.toml", with_value(SCENARIO, "motor", '"bad-motor.toml"'))
    assert_refused(simulate(), tmp_path, ["s.toml", "bad-motor.toml", "inertia"],
                   "scenario file: ranges")


@pytest.mark.parametrize("data", [SCENARIO.encode("utf-16"), SCENARIO[:50].encode(),
                                  b"\0" * 100, SCENARIO.encode() + b"\n# \xff\xfe\n"])
def test_scenario_encodings(tmp_path, data):
    write(tmp_path, "s.toml", data)
    assert_refused(simulate(), tmp_path, ["s.toml"], "scenario file: encodings")


def test_scenario_too_large(tmp_path):
    write(tmp_path, "s.toml", SCENARIO + "#\n" * 600_000)
    assert_refused(simulate(), tmp_path, ["s.toml", "bytes"], "scenario file: sizes")


@settings(max_examples=40, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(SCENARIO_NUMBERS + DRIVE_NUMBERS),
       value=st.one_of(st.booleans().map(lambda b: "true" if b else "false"),
                       st.text(alphabet="abc01 .s", min_size=1, max_size=6).map(
                           lambda s: f'"{s}"'),
                       st.floats(max_value=-1e-3, allow_nan=False).map(repr),
                       st.lists(st.floats(0, 1), min_size=1, max_size=2).map(str)))
def test_scenario_property_any_bad_value_is_named(tmp_path_factory, key, value):
    folder = tmp_path_factory.mktemp("s")
    if key == "plant_initial_speed_rpm" and not value.startswith(("t", "f", '"', "[")):
        value = "true"  # any finite speed is a valid flying start
    write(folder, "s.toml", with_value(SCENARIO, key, value))
    assert_refused(simulate(), folder, ["s.toml", key], "scenario file: types (generated)")


@pytest.mark.parametrize("argv, word", [
    (["compare", "--scenarios", "s.toml", "--estimators", "ekf", "--out", "c"], "s.toml"),
    (["compare", "--scenarios", "nope", "--out", "c"], "nope"),
])
def test_scenario_through_compare(tmp_path, argv, word):
    write(tmp_path, "s.toml", with_value(SCENARIO, "duration", "true"))
    assert_refused(argv + ["--no-progress"], tmp_path, [word], "scenario file: types")
