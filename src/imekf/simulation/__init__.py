"""The closed loop: plant + current sampling + controller + estimator, compiled.

Public API: :func:`simulate_drive`, :class:`DriveConfig`, :class:`DriveResult`
(:mod:`imekf.simulation.drive`) and :class:`Profile`
(:mod:`imekf.simulation.profiles`).
"""

from imekf.simulation.drive import DriveConfig, DriveResult, simulate_drive
from imekf.simulation.profiles import Profile

__all__ = ["DriveConfig", "DriveResult", "Profile", "simulate_drive"]
