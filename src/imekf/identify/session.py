"""Logs in, motor out: the kind of each log, the fits in order, the motor file's values.

Order of the fits: the DC test gives R_s and the inverter's voltage error; the
single-axis test (with them) L_sigma, R_R and L_M; the no-load run L_s, hence
L_M = L_s - L_sigma (preferred to the standstill L_M: the no-load run measures
it at working flux and frequency). A running log with measured speed gives all
four when the designed tests are missing (:mod:`imekf.identify.running`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from imekf.errors import InputDataError, ParameterError
from imekf.identify.checks import KINDS, check_excitation, current_noise, detect_kind
from imekf.identify.circuit import (
    DEFAULT_LEAKAGE_SPLIT,
    LEAKAGE_SPLITS,
    SPLIT_DESCRIPTIONS,
    Estimate,
    InverseGamma,
)
from imekf.identify.designed import (
    MIN_ACCELERATION_SPAN,
    TestFit,
    fit_dc,
    fit_mechanics,
    fit_no_load,
    fit_single_axis,
    pole_pairs_from_speed,
)
from imekf.io.logs import LoggedData
from imekf.motor.parameters import MotorParameters, RatedValues

INVERSE_GAMMA_KEYS = ("stator_resistance", "rotor_resistance", "leakage_inductance",
                      "magnetizing_inductance")
"""The four parameters the terminals determine (:class:`InverseGamma` fields)."""
MISFIT = 4.0
"""A fit whose residual RMS exceeds this x the sensor noise of its log is reported
as not describing the log (the no-load fit, whose model current carries the noise
through the current controller, sits at about 2.5 x on the paper's motor)."""


@dataclass(frozen=True)
class Identification:
    """The result of :func:`identify`.

    Attributes
    ----------
    fits : tuple of TestFit
        One per log, in the order fitted.
    parameters : dict of str to Estimate
        The inverse-Gamma set (:data:`INVERSE_GAMMA_KEYS`) with 95 % intervals,
        plus ``voltage_error`` (V) when a DC test was given.
    origin : dict of str to str
        For each parameter, the log kind it comes from.
    circuit : InverseGamma
        The values of ``parameters``.
    motor : MotorParameters
        The motor file's content (T circuit by ``split``).
    split : str
        The leakage split (:data:`imekf.identify.circuit.LEAKAGE_SPLITS`).
    notes : tuple of str
        Where the non-electrical values come from, the split, warnings.
    """

    fits: tuple[TestFit, ...]
    parameters: dict[str, Estimate]
    origin: dict[str, str]
    circuit: InverseGamma
    motor: MotorParameters = field(repr=False)
    split: str = DEFAULT_LEAKAGE_SPLIT
    notes: tuple[str, ...] = ()

    @property
    def poorly_determined(self) -> list[str]:
        """Names of the parameters whose 95 % interval is wider than 10 %."""
        return [k for k in INVERSE_GAMMA_KEYS if not self.parameters[k].well_determined]


def log_kinds(logs: Sequence[LoggedData], kinds: Sequence[str | None] | None = None
              ) -> list[str]:
    """The kind of each log: given, or found from its content (after the excitation check)."""
    kinds = [None] * len(logs) if kinds is None else list(kinds)
    if len(kinds) != len(logs):
        raise ParameterError(f"{len(kinds)} kinds for {len(logs)} logs")
    found = []
    for log, kind in zip(logs, kinds, strict=True):
        check_excitation(log)
        if kind is not None and kind not in KINDS:
            raise ParameterError(f"test kind must be one of {', '.join(KINDS)}, got {kind!r}")
        found.append(detect_kind(log) if kind is None else kind)
    seen = set()
    for log, kind in zip(logs, found, strict=True):
        if kind in seen:
            raise InputDataError(f"{log.source}: a second log of kind {kind!r}; give one "
                                 "log per test")
        seen.add(kind)
    return found


def can_give_mechanics(log: LoggedData) -> bool:
    """True if a (no-load) log has a speed column with a start-up in it."""
    speed = log.measured_speed_rpm
    return speed is not None and bool(
        np.ptp(speed) >= MIN_ACCELERATION_SPAN * max(np.max(np.abs(speed)), 1e-9))


def needs_pole_pairs(kinds: Sequence[str], logs: Sequence[LoggedData]) -> bool:
    """True if the pole pairs must come from the user (no rotating log with speed)."""
    return not any(k in ("no-load", "running") and log.measured_speed_rpm is not None
                   for k, log in zip(kinds, logs, strict=True))


def identify(
    logs: Sequence[LoggedData],
    kinds: Sequence[str | None] | None = None,
    *,
    pole_pairs: int | None = None,
    inertia: float | None = None,
    friction: float | None = None,
    rated: RatedValues | None = None,
    split: str = DEFAULT_LEAKAGE_SPLIT,
    name: str = "identified",
    progress: Callable[[str], None] | None = None,
) -> Identification:
    """Identify a motor from test logs.

    Parameters
    ----------
    logs : sequence of LoggedData
        One log per test (DC, single-axis, no-load, running).
    kinds : sequence of str or None, optional
        The kind of each log (:data:`imekf.identify.checks.KINDS`); None:
        found from the content.
    pole_pairs : int, optional
        Needed unless a rotating log has a ``speed_rpm`` column.
    inertia : float, optional
        kg m^2; None: from the start-up of a no-load log with ``speed_rpm``
        (:func:`imekf.identify.designed.fit_mechanics`), else an error.
    friction : float, optional
        N m s / rad; None: from that fit too, else zero (not identified).
    rated : RatedValues, optional
        The nameplate to copy into the motor file.
    split : str
        Leakage split of the T circuit (:data:`imekf.identify.circuit.LEAKAGE_SPLITS`).
    name : str
        The motor's name.
    progress : callable, optional
        Called with a description before each fit.

    Raises
    ------
    InputDataError
        A log without excitation, a dead phase, a test too short, or a set of
        logs that does not determine the four parameters.
    """
    if split not in LEAKAGE_SPLITS:
        raise ParameterError(f"leakage split must be one of {', '.join(LEAKAGE_SPLITS)}, "
                             f"got {split!r}")
    found = log_kinds(logs, kinds)
    by_kind = dict(zip(found, logs, strict=True))
    fits: list[TestFit] = []
    params: dict[str, Estimate] = {}
    origin: dict[str, str] = {}
    notes: list[str] = []

    def say(kind: str) -> None:
        if progress is not None:
            progress(f"{kind} test {by_kind[kind].source}")

    def take(fit: TestFit, keys: Sequence[str]) -> None:
        for key in keys:
            if key in fit.parameters and key not in params:
                params[key] = fit.parameters[key]
                origin[key] = fit.kind

    if pole_pairs is None:
        for kind in ("no-load", "running"):
            if kind in by_kind:
                pole_pairs = pole_pairs_from_speed(by_kind[kind])
                if pole_pairs is not None:
                    notes.append(f"pole pairs {pole_pairs} from the speed in {kind} log "
                                 f"{by_kind[kind].source}")
                    break
    if pole_pairs is None:
        raise InputDataError("the pole pairs are not in the logs (no rotating log with a "
                             "speed_rpm column): give --pole-pairs")

    if "dc" in by_kind:
        say("dc")
        dc = fit_dc(by_kind["dc"])
        fits.append(dc)
        take(dc, ("stator_resistance", "voltage_error"))
    if "single-axis" in by_kind:
        rs = params.get("stator_resistance")
        u0 = params.get("voltage_error")
        say("single-axis")
        sa = fit_single_axis(by_kind["single-axis"], None if rs is None else rs.value,
                             0.0 if u0 is None else u0.value)
        fits.append(sa)
        take(sa, ("stator_resistance", "voltage_error", "leakage_inductance",
                  "rotor_resistance"))
        standstill_lm = sa.parameters["magnetizing_inductance"]
    else:
        standstill_lm = None
    if "running" in by_kind:
        from imekf.identify.running import fit_running

        say("running")
        run = fit_running(by_kind["running"], pole_pairs)
        fits.append(run)
        take(run, ("stator_resistance", "leakage_inductance", "rotor_resistance"))
        if "no-load" not in by_kind and standstill_lm is None:
            take(run, ("magnetizing_inductance",))
    if "no-load" in by_kind:
        say("no-load")
        nl = fit_no_load(by_kind["no-load"], params.get("leakage_inductance"),
                         _value(params.get("rotor_resistance")),
                         _value(params.get("stator_resistance")), pole_pairs)
        fits.append(nl)
        take(nl, ("magnetizing_inductance",))
    if "magnetizing_inductance" not in params and standstill_lm is not None:
        params["magnetizing_inductance"] = standstill_lm
        origin["magnetizing_inductance"] = "single-axis"
    missing = [k for k in INVERSE_GAMMA_KEYS if k not in params]
    if missing:
        raise InputDataError(
            f"the logs ({', '.join(found)}) do not determine {', '.join(missing)}: give a "
            "single-axis standstill test (and a DC test, a no-load run) or a running log "
            "with speed"
        )
    for fit in fits:
        noise = current_noise(by_kind[fit.kind].stator_current)
        if fit.residual_rms > MISFIT * max(noise, 1e-6):
            notes.append(
                f"WARNING: the {fit.kind} fit leaves a residual of {fit.residual_rms:.3g} A "
                f"RMS against {noise:.3g} A of sensor noise in {fit.source}: the model does "
                "not describe this log well; treat its values with care"
            )
    circuit = InverseGamma(**{k: params[k].value for k in INVERSE_GAMMA_KEYS})
    nl_log = by_kind.get("no-load")
    if (inertia is None or friction is None) and nl_log is not None \
            and can_give_mechanics(nl_log):
        mech = fit_mechanics(nl_log, circuit, pole_pairs)
        for key, given in (("inertia", inertia), ("friction", friction)):
            if given is None:
                params[key] = mech[key]
                origin[key] = "no-load"
        inertia = mech["inertia"].value if inertia is None else inertia
        friction = mech["friction"].value if friction is None else friction
        notes.append(f"inertia and friction from the start-up in {nl_log.source} (load "
                     "torque taken as zero)")
    if inertia is None:
        raise InputDataError("the inertia is not in the logs (no no-load log with speed_rpm "
                             "and a start-up): give --inertia")
    if not inertia > 0:
        raise InputDataError(f"the identified inertia {inertia:.3g} kg m^2 is not positive: "
                             "give --inertia")
    friction = 0.0 if friction is None else max(friction, 0.0)
    notes.append(f"leakage split {split}: {SPLIT_DESCRIPTIONS[split]}")
    notes.append("terminal quantities determine only the four inverse-Gamma parameters; "
                 "the split is an assumption and changes no current, only the flux scale")
    sources = ", ".join(f"{f.kind} {f.source}" for f in fits)
    motor = circuit.motor(name=name, pole_pairs=int(pole_pairs), inertia=inertia,
                          friction=friction, split=split, rated=rated,
                          source=f"imekf identify from {sources}")
    return Identification(fits=tuple(fits), parameters=params, origin=origin, circuit=circuit,
                          motor=motor, split=split, notes=tuple(notes))


def _value(estimate: Estimate | None) -> float | None:
    return None if estimate is None else estimate.value
