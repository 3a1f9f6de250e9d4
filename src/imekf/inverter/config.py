"""The inverter's settings as a drive engineer sets them up: :class:`InverterConfig`.

Grouped as on an inverter's data sheet and parameter menu: the power stage (DC link,
dead time, the switches' drops: what the simulated inverter does), the modulator (the
model simulated, the PWM update, the carrier, the voltage range) and what the drive
does about the inverter's voltage error, from its own model of the inverter (the
``compensation_*`` settings, which the user sets and which need not be the truth). A
setting that also depends on the sample period (the carrier frequency, a dead time
shorter than the period) is checked by :class:`imekf.simulation.drive.DriveConfig`,
which holds that period.
"""

from __future__ import annotations

from dataclasses import dataclass

from imekf.errors import ParameterError
from imekf.validation import check_choice, check_flag, check_number

INVERTER_MODELS = ("averaged", "switched", "averaged-errors")
"""``InverterConfig.model``: each period's ideal average voltage; the pole voltages of a
center-aligned carrier with dead time and device drops; each period's average voltage
with that dead time and those drops (:func:`imekf.inverter.svm.pole_average`)."""
PWM_UPDATES = {"single": 1, "double": 2}
"""PWM update modes and their samples (duty-cycle loads) per carrier period."""
DEFAULT_DEAD_TIME = 2e-6
"""s: a typical interlock time of IGBT modules of a few kW."""
DEFAULT_SIGN_CURRENT = 0.0
"""A: i_c of the smooth current sign (2/pi) atan(i / i_c) of the simulated inverter's
dead-time error; 0 is the hard sign, an ideal switch swinging the pole at once. A real
inverter's output capacitance makes the error smooth near zero current: motulator models
its 2.2 kW drive with i_c = 0.21 A (:data:`PEER_SIGN_CURRENT`)."""
PEER_SIGN_CURRENT = 0.21
"""A: motulator's i_c of the smooth sign, in its plant and in its compensation (2.2 kW)."""
DEFAULT_THRESHOLD_VOLTAGE = 0.0
"""V: threshold (knee) voltage of the conducting switch or diode of the simulated
inverter; 0 is an ideal switch. A 1200 V, 10 A IGBT module of a 2.2 kW, 400 V drive has
V_CE,sat 1.7 to 2.2 V at its rated current and a diode forward voltage 1.6 to 2.0 V
(typical data-sheet ranges), which a line of about 1 V (:data:`TYPICAL_THRESHOLD_VOLTAGE`)
and 0.1 ohm (:data:`TYPICAL_ON_RESISTANCE`) fits."""
TYPICAL_THRESHOLD_VOLTAGE = 1.0
"""V: the threshold voltage of a 2.2 kW drive's IGBT module (:data:`DEFAULT_THRESHOLD_VOLTAGE`)."""
DEFAULT_ON_RESISTANCE = 0.0
"""ohm: on-state (slope) resistance of the conducting switch or diode of the simulated
inverter; 0 is an ideal switch (:data:`DEFAULT_THRESHOLD_VOLTAGE` for a real one)."""
TYPICAL_ON_RESISTANCE = 0.1
"""ohm: the on-state resistance of a 2.2 kW drive's IGBT module
(:data:`DEFAULT_THRESHOLD_VOLTAGE`)."""
REAL_INVERTER = {"dead_time": 2e-6, "sign_current": PEER_SIGN_CURRENT,
                 "threshold_voltage": TYPICAL_THRESHOLD_VOLTAGE,
                 "on_resistance": TYPICAL_ON_RESISTANCE}
"""``[drive.inverter]`` settings of an inverter as it is (s, A, V, ohm): smooth-sign dead
time, threshold voltage, on-state resistance."""
REAL_INVERTER_MODEL = {"compensation_dead_time": 2e-6, "compensation_sign": "smooth",
                       "compensation_sign_current": PEER_SIGN_CURRENT,
                       "compensation_threshold_voltage": TYPICAL_THRESHOLD_VOLTAGE,
                       "compensation_on_resistance": TYPICAL_ON_RESISTANCE}
