"""Identification logs from the plant (12-bit ADC, 0.02 A noise), made once per session
(shared by tests/identify and tests/cli)."""

from imekf.identify import runs
from imekf.motor.motor_file import load_motor

MOTORS = ("motulator-2.2kw", "simscape-4kw", "paper-2.2kw")
PLANT_SPLIT = {"motulator-2.2kw": "inverse-gamma", "simscape-4kw": "equal",
               "paper-2.2kw": "equal"}
"""The leakage split each shipped motor was given in (see its preset file)."""
DEAD_TIME = 2e-6


def timing(motor):
    """DC hold and single-axis duration for a motor: about 6 rotor time constants, as a
    drive would choose from the rough tau_r of its size (at least 1 s and 2 s)."""
    tau = motor.rotor_time_constant
    return max(1.0, 6.0 * tau), max(2.0, 6.0 * tau), max(0.3, 1.2 * tau)


_CACHE = {}


def designed_logs(name):
    """(motor, dc, single-axis, no-load) logs of a shipped motor, dead time 2 us."""
    if name not in _CACHE:
        motor = load_motor(name)
        hold, duration, longest = timing(motor)
        dc = runs.dc_test_log(motor, hold=hold, dead_time=DEAD_TIME)
        sa = runs.standstill_test_log(motor, duration=duration, dwells=(0.002, longest),
                                      dead_time=DEAD_TIME)
        nl = runs.no_load_log(motor)
        _CACHE[name] = (motor, dc, sa, nl)
    return _CACHE[name]
