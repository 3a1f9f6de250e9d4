"""The shipped real-world scenario: the warm saturated plant, the drive knowing only the
identified motor and inverter (benchmarks/real_world_identify.py), the real inverter and
ADC, one window per segment of its profile."""

import importlib.util
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from imekf.identify.circuit import InverseGamma
from imekf.motor.motor_file import load_motor
from imekf.scenarios.scenario_file import load_scenario, scenario_library_path

MOTORS = scenario_library_path("real-world").parent / "motors"
SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "real_world_identify.py"


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("real-world")


def test_the_plant_is_the_saturated_preset_warm(scenario):
    preset = load_motor("motulator-2.2kw-saturated")
    assert scenario.motor == preset
    plant = scenario.plant_motor
    assert plant.stator_resistance == pytest.approx(1.3 * preset.stator_resistance)
    assert plant.rotor_resistance == pytest.approx(1.4 * preset.rotor_resistance)
    assert plant.saturation == preset.saturation
    assert plant.magnetizing_inductance == preset.magnetizing_inductance


def test_the_drive_knows_the_identified_motor_not_the_plant(scenario):
    identified = load_motor(MOTORS / "real-world-motor.toml")
    assert scenario.model == identified
    assert scenario.model is not scenario.plant_motor
    assert identified.saturation is not None  # the curve of the no-load runs
    preset = scenario.motor
    assert identified.stator_resistance != preset.stator_resistance
    # the identification is of the cold machine: within a few percent of the preset
    for field in ("stator_resistance", "rotor_resistance", "magnetizing_inductance"):
        assert getattr(identified, field) == pytest.approx(getattr(preset, field), rel=0.03)


def test_the_identified_motor_is_the_cold_plant_within_the_targets():
    """What the drive's estimator needs in field weakening and transients: L_sigma within
    0.5 %, L_M(psi) within 1 % over 0.3 to 1 Wb, J within 3 %, the resistances within
    1 %."""
    identified = load_motor(MOTORS / "real-world-motor.toml")
    preset = load_motor("motulator-2.2kw-saturated")
    found, truth = InverseGamma.from_motor(identified), InverseGamma.from_motor(preset)
    assert found.leakage_inductance == pytest.approx(truth.leakage_inductance, rel=0.005)
    for field in ("stator_resistance", "rotor_resistance", "magnetizing_inductance"):
        assert getattr(found, field) == pytest.approx(getattr(truth, field), rel=0.01), field
    flux = np.linspace(0.3, 1.0, 36)
    np.testing.assert_allclose(identified.saturation.inductance(flux),
                               preset.saturation.inductance(flux), rtol=0.01)
    assert identified.inertia == pytest.approx(preset.inertia, rel=0.03)


def test_the_inverter_and_its_compensation(scenario):
    inverter = scenario.drive.inverter
    assert inverter.model == "switched"
    assert (inverter.dead_time, inverter.sign_current, inverter.threshold_voltage) == (
        2e-6, 0.21, 1.0)
    assert inverter.dead_time_compensation
    identified = tomllib.loads((MOTORS / "real-world-motor-inverter.toml").read_text())
    for key, value in identified["drive"]["inverter"].items():
        assert getattr(inverter, key) == value, key


def test_the_sensors(scenario):
    sensing = scenario.drive.sensing
    assert sensing.adc_bits == 12 and sensing.current_noise == 0.02
    assert sensing.adc_offset == (0.02, -0.015)
    assert sensing.offset_calibration_samples == 0
    assert sensing.sensorless
    assert scenario.drive.controller.field_weakening
    assert scenario.drive.controller.flux_ramp_time == 0.0  # magnetised from zero


