"""A running log with measured speed (start-up plus load step): within 5 %."""

import numpy as np
import pytest

from imekf.errors import InputDataError
from imekf.identify.circuit import InverseGamma
from imekf.identify.running import fit_running
from imekf.identify.session import identify
from imekf.motor.motor_file import load_motor


def test_running_log_recovers_the_plant(motulator_running):
    motor = load_motor("motulator-2.2kw")
    result = identify([motulator_running], inertia=motor.inertia)  # pole pairs from speed
    assert result.motor.pole_pairs == 2 and "pole pairs 2 from the speed" in result.notes[0]
    fit = result.fits[0]
    assert fit.kind == "running"
    truth = InverseGamma.from_motor(motor)
    for key in ("stator_resistance", "rotor_resistance", "leakage_inductance",
                "magnetizing_inductance"):
        assert fit.parameters[key].value == pytest.approx(getattr(truth, key), rel=0.05), key
    assert fit.residual_rms < 0.05


def test_running_log_needs_a_speed_change(motulator_running):
    import dataclasses

    flat = dataclasses.replace(motulator_running,
                               measured_speed_rpm=np.full(motulator_running.time.size, 900.0),
                               source="flat.csv")
    with pytest.raises(InputDataError, match="flat.csv: the measured speed varies"):
        fit_running(flat, 2)
