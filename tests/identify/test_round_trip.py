"""Round trip: the identified motor in the sensorless drive, against the true parameters."""

import numpy as np
from identify_data import PLANT_SPLIT, designed_logs

from imekf.identify.session import identify
from imekf.simulation.drive import DriveConfig, simulate_drive
from imekf.simulation.profiles import Profile


def _steady_speed_error(plant, model):
    speed = Profile((0.4, 1.4), (0.0, 1000.0))
    load = Profile((0.0, 1.6, 1.6001), (0.0, 0.0, 0.5 * plant.rated_torque))
    result = simulate_drive(plant, DriveConfig(), speed, load, 2.4, model_motor=model)
    steady = result.time > 1.9
    return float(np.sqrt(np.mean(result.speed_error_rpm[steady] ** 2)))


def test_identified_motor_drives_as_well_as_the_true_one():
    name = "motulator-2.2kw"
    motor, dc, sa, nl = designed_logs(name)
    result = identify([dc, sa, nl], pole_pairs=motor.pole_pairs, inertia=motor.inertia,
                      rated=motor.rated, split=PLANT_SPLIT[name])
    true_error = _steady_speed_error(motor, motor)
    identified_error = _steady_speed_error(motor, result.motor)
    assert identified_error <= 1.5 * true_error
    # and a motor 20 % off in R_r does measurably worse (the comparison can fail)
    off = motor.with_changes(rotor_resistance=1.2 * motor.rotor_resistance)
    assert _steady_speed_error(motor, off) > 1.5 * true_error
