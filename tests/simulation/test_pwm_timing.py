"""PWM timing settings of the drive: carrier frequency, single or double update."""

import numpy as np
import pytest

from imekf.errors import ParameterError
from imekf.inverter.config import InverterConfig
from imekf.simulation.drive import DriveConfig, simulate_drive
from imekf.simulation.drive_config import SensingConfig
from imekf.simulation.profiles import Profile


def test_carrier_frequency_follows_the_update_mode():
    assert DriveConfig().resolved_carrier_frequency == pytest.approx(10e3)
    double = DriveConfig(inverter=InverterConfig(pwm_update="double", carrier_frequency=5e3))
    assert double.resolved_carrier_frequency == pytest.approx(5e3)
    assert DriveConfig(sample_period=2e-4,
                       inverter=InverterConfig(carrier_frequency=5e3)).sample_period == 2e-4
    with pytest.raises(ParameterError, match=r"drive\.inverter\.carrier_frequency = 5000\.0 Hz "
                       r"contradicts sample_period = 0\.0001 s with single update.*"
                       r"set sample_period = 0\.0002 s"):
        DriveConfig(inverter=InverterConfig(carrier_frequency=5e3))
    with pytest.raises(ParameterError, match=r"drive\.inverter\.pwm_update must be one of single, "
                                             r"double, got 'triple'"):
        DriveConfig(inverter=InverterConfig(pwm_update="triple"))
    with pytest.raises(ParameterError,
                       match=r"drive\.inverter\.carrier_frequency must be positive"):
        DriveConfig(inverter=InverterConfig(carrier_frequency=-1.0))


def test_double_update_switched_inverter_runs_like_the_averaged(loaded_motor):
    profile = Profile((0.0, 0.4, 0.7), (0.0, 0.0, 600.0))
    runs = {}
    for inverter in ("averaged", "switched"):
        config = DriveConfig(inverter=InverterConfig(pwm_update="double", carrier_frequency=5e3,
                                                     model=inverter, dead_time=0.0),
                             sensing=SensingConfig(sensorless=False))
        runs[inverter] = simulate_drive(loaded_motor, config, profile, 0.0, 0.8)
    speed = {k: r.speed_rpm for k, r in runs.items()}
    assert speed["averaged"][-1] == pytest.approx(600.0, abs=2.0)
    assert np.max(np.abs(speed["switched"] - speed["averaged"])) < 2.0
    # the switched model alternates the carrier's halves: its applied averages agree
    applied = {k: r.applied_voltage for k, r in runs.items()}
    assert np.max(np.abs(applied["switched"] - applied["averaged"])) < 20.0
