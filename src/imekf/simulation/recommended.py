"""The recommended sensorless configuration: one estimator and the drive settings it
needs, for a drive that has every real-world condition at once (docs/compare.md, "The
recommended configuration").

:func:`recommended_drive` turns a drive's settings into it:

* the estimator :data:`RECOMMENDED_ESTIMATOR` (``ekf-sat-rs-rr-load``): the paper's EKF
  with the stator and rotor resistances and the load torque as states, the speed through
  the equation of motion, on the motor's saturation curve when the motor file has one;
  its load torque a faster random walk than ``ekf-load``'s
  (:data:`LOAD_TORQUE_NOISE_DENSITY`), so that a load step moves the load state, not
  the speed;
* the flux-reference injection that makes the rotor resistance observable without a
  speed sensor, :data:`INJECTION_FRACTION` of the magnetising current at the flux
  reference, at the controller's injection frequency (unless the drive already injects);
* on a non-ideal inverter (``switched`` or ``averaged-errors``): dead-time compensation
  with the drive's own model of the inverter (the ``compensation_*`` settings as given,
  never the plant's), and the voltage reconstructed from that model for the estimator;
* the flux forced while magnetising (``magnetizing_boost``: up to the current limit),
  so that a start from zero flux has its flux when the speed loop starts;
* the current sensors' offsets calibrated at power-up over
  :data:`OFFSET_CALIBRATION_SAMPLES` samples (unless the drive already calibrates);
* the resistance states' initial standard deviations :data:`RESISTANCE_UNCERTAINTY` of
  the drive's values (the registry's defaults are absolute, 1 ohm, sized for the 2.2 kW
  motor: 2.5 times the 0.4 ohm of the paper's motor, whose estimates then wander).

Everything else (limits, field weakening, the PIs) is the drive's as given.
"""

from __future__ import annotations

from dataclasses import replace

from imekf.control.foc import magnetizing_current
from imekf.motor.parameters import MotorParameters
from imekf.simulation.drive import DriveConfig

RECOMMENDED = "recommended"
"""The configuration's name, where an estimator's name is taken (``imekf simulate
--estimator``, ``imekf compare --estimators``)."""
RECOMMENDED_ESTIMATOR = "ekf-sat-rs-rr-load"
"""Its estimator (:data:`imekf.estimators.registry.REGISTRY`)."""
LOAD_TORQUE_NOISE_DENSITY = 0.2**2 / 100e-6
"""Process noise density of the load-torque state, N^2 m^2 / s: a random walk of
0.2 N m per 100 us sample, against the 0.02 N m of ``ekf-load``'s default
(``EstimatorSettings.process_noise_load_torque_density``; a hundred times its density).
Measured on ``load-step`` in the recommended configuration: with ``ekf-load``'s density
a rated-load step goes through to the speed estimate (48 rpm peak error, against 22 rpm
with this one); with ten times this one the speed noise of the paper's filter comes back
(0.76 rpm steady RMS, against 0.44 rpm)."""
INJECTION_FRACTION = 0.125
"""Peak of the flux-reference injection over the magnetising current at the flux
reference: 0.5 A on the 2.2 kW motor's 4.0 A, the ripple of ``hot-motor-estimated``
(docs/compare.md, "Sensorless R_r")."""
OFFSET_CALIBRATION_SAMPLES = 1000
"""Samples averaged at power-up for the current sensors' offsets (0.1 s at 100 us),
as ``realism-compensated``."""
RESISTANCE_UNCERTAINTY = 0.25
"""Initial standard deviation of the R_s and R_r states over the drive's values: a warm
motor's resistances lie up to about 40 % above the cold ones (copper, 0.39 %/K)."""
IDEAL_INVERTER = "averaged"
"""The inverter model that needs no compensation."""


def recommended_drive(drive: DriveConfig, motor: MotorParameters) -> DriveConfig:
    """``drive`` in the recommended sensorless configuration (the module's list).

    Parameters
    ----------
    drive : DriveConfig
        The drive as set up (a scenario's).
    motor : MotorParameters
        The motor as the drive knows it (its model; the injection's size follows its
        magnetising current).

    Returns
    -------
    DriveConfig
        A copy; sensorless, whatever ``drive`` was.
    """
    controller = drive.controller
    settings = replace(
        drive.estimator.settings,
        initial_covariance_stator_resistance=(RESISTANCE_UNCERTAINTY
                                              * motor.stator_resistance) ** 2,
        initial_covariance_rotor_resistance=(RESISTANCE_UNCERTAINTY
                                             * motor.rotor_resistance) ** 2,
        process_noise_load_torque_density=LOAD_TORQUE_NOISE_DENSITY)
    changes: dict = {"estimator": {"name": RECOMMENDED_ESTIMATOR, "settings": settings},
                     "controller": {"magnetizing_boost": True}}
    sensing = {"sensorless": True}
    if controller.flux_injection_amplitude == 0.0:
        flux = drive.resolve(motor).controller.flux_reference
        held = float(magnetizing_current(flux, 0.0, motor.pack()))  # i_d in steady state
        changes["controller"]["flux_injection_amplitude"] = INJECTION_FRACTION * held
    if drive.inverter.model != IDEAL_INVERTER:
        changes["inverter"] = {"dead_time_compensation": True}
        sensing["estimator_voltage"] = "reconstructed"
    if drive.sensing.offset_calibration_samples == 0:
        sensing["offset_calibration_samples"] = OFFSET_CALIBRATION_SAMPLES
    changes["sensing"] = sensing
    return drive.with_changes(**changes)


def describe(drive: DriveConfig) -> str:
    """One line of what :func:`recommended_drive` set, for the terminal and the reports."""
    parts = [f"{drive.estimator.name}",
             f"flux injection {drive.controller.flux_injection_amplitude:.3g} A at "
             f"{drive.controller.flux_injection_frequency:g} Hz"]
    if drive.controller.magnetizing_boost:
        parts.append("the flux forced while magnetising")
    if drive.inverter.dead_time_compensation:
        parts.append("dead-time compensation and the reconstructed voltage (the drive's "
                     "inverter model)")
    parts.append(f"offsets calibrated over {drive.sensing.offset_calibration_samples} "
                 "samples")
    return "recommended: " + ", ".join(parts)
