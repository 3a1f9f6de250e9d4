"""The inverter's settings as a drive engineer sets them up: :class:`InverterConfig`.

Grouped as on an inverter's data sheet and parameter menu: the power stage (DC link,
dead time), the modulator (the model simulated, the PWM update, the carrier, the voltage
range) and what the modulator does about the dead time. A setting that also depends on
the sample period (the carrier frequency, a dead time shorter than the period) is
checked by :class:`imekf.simulation.drive.DriveConfig`, which holds that period.
"""

from __future__ import annotations

from dataclasses import dataclass

from imekf.errors import ParameterError
from imekf.validation import check_choice, check_flag, check_number

INVERTER_MODELS = ("averaged", "switched")
"""``InverterConfig.model``: each period's average voltage, or the pole voltages of a
center-aligned carrier with dead time."""
PWM_UPDATES = {"single": 1, "double": 2}
"""PWM update modes and their samples (duty-cycle loads) per carrier period."""
DEFAULT_DEAD_TIME = 2e-6
"""s: a typical interlock time of IGBT modules of a few kW."""
DEFAULT_COMPENSATION_BAND = 0.1
"""A: linear zone of the current sign used by the dead-time compensation and the voltage
reconstruction. A few times the current-sensor noise (0.02 to 0.03 A in the shipped
scenarios): a zone narrower than the noise makes the sign, and so the compensating
voltage of (T_d / T) u_dc = 10.7 V at 2 us and 100 us on 537 V, chatter near each zero
crossing; a much wider one leaves the dead time uncompensated near them."""
MAX_DC_LINK_VOLTAGE = 100e3
"""Largest DC-link voltage accepted, V: ten times the 10 kV of the largest medium-voltage
drives; the same bound as a log's voltages (``imekf.io.logs.MAX_ABS_VOLTAGE``). A larger
value is a typo, and overflows the drive's arithmetic."""

OWNER = "drive.inverter"
"""How messages name these settings (the scenario table ``[drive.inverter]``)."""


@dataclass(frozen=True)
class InverterConfig:
    """The power stage and its modulator (SI units; validated when built).

    Parameters
    ----------
    dc_link_voltage : float or None
        u_dc, V (at most :data:`MAX_DC_LINK_VOLTAGE`); None: sqrt(2) x the rated line
        voltage of the motor's nameplate
        (:func:`imekf.simulation.drive.default_dc_link_voltage`).
    model : str
        ``"averaged"`` (each period's average voltage, default) or ``"switched"`` (the
        pole voltages of a center-aligned carrier with dead time,
        :func:`imekf.inverter.svm.switched_segments`); :data:`INVERTER_MODELS`.
    dead_time : float
        s, switched inverter only (:data:`DEFAULT_DEAD_TIME`); shorter than the sample
        period.
    pwm_update : str
        ``"single"`` (default: the duty cycles are loaded and the currents sampled once
        per carrier period, at its valley: carrier period = the sample period) or
        ``"double"`` (at the valley and at the peak: carrier period = 2 sample periods;
        the switched inverter then applies alternate halves of the carrier,
        :func:`imekf.inverter.svm.half_carrier_segments`).
    carrier_frequency : float or None
        f_c, Hz; None: the one the sample period and ``pwm_update`` imply
        (:meth:`imekf.simulation.drive.DriveConfig.resolved_carrier_frequency`). Given, it
        must agree with them (1 / T single, 1 / (2 T) double) or it is refused, naming
        both.
    overmodulation : bool
        False (default): the voltage is limited to the SVM's linear range,
        u_dc / sqrt(3); True: to the hexagon, what the DC link allows in each direction
        (up to 2 u_dc / 3 at the active vectors;
        :func:`imekf.inverter.svm.limit_voltage_hexagon`).
    dead_time_compensation : bool
        Feed the dead time forward into the duty cycles from the signs of the measured
        currents (:func:`imekf.inverter.svm.compensate_dead_time`); switched inverter
        with single update only. Default off.
    compensation_band : float
        Linear zone of the current sign of the compensation and of the voltage
        reconstruction, A (:data:`DEFAULT_COMPENSATION_BAND`).
    """

    dc_link_voltage: float | None = None
    model: str = "averaged"
    dead_time: float = DEFAULT_DEAD_TIME
    pwm_update: str = "single"
    carrier_frequency: float | None = None
    overmodulation: bool = False
    dead_time_compensation: bool = False
    compensation_band: float = DEFAULT_COMPENSATION_BAND

    def __post_init__(self) -> None:
        check_number(OWNER, "dc_link_voltage", self.dc_link_voltage, allow_none=True,
                     maximum=MAX_DC_LINK_VOLTAGE, why="MAX_DC_LINK_VOLTAGE")
        check_choice(OWNER, "model", self.model, INVERTER_MODELS)
        check_number(OWNER, "dead_time", self.dead_time, allow_zero=True)
        check_choice(OWNER, "pwm_update", self.pwm_update, list(PWM_UPDATES))
        check_number(OWNER, "carrier_frequency", self.carrier_frequency, allow_none=True)
        check_flag(OWNER, "overmodulation", self.overmodulation)
        check_flag(OWNER, "dead_time_compensation", self.dead_time_compensation)
        check_number(OWNER, "compensation_band", self.compensation_band, allow_zero=True)
        if self.dead_time_compensation and (self.model != "switched"
                                            or self.pwm_update != "single"):
            raise ParameterError(
                f"{OWNER}.dead_time_compensation needs model = \"switched\" and "
                f"pwm_update = \"single\", got {self.model!r} and {self.pwm_update!r}")

    @property
    def samples_per_carrier(self) -> int:
        """Samples (duty-cycle loads) per carrier period: 1 single, 2 double update."""
        return PWM_UPDATES[self.pwm_update]
