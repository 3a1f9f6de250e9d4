"""Logs in, motor out: the kind of each log, the fits in order, the motor file's values.

Order of the fits: the DC test gives R_s and the inverter's voltage error; the
single-axis test (with them) L_sigma, R_R and L_M; the no-load run L_s, hence
L_M = L_s - L_sigma (preferred to the standstill L_M: the no-load run measures
it at working flux and frequency). No-load runs at several fluxes give the magnetising
curve; then the single-axis test is fitted again with the curve in its model (its
flux crosses the knee) and the curve again with that L_sigma, until L_sigma settles
(:data:`SATURATION_PASSES`). A running log with measured speed gives all
four when the designed tests are missing (:mod:`imekf.identify.running`).
"""

from __future__ import annotations

import contextlib
import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from imekf.errors import ImekfError, InputDataError, ParameterError
from imekf.identify.checks import (
    KINDS,
    STANDSTILL_KINDS,
    check_excitation,
    check_kind,
    check_length,
    current_noise,
    detect_kind,
    failed_dc_test,
)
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
from imekf.identify.inverter_curve import InverterCurve
from imekf.identify.saturation import MagnetisingPoint, fit_saturation, magnetising_point
from imekf.logs.reading import LoggedData
from imekf.motor.parameters import MotorParameters, RatedValues, SaturationCurve

INVERSE_GAMMA_KEYS = ("stator_resistance", "rotor_resistance", "leakage_inductance",
                      "magnetizing_inductance")
"""The four parameters the terminals determine (:class:`InverseGamma` fields)."""
MAX_POLE_PAIRS = 1000
"""Most pole pairs a motor is given (``--pole-pairs``) or found to have."""
PLAUSIBLE_CIRCUIT = (1e-6, 1e6)
"""Range of every inverse-Gamma value (ohm, H) of a motor from watts to megawatts; a fit
beyond it has run off on a log that holds no such test."""
LM_AGREEMENT = 3.0
"""L_M of the no-load run and of the single-axis test further apart than this factor are
reported (saturation alone moves it by tens of percent)."""
SATURATION_PASSES = 4
"""Most refits of the single-axis test with the magnetising curve (and of the curve
with its L_sigma); they stop when L_sigma moves less than :data:`SATURATION_SETTLED`."""
SATURATION_SETTLED = 1e-4
"""Relative change of L_sigma between passes below which the refits stop."""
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
        plus ``voltage_error`` (V) when a DC test was given, and
        ``inverter_voltage_error`` (u_0 per leg, V) and ``inverter_sign_current``
        (i_c, A) when it had three or more levels (:attr:`inverter_curve`).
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
    magnetising_points : tuple of MagnetisingPoint
        With several no-load runs, one point (flux, L_M) per run; the curve fitted
        through them is ``motor.saturation``.
    """

    fits: tuple[TestFit, ...]
    parameters: dict[str, Estimate]
    origin: dict[str, str]
    circuit: InverseGamma
    motor: MotorParameters = field(repr=False)
    split: str = DEFAULT_LEAKAGE_SPLIT
    notes: tuple[str, ...] = ()
    magnetising_points: tuple[MagnetisingPoint, ...] = ()

    @property
    def inverter_curve(self) -> InverterCurve | None:
        """The inverter's voltage-error curve of a DC test at three or more levels, or None."""
        return next((f.inverter_curve for f in self.fits if f.inverter_curve is not None), None)

    @property
    def poorly_determined(self) -> list[str]:
        """Names of the parameters whose 95 % interval is wider than 10 %."""
        return [k for k in INVERSE_GAMMA_KEYS if not self.parameters[k].well_determined]


