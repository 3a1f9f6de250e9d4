"""imekf: speed-sensorless induction-motor drives with an Extended Kalman Filter.

The stable API is what this module exports (``from imekf import ...``); the modules
behind it may move, these names stay. They are imported on first use, so that
``import imekf`` (and the command line's start) loads no compiled code.

===========================  ===================================================
name                         what it is
===========================  ===================================================
``load_motor``               a motor from a preset name or a TOML file
``MotorParameters``          the motor's T-circuit, mechanics and nameplate
``EkfConfig``                the paper's EKF settings (Q, R, P0, model, period)
``run_ekf``                  the paper's EKF over a record (compiled)
``ExtendedKalmanFilter``     the same, one sample at a time
``EstimateResult``           any estimator's estimates, covariance, innovations, NIS
``REGISTRY``                 every estimator: name -> :class:`EstimatorSpec`
``EstimatorSpec``            one registry entry
``EstimatorSettings``        settings of the estimators beyond the paper's EKF
``estimator_names``          registry names (optionally: those needing no encoder)
``run_estimator``            any registered estimator over a record
``DriveConfig``              the closed-loop drive's settings, of five groups:
``InverterConfig``           the power stage and its modulator
``SensingConfig``            the current sensors, ADC, estimator voltage
``ControllerConfig``         the current and speed loops, flux, field weakening
``LimitsConfig``             torque, current and breakdown limits, trips
``EstimatorConfig``          the estimator's name, EKF and other settings
``Profile``                  a piecewise-linear reference (speed, load)
``simulate_drive``           the closed loop (compiled)
``DriveResult``              a closed-loop run's named arrays
``Scenario``                 a named experiment
``load_scenario``            a scenario from a shipped name or a TOML file
``run_scenario``             run a scenario
``read_log``                 a logged drive record (CSV or Parquet)
===========================  ===================================================
"""

from __future__ import annotations

from imekf.lazy import lazy_names

__version__ = "0.1.0"

_API = {
    "load_motor": "imekf.motor.motor_file",
    "MotorParameters": "imekf.motor.parameters",
    "EkfConfig": "imekf.estimators.ekf",
    "run_ekf": "imekf.estimators.ekf",
    "ExtendedKalmanFilter": "imekf.estimators.ekf",
    "EstimateResult": "imekf.estimators.ekf",
    "REGISTRY": "imekf.estimators.registry",
    "EstimatorSpec": "imekf.estimators.registry",
    "EstimatorSettings": "imekf.estimators.registry",
    "estimator_names": "imekf.estimators.registry",
    "run_estimator": "imekf.estimators.record",
    "DriveConfig": "imekf.simulation.drive",
    "InverterConfig": "imekf.inverter.config",
    "SensingConfig": "imekf.simulation.drive_config",
    "ControllerConfig": "imekf.control.config",
    "LimitsConfig": "imekf.control.config",
    "EstimatorConfig": "imekf.simulation.drive_config",
    "Profile": "imekf.simulation.profiles",
    "simulate_drive": "imekf.simulation.drive",
    "DriveResult": "imekf.simulation.drive",
    "Scenario": "imekf.scenarios.scenario",
    "load_scenario": "imekf.scenarios.scenario_file",
    "run_scenario": "imekf.scenarios.scenario",
    "read_log": "imekf.logs.reading",
}

__all__ = sorted(_API)

__getattr__, __dir__ = lazy_names(__name__, _API, globals())
