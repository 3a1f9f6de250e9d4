"""imekf: speed-sensorless induction-motor drives with an Extended Kalman Filter."""

__version__ = "0.1.0"