"""The drive's model of :data:`REAL_INVERTER`, equal to it (the ``compensation_*`` keys)."""
COMPENSATION_SIGNS = ("linear", "smooth")
"""``InverterConfig.compensation_sign``: the soft current sign of the drive's model, a
linear zone i / i_c within |i| < i_c (Choi and Sul, IEEE Trans. Power Electron. 11(2),
1996) or the smooth (2/pi) atan(i / i_c) of a real inverter (and of motulator's
compensation)."""
DEFAULT_COMPENSATION_SIGN_CURRENT = 0.1
"""A: i_c of the soft current sign the dead-time compensation and the voltage
reconstruction use. A few times the current-sensor noise (0.02 to 0.03 A in the shipped
scenarios): a sign steeper than the noise makes the compensating voltage of
(T_d / T) u_dc = 10.7 V at 2 us and 100 us on 537 V chatter near each zero crossing; a
much softer one leaves the dead time uncompensated near them."""
MAX_DC_LINK_VOLTAGE = 100e3
"""Largest DC-link voltage accepted, V: ten times the 10 kV of the largest medium-voltage
drives; the same bound as a log's voltages (``imekf.logs.reading.MAX_ABS_VOLTAGE``). A larger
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
        ``"averaged"`` (each period's ideal average voltage, default: no dead time, no
        drops), ``"switched"`` (the pole voltages of a center-aligned carrier with dead
        time and device drops, :func:`imekf.inverter.svm.switched_segments`) or
        ``"averaged-errors"`` (each period's average voltage with them,
        :func:`imekf.inverter.svm.average_voltage_with_errors`); :data:`INVERTER_MODELS`.
    dead_time : float
        The simulated inverter's dead time, s (:data:`DEFAULT_DEAD_TIME`; not the
        ``"averaged"`` model); shorter than the sample period.
    sign_current : float
        The simulated inverter's i_c of the smooth sign of its dead-time error, A
        (:data:`DEFAULT_SIGN_CURRENT`: 0, the hard sign).
    threshold_voltage : float
        The simulated inverter's device threshold voltage, V
        (:data:`DEFAULT_THRESHOLD_VOLTAGE`: 0).
    on_resistance : float
        The simulated inverter's device on-state resistance, ohm
        (:data:`DEFAULT_ON_RESISTANCE`: 0).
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
        Feed the inverter's voltage error forward into the duty cycles from the measured
        currents (:func:`imekf.inverter.svm.compensate_dead_time`), with the
        ``compensation_*`` model; ``"switched"`` or ``"averaged-errors"`` inverter with
        single update only. Default off.
    compensation_dead_time : float
        The dead time the compensation and the voltage reconstruction assume, s
        (:data:`DEFAULT_DEAD_TIME`, the same typical value as the inverter's, set
        apart: the drive knows its data sheet, not its inverter).
    compensation_sign : str
        The form of their soft current sign: ``"linear"`` (default, a linear zone) or
        ``"smooth"`` (the atan of the inverter's own error); :data:`COMPENSATION_SIGNS`.
    compensation_sign_current : float
        Their i_c of the soft current sign, A
        (:data:`DEFAULT_COMPENSATION_SIGN_CURRENT`; 0: the hard sign).
    compensation_threshold_voltage : float
        Their device threshold voltage, V (0: not compensated).
    compensation_on_resistance : float
        Their device on-state resistance, ohm (0: not compensated).
    """

    dc_link_voltage: float | None = None
    model: str = "averaged"
    dead_time: float = DEFAULT_DEAD_TIME
    pwm_update: str = "single"
    carrier_frequency: float | None = None
    overmodulation: bool = False
    dead_time_compensation: bool = False
    sign_current: float = DEFAULT_SIGN_CURRENT
    threshold_voltage: float = DEFAULT_THRESHOLD_VOLTAGE
    on_resistance: float = DEFAULT_ON_RESISTANCE
    compensation_dead_time: float = DEFAULT_DEAD_TIME
    compensation_sign: str = "linear"
    compensation_sign_current: float = DEFAULT_COMPENSATION_SIGN_CURRENT
    compensation_threshold_voltage: float = 0.0
    compensation_on_resistance: float = 0.0

    def __post_init__(self) -> None:
        check_number(OWNER, "dc_link_voltage", self.dc_link_voltage, allow_none=True,
                     maximum=MAX_DC_LINK_VOLTAGE, why="MAX_DC_LINK_VOLTAGE")
        check_choice(OWNER, "model", self.model, INVERTER_MODELS)
        check_number(OWNER, "dead_time", self.dead_time, allow_zero=True)
        check_choice(OWNER, "pwm_update", self.pwm_update, list(PWM_UPDATES))
        check_number(OWNER, "carrier_frequency", self.carrier_frequency, allow_none=True)
        check_flag(OWNER, "overmodulation", self.overmodulation)
        check_flag(OWNER, "dead_time_compensation", self.dead_time_compensation)
        check_choice(OWNER, "compensation_sign", self.compensation_sign, COMPENSATION_SIGNS)
        for name in ("sign_current", "threshold_voltage", "on_resistance",
                     "compensation_dead_time", "compensation_sign_current",
                     "compensation_threshold_voltage", "compensation_on_resistance"):
            check_number(OWNER, name, getattr(self, name), allow_zero=True)
        if self.dead_time_compensation and (self.model == "averaged"
                                            or self.pwm_update != "single"):
            raise ParameterError(
                f"{OWNER}.dead_time_compensation needs model = \"switched\" or "
                f"\"averaged-errors\" and pwm_update = \"single\", got {self.model!r} and "
                f"{self.pwm_update!r}")

    @property
    def samples_per_carrier(self) -> int:
        """Samples (duty-cycle loads) per carrier period: 1 single, 2 double update."""
        return PWM_UPDATES[self.pwm_update]