def test_the_windows_cover_the_profile_in_order(scenario):
    windows = scenario.windows
    assert windows[0].start == 0.0 and windows[-1].stop == pytest.approx(scenario.duration)
    for before, after in zip(windows[:-1], windows[1:], strict=True):
        assert before.stop == pytest.approx(after.start)
    names = [w.name for w in windows]
    order = ["magnetise", "+75 rpm 70 % load", "-75 rpm regen 70 %", "1500 rpm 70 % load",
             "2800 rpm 20 % load", "2800 rpm 50 % load", "reversal to -750 rpm",
             "-750 rpm regen 70 %"]
    assert [n for n in names if n in order] == order
    rated = scenario.motor.rated_torque

    def at(window, profile):
        return profile(0.5 * (window.start + window.stop))

    steady = {w.name: w for w in windows}
    for name, rpm, load in (("+75 rpm 70 % load", 75.0, 0.7), ("-75 rpm regen 70 %", -75.0, 0.7),
                            ("1500 rpm 70 % load", 1500.0, 0.7),
                            ("2800 rpm 20 % load", 2800.0, 0.2),
                            ("2800 rpm 50 % load", 2800.0, 0.5),
                            ("750 rpm 70 % load", 750.0, 0.7),
                            ("-750 rpm regen 70 %", -750.0, 0.7)):
        assert at(steady[name], scenario.speed_reference) == pytest.approx(rpm), name
        assert at(steady[name], scenario.load_torque) == pytest.approx(load * rated), name
    assert scenario.duration <= 10.0


SPREAD = 0.01
"""How far a value the script makes may be from the shipped file's, relative: made again,
the files differ from the shipped ones in their last digits (at most 5.5e-9 relative in
the developer's shell, docs/testing.md, "The suite's time"), and the fits are iterative:
a last-bit difference of another machine can end an iteration a step earlier or later."""
INTERVAL_FACTOR = 2.0
"""The same for an interval's half-width (after ``+-``), as a factor either way."""


def test_the_script_writes_the_shipped_files(tmp_path):
    """The whole identification (logs, imekf identify) gives the committed files (8 s
    once compiled): the same words, the same keys, the numbers within :data:`SPREAD`."""
    spec = importlib.util.spec_from_file_location("real_world_identify", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--out", str(tmp_path)]) == 0
    for name in ("real-world-motor.toml", "real-world-motor-inverter.toml"):
        made, shipped = ((folder / name).read_text() for folder in (tmp_path, MOTORS))
        made_comments, shipped_comments = _comments(made), _comments(shipped)
        assert [words for words, _ in made_comments] == [
            words for words, _ in shipped_comments], name
        for (_, got), (_, want) in zip(made_comments, shipped_comments, strict=True):
            for (after_pm, value), (_, reference) in zip(got, want, strict=True):
                if after_pm:
                    assert reference / INTERVAL_FACTOR <= value <= reference * INTERVAL_FACTOR
                else:
                    assert value == pytest.approx(reference, rel=SPREAD), name
        made_numbers, shipped_numbers = (_numbers(tomllib.loads(t)) for t in (made, shipped))
        assert made_numbers.keys() == shipped_numbers.keys(), name
        for key, reference in shipped_numbers.items():
            assert made_numbers[key] == pytest.approx(reference, rel=SPREAD, abs=1e-12), key
        assert _strings(tomllib.loads(made)) == _strings(tomllib.loads(shipped)), name


_NUMBER = re.compile(r"(\+-\s*)?([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)")


def _comments(text):
    """Each comment line as (its words with each number replaced by #, [(after +-,
    number)])."""
    lines = [line for line in text.splitlines() if line.startswith("#")]
    return [(_NUMBER.sub(lambda m: (m.group(1) or "") + "#", line),
             [(bool(m.group(1)), float(m.group(2))) for m in _NUMBER.finditer(line)])
            for line in lines]


def _flat(table, prefix=""):
    for key, value in table.items():
        if isinstance(value, dict):
            yield from _flat(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def _numbers(table):
    return {k: v for k, v in _flat(table) if isinstance(v, float | int)}


def _strings(table):
    return {k: v for k, v in _flat(table) if not isinstance(v, float | int)}