@contextlib.contextmanager
def numeric_guard(log: LoggedData, what: str) -> Iterator[None]:
    """Turn a numerical breakdown on a log into an :class:`InputDataError` naming it.

    Inside the block NumPy's overflow, division by zero and invalid operations raise
    (and so do RuntimeWarnings): a degenerate log (too short, constant, of another
    kind) that drives a fit off to infinity is refused with the log's name instead of
    printing warnings or surfacing as a traceback. Errors that name no file (a
    non-finite estimate) get the log's name.
    """
    try:
        with np.errstate(divide="raise", over="raise", invalid="raise"), \
                warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            yield
    except InputDataError:
        raise
    except ParameterError as exc:
        raise InputDataError(f"{log.source}: the {what} gives no usable values ({exc}); "
                             "is the log what it is taken for?") from None
    except ImekfError:
        raise
    except (ArithmeticError, ValueError, np.linalg.LinAlgError, RuntimeWarning) as exc:
        reason = str(exc) or type(exc).__name__
        raise InputDataError(
            f"{log.source}: the {what} breaks down on this log ({reason}): it holds no "
            f"usable test of that kind ({log.time.size} rows, "
            f"{log.time.size * log.sample_period:.3g} s; see docs/identify.md)"
        ) from None


def log_kinds(logs: Sequence[LoggedData], kinds: Sequence[str | None] | None = None
              ) -> list[str]:
    """The kind of each log: given, or found from its content.

    One log per kind, except no-load runs (one per flux level: the magnetising curve).
    Every log must hold :data:`~imekf.identify.checks.MIN_LOG_ROWS` rows and an
    excitation; a given kind must suit the log (standstill or rotating,
    :func:`~imekf.identify.checks.check_kind`); a log found to be a single-axis
    test that looks like an unusable DC test (one level, levels held too briefly)
    is refused with that reason, not taken for a second single-axis test.

    Raises
    ------
    InputDataError
        Naming the log that is wrong and why, or the two logs of one kind.
    """
    kinds = [None] * len(logs) if kinds is None else list(kinds)
    if len(kinds) != len(logs):
        raise ParameterError(f"{len(kinds)} kinds for {len(logs)} logs")
    found = []
    for log, kind in zip(logs, kinds, strict=True):
        if kind is not None and kind not in KINDS:
            raise ParameterError(f"test kind must be one of {', '.join(KINDS)}, got {kind!r}")
        check_length(log)
        with numeric_guard(log, "check of its kind"):
            check_excitation(log)
            if kind is not None:
                check_kind(log, kind)
                found.append(kind)
                continue
            guessed = detect_kind(log)
            if guessed in STANDSTILL_KINDS:
                check_kind(log, guessed)
            if guessed == "single-axis":
                trouble = failed_dc_test(log)
                if trouble is not None:
                    raise InputDataError(
                        f"{log.source}: {trouble} (if it is a single-axis test, say so with "
                        "--test single-axis)")
            found.append(guessed)
    first: dict[str, LoggedData] = {}
    for log, kind, given in zip(logs, found, kinds, strict=True):
        if kind == "no-load":  # several: one per flux level, the magnetising curve
            first.setdefault(kind, log)
            continue
        if kind in first and given is not None:
            raise InputDataError(f"{log.source}: a second log given as {kind!r} "
                                 f"({first[kind].source} is one too); give one log per test")
        if kind in first:
            raise InputDataError(f"{first[kind].source} and {log.source} both look like a "
                                 f"{kind} test (kinds found from the content); give one log "
                                 "per test, or each log's kind with --test")
        first[kind] = log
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
    for key, value, positive in (("inertia", inertia, True), ("friction", friction, False)):
        if value is not None and not (isinstance(value, (int, float))
                                      and not isinstance(value, bool) and math.isfinite(value)
                                      and (value > 0 if positive else value >= 0)):
            raise ParameterError(f"{key} must be a {'positive' if positive else 'non-negative'}"
                                 f" finite number, got {value!r}")
    if pole_pairs is not None and not (isinstance(pole_pairs, int) and not
                                       isinstance(pole_pairs, bool)
                                       and 1 <= pole_pairs <= MAX_POLE_PAIRS):
        raise ParameterError(f"pole_pairs must be an integer from 1 to {MAX_POLE_PAIRS}, got "
                             f"{pole_pairs!r}")
    found = log_kinds(logs, kinds)
    by_kind: dict[str, LoggedData] = {}
    for kind, log in zip(found, logs, strict=True):
        by_kind.setdefault(kind, log)
    flux_levels = [log for kind, log in zip(found, logs, strict=True) if kind == "no-load"]
    if len(flux_levels) > 1 and split != "inverse-gamma":
        raise InputDataError(
            f"{len(flux_levels)} no-load runs ({', '.join(log.source for log in flux_levels)})"
            " give the magnetising curve, which the motor file holds for the inverse-Gamma "
            "circuit only: give --split inverse-gamma")
    names = ", ".join(f"{k} {log.source}" for k, log in zip(found, logs, strict=True))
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

    def fitted(kind: str, fit: Callable[..., TestFit], *args) -> TestFit:
        say(kind)
        with numeric_guard(by_kind[kind], f"{kind} fit"):
            result = fit(by_kind[kind], *args)
        fits.append(result)
        return result

    if pole_pairs is None:
        for kind in ("no-load", "running"):
            if kind in by_kind:
                with numeric_guard(by_kind[kind], "pole pairs from its speed"):
                    pole_pairs = pole_pairs_from_speed(by_kind[kind])
                if pole_pairs is not None and pole_pairs > MAX_POLE_PAIRS:
                    raise InputDataError(
                        f"{by_kind[kind].source}: its stator frequency and speed_rpm give "
                        f"{pole_pairs} pole pairs (more than {MAX_POLE_PAIRS}): is speed_rpm "
                        "the shaft speed in r/min?")
                if pole_pairs is not None:
                    notes.append(f"pole pairs {pole_pairs} from the speed in {kind} log "
                                 f"{by_kind[kind].source}")
                    break
    if pole_pairs is None:
        raise InputDataError(f"the pole pairs are not in the logs ({names}: no rotating log "
                             "with a speed_rpm column that turns): give --pole-pairs")

    if "dc" in by_kind:
        dc = fitted("dc", fit_dc)
        take(dc, ("stator_resistance", "voltage_error", "inverter_voltage_error",
                  "inverter_sign_current"))
    if "single-axis" in by_kind:
        rs = params.get("stator_resistance")
        u0 = params.get("voltage_error")
        curve = next((f.inverter_curve for f in fits if f.kind == "dc"), None)
        sa = _single_axis(by_kind, fitted, None if rs is None else rs.value,
                          0.0 if u0 is None else u0.value, curve)
        take(sa, ("stator_resistance", "voltage_error", "leakage_inductance",
                  "rotor_resistance"))
        standstill_lm = sa.parameters["magnetizing_inductance"]
    else:
        standstill_lm = None
    if "running" in by_kind:
        from imekf.identify.running import fit_running

        run = fitted("running", fit_running, pole_pairs)
        _check_plausible(run, by_kind["running"])
        take(run, ("stator_resistance", "leakage_inductance", "rotor_resistance"))
        if "no-load" not in by_kind and standstill_lm is None:
            take(run, ("magnetizing_inductance",))
    inverter = next((f.inverter_curve for f in fits if f.kind == "dc"), None)
    saturation, points = None, ()
    if len(flux_levels) > 1:
        saturation, points = _magnetising_curve(flux_levels, params, progress, inverter)
        notes.append(f"magnetising curve from the {len(points)} no-load runs; "
                     f"magnetizing_inductance is that of {flux_levels[0].source} (the first)")
        if origin.get("leakage_inductance") == "single-axis":
            saturation, points = _with_saturated_single_axis(
                by_kind["single-axis"], flux_levels, fits, params, origin, notes, saturation,
                inverter, progress)
    if "no-load" in by_kind:
        leakage = origin.get("leakage_inductance")
        source = (f"the {leakage} test {by_kind[leakage].source}" if leakage
                  else "the standstill test")
        nl = fitted("no-load", fit_no_load, params.get("leakage_inductance"),
                    _value(params.get("rotor_resistance")),
                    _value(params.get("stator_resistance")), pole_pairs, source,
                    inverter)
        _check_plausible(nl, by_kind["no-load"])
        take(nl, ("magnetizing_inductance",))
        if standstill_lm is not None and "magnetizing_inductance" in nl.parameters:
            ratio = nl.parameters["magnetizing_inductance"].value / standstill_lm.value
            if not 1 / LM_AGREEMENT <= ratio <= LM_AGREEMENT:
                notes.append(
                    f"WARNING: L_M of the no-load run {by_kind['no-load'].source} is "
                    f"{ratio:.3g} x that of the single-axis test "
                    f"{by_kind['single-axis'].source}: do the logs belong to one motor, "
                    "each scaled right?")
    if "magnetizing_inductance" not in params and standstill_lm is not None:
        params["magnetizing_inductance"] = standstill_lm
        origin["magnetizing_inductance"] = "single-axis"
    missing = [k for k in INVERSE_GAMMA_KEYS if k not in params]
    if missing:
        raise InputDataError(
            f"the logs ({names}) do not determine {', '.join(missing)}: give a "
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
    for key in INVERSE_GAMMA_KEYS:
        value = params[key].value
        low, high = PLAUSIBLE_CIRCUIT
        if not low <= value <= high:
            log = by_kind[origin[key]]
            raise InputDataError(
                f"{log.source}: the {origin[key]} fit gives {key} = {value:.3g} "
                f"{params[key].unit}, beyond any motor ({low:g} to {high:g}): the log holds "
                f"no usable {origin[key]} test")
    circuit = InverseGamma(**{k: params[k].value for k in INVERSE_GAMMA_KEYS})
    nl_log = by_kind.get("no-load")
    if (inertia is None or friction is None) and nl_log is not None \
            and can_give_mechanics(nl_log):
        with numeric_guard(nl_log, "fit of inertia and friction"):
            mech = fit_mechanics(nl_log, circuit, pole_pairs, saturation)
        for key, given in (("inertia", inertia), ("friction", friction)):
            if given is None:
                params[key] = mech[key]
                origin[key] = "no-load"
        inertia = mech["inertia"].value if inertia is None else inertia
        friction = mech["friction"].value if friction is None else friction
        notes.append(f"inertia and friction from the start-up in {nl_log.source} (load "
                     "torque taken as zero)")
        if not inertia > 0:
            raise InputDataError(f"{nl_log.source}: the inertia identified from its start-up "
                                 f"({inertia:.3g} kg m^2) is not positive: give --inertia")
        if friction < 0:
            notes.append(f"the friction identified from {nl_log.source} ({friction:.3g} N m "
                         "s/rad) is negative: zero written")
            friction = 0.0
    if inertia is None:
        raise InputDataError(f"the inertia is not in the logs ({names}: no no-load log with "
                             "speed_rpm and a start-up): give --inertia")
    friction = 0.0 if friction is None else friction
    notes.append(f"leakage split {split}: {SPLIT_DESCRIPTIONS[split]}")
    notes.append("terminal quantities determine only the four inverse-Gamma parameters; "
                 "the split is an assumption and changes no current, only the flux scale")
    sources = ", ".join(f"{f.kind} {f.source}" for f in fits)
    try:
        motor = circuit.motor(name=name, pole_pairs=int(pole_pairs), inertia=inertia,
                              friction=friction, split=split, rated=rated,
                              source=f"imekf identify from {sources}")
        if saturation is not None:
            motor = motor.with_changes(saturation=saturation)
    except (ParameterError, ArithmeticError) as exc:
        raise InputDataError(f"the logs ({names}) give no valid motor: {exc}") from None
    return Identification(fits=tuple(fits), parameters=params, origin=origin, circuit=circuit,
                          motor=motor, split=split, notes=tuple(notes),
                          magnetising_points=points)


def _magnetising_curve(logs: Sequence[LoggedData], params: dict[str, Estimate],
                       progress: Callable[[str], None] | None,
                       inverter: InverterCurve | None = None
                       ) -> tuple[SaturationCurve, tuple[MagnetisingPoint, ...]]:
    """The point of each no-load run (L_sigma identified; the DC test's inverter curve
    removed from the voltage when there is one) and the curve."""
    if "stator_resistance" not in params or "leakage_inductance" not in params:
        raise InputDataError(f"{', '.join(log.source for log in logs)}: the magnetising "
                             "curve needs R_s and L_sigma: give a DC and a single-axis test")
    points = []
    for log in logs:
        if progress is not None:
            progress(f"magnetising point {log.source}")
        with numeric_guard(log, "magnetising point"):
            points.append(magnetising_point(log, params["leakage_inductance"], inverter))
    with numeric_guard(logs[0], "magnetising curve"):
        curve = fit_saturation(points)
    return curve, tuple(points)


def _with_saturated_single_axis(
    log: LoggedData, flux_levels: Sequence[LoggedData], fits: list[TestFit],
    params: dict[str, Estimate], origin: dict[str, str], notes: list[str],
    saturation: SaturationCurve, inverter: InverterCurve | None,
    progress: Callable[[str], None] | None,
) -> tuple[SaturationCurve, tuple[MagnetisingPoint, ...]]:
    """The single-axis test refitted with the magnetising curve and the curve with its
    L_sigma, in turn, until L_sigma settles (``fits``, ``params``, ``origin`` and
    ``notes`` updated in place); the last curve and its points."""
    rs = params["stator_resistance"].value if origin["stator_resistance"] == "dc" else None
    u0 = params["voltage_error"].value if origin.get("voltage_error") == "dc" else 0.0
    points: tuple[MagnetisingPoint, ...] = ()
    passes = 0
    while passes < SATURATION_PASSES:
        passes += 1
        if progress is not None:
            progress(f"single-axis test {log.source} with the magnetising curve")
        with numeric_guard(log, "single-axis fit with the magnetising curve"):
            refit = fit_single_axis(log, rs, u0, inverter, saturation)
        _check_plausible(refit, log)
        before = params["leakage_inductance"].value
        for key, value in refit.parameters.items():
            if origin.get(key) == "single-axis":
                params[key] = value
        fits[:] = [refit if f.kind == "single-axis" else f for f in fits]
        saturation, points = _magnetising_curve(flux_levels, params, progress, inverter)
        change = abs(params["leakage_inductance"].value / before - 1.0)
        if change < SATURATION_SETTLED:
            break
    notes.append(f"single-axis test {log.source} fitted with the magnetising curve in its "
                 f"model, the curve with its L_sigma ({passes} passes)")
    return saturation, points


def _implausible(fit: TestFit) -> str | None:
    """The first value of a fit beyond :data:`PLAUSIBLE_CIRCUIT`, described, or None."""
    low, high = PLAUSIBLE_CIRCUIT
    for key in (*INVERSE_GAMMA_KEYS, "stator_inductance"):
        estimate = fit.parameters.get(key)
        if estimate is not None and not low <= estimate.value <= high:
            return f"{key} = {estimate.value:.3g} {estimate.unit}"
    return None


def _check_plausible(fit: TestFit, log: LoggedData) -> None:
    found = _implausible(fit)
    if found is not None:
        low, high = PLAUSIBLE_CIRCUIT
        raise InputDataError(f"{log.source}: the {fit.kind} fit gives {found}, beyond any "
                             f"motor ({low:g} to {high:g}): the log holds no usable "
                             f"{fit.kind} test (or is wrongly scaled)")


def _single_axis(by_kind: dict, fitted: Callable[..., TestFit], rs: float | None,
                 u0: float, curve: InverterCurve | None = None) -> TestFit:
    """The single-axis fit with the DC test's R_s and voltage error (its curve if it has
    one); if it fails or runs
    beyond any motor with them but works without them, the two logs are named as not
    fitting together (either may be the one of another motor or wrongly scaled)."""
    log = by_kind["single-axis"]
    try:
        fit = fitted("single-axis", fit_single_axis, rs, u0, curve)
        problem = None if _implausible(fit) is None else fit
    except InputDataError as exc:
        problem = exc
    if problem is None:
        return fit
    if rs is not None:
        try:
            with numeric_guard(log, "single-axis fit"):
                alone = fit_single_axis(log)
        except InputDataError:
            alone = None
        if alone is not None and _implausible(alone) is None:
            dc = by_kind["dc"].source
            own = alone.parameters["stator_resistance"].value
            raise InputDataError(
                f"{dc} and {log.source} do not fit together: the single-axis test "
                f"{log.source} fits alone (R_s {own:.4g} ohm) but not with the R_s "
                f"({rs:.4g} ohm) and voltage error ({u0:.3g} V) of the DC test {dc}: are "
                "both logs of one motor, each scaled right?")
    if isinstance(problem, InputDataError):
        raise problem
    _check_plausible(problem, log)
    return problem


def _value(estimate: Estimate | None) -> float | None:
    return None if estimate is None else estimate.value
