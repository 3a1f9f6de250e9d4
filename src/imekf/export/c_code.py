"""The EKF as C99 source: the motor constants and filter settings folded in.

:func:`generate_c` fills the templates shipped in ``imekf/export/templates``
(package data) with the values of one motor and one :class:`EkfConfig`:

- the model constants are those of
  :func:`imekf.estimators.filter_model.filter_constants`, computed in float64
  by the project's own code and written as the shortest literal that gives
  the same number in the chosen precision (float32 constants are the float64
  values rounded once);
- the C code of the model, its Jacobian and the recursion is the expression
  for expression transcription of :mod:`imekf.estimators.filter_model` and
  :mod:`imekf.estimators.ekf_kernel` (the same operations in the same order),
  except that the zero off-diagonal entries of Q and R of an
  :class:`EkfConfig` (both diagonal, R = r I) are folded away; of the kernel's
  general path: the C has the 6-term series and the 2 x 2 update of
  :func:`~imekf.estimators.ekf_kernel.correction`, not the record loop's
  shortcuts (the 4-term series at low |qT|, the two scalar updates for a
  diagonal R), which give the same numbers to rounding;
- the tests run it against :func:`imekf.estimators.ekf.run_ekf`.

The output depends only on its inputs (no dates, no paths): the same motor,
configuration, precision and measured counts give the same files, byte for byte.
"""

from __future__ import annotations

import math
import re
import textwrap
from dataclasses import dataclass, fields
from importlib import resources

import numpy as np

from imekf import __version__
from imekf.errors import ParameterError
from imekf.estimators import ekf_kernel, filter_model
from imekf.estimators.ekf import EkfConfig
from imekf.motor.model import model_coefficients
from imekf.motor.parameters import MotorParameters

PRECISIONS = ("float32", "float64")
"""Working precisions of the generated C (``float`` or ``double``)."""

HEADER = "imekf_ekf.h"
SOURCE = "imekf_ekf.c"
EXAMPLE = "main.c"
MAKEFILE = "Makefile"
FILES = (HEADER, SOURCE, EXAMPLE, MAKEFILE)
"""The files :func:`generate_c` writes, in this order."""

N_STATE_REALS = 5 + 15 + 2
"""Reals in the C state struct: estimate, lower triangle of P, innovation."""

STATUS_CODES = {"OK": ekf_kernel.OK, "NOT_FINITE": ekf_kernel.NOT_FINITE,
                "NOT_POSITIVE_DEFINITE": ekf_kernel.NOT_POSITIVE_DEFINITE,
                "INNOVATION_SINGULAR": ekf_kernel.INNOVATION_SINGULAR}
"""The C status macros IMEKF_EKF_<name> and the kernel codes they must equal."""

_TEMPLATES = {HEADER: "imekf_ekf.h.in", SOURCE: "imekf_ekf.c.in", EXAMPLE: "main.c.in",
              MAKEFILE: "Makefile.in"}


def real_bytes(precision: str) -> int:
    """Bytes of one real in ``precision``."""
    check_precision(precision)
    return 4 if precision == "float32" else 8


def state_bytes(precision: str) -> int:
    """Bytes of ``imekf_ekf_state`` (reals only, so no padding)."""
    return N_STATE_REALS * real_bytes(precision)


def check_precision(precision: str) -> None:
    """Raise :class:`ParameterError` unless ``precision`` is one of :data:`PRECISIONS`."""
    if precision not in PRECISIONS:
        raise ParameterError(f"precision must be one of {', '.join(PRECISIONS)}, "
                             f"got {precision!r}")


def c_literal(value: float, precision: str) -> str:
    """The shortest C literal (without suffix) that parses to ``value`` in ``precision``.

    float64: Python's shortest round-trip repr. float32: ``value`` rounded to
    the nearest float32 once, written with NumPy's shortest float32 repr, so
    that the compiler's decimal-to-float conversion gives that float32 exactly.
    """
    if not math.isfinite(value):
        raise ParameterError(f"cannot write a non-finite constant ({value!r}) into C")
    if precision == "float64":
        text = repr(float(value))
    else:
        largest = float(np.finfo(np.float32).max)
        if abs(value) > largest:
            raise ParameterError(f"the constant {value!r} does not fit float32 (at most "
                                 f"{largest:.4g}): check the motor's values, or export with "
                                 "--precision float64")
        text = np.format_float_scientific(np.float32(value), unique=True, trim="0")
    if "e" not in text and "." not in text:
        text += ".0"
    return text


INSTRUCTIONS_LABEL = "instructions on an emulated Cortex-M4"
"""How the line of the emulated instruction count starts."""


@dataclass(frozen=True)
class MeasuredCounts:
    """Counts printed in the generated header and by ``imekf export-c``.

    Attributes
    ----------
    flops : str
        Floating-point operations per step, with how they were counted (or why not).
    stack : str
        Stack use of the step, from the compiler's ``-fstack-usage`` (or why not), a
        line per target.
    cortex_m4f_object : str
        Section sizes of the Cortex-M4F object and the double-precision helpers it calls
        (or why not); printed by ``imekf export-c``, not in the header.
    cycles : str
        Cycles of a step on the Cortex-M4F estimated from the operation count (or why
        not): an estimate, never a measurement.
    instructions : str
        The line of the instructions of a step counted on an emulated Cortex-M4,
        ``instructions on an emulated Cortex-M4 (<emulator>): ...``, or why not
        (``...: not measured (...)``).
    """

    flops: str = "not measured"
    stack: str = "not measured"
    cortex_m4f_object: str = "not measured"
    cycles: str = "not estimated"
    instructions: str = f"{INSTRUCTIONS_LABEL}: not measured"


def _settings_lines(motor: MotorParameters, config: EkfConfig, precision: str) -> list[str]:
    lines = [
        f"imekf {__version__} export-c: the speed and rotor-flux EKF, {precision}, "
        f"{config.discretization} filter model.",
        "Generated file: regenerate with `imekf export-c` rather than editing it.",
        "",
        f"Motor: {motor.name} ({motor.source})" if getattr(motor, "source", "") else
        f"Motor: {motor.name}",
        f"  Rs = {motor.stator_resistance!r} ohm, Rr = {motor.rotor_resistance!r} ohm, "
        f"Ls = {motor.stator_inductance!r} H, Lr = {motor.rotor_inductance!r} H, "
        f"Lm = {motor.magnetizing_inductance!r} H, p = {motor.pole_pairs}",
        "EKF configuration (SI units, variances per sample):",
    ]
    for f in fields(config):
        note = (" (not in this C: it runs the exact step)"
                if f.name == "zoh_reuse_tolerance" and getattr(config, f.name) else "")
        lines.append(f"  {f.name} = {getattr(config, f.name)!r}{note}")
    return lines


def _wrapped(lines: list[str], width: int = 92) -> list[str]:
    """Lines longer than ``width`` broken at spaces, continued with 4 more spaces."""
    out = []
    for line in lines:
        indent = " " * (len(line) - len(line.lstrip()) + 4)
        out.extend(textwrap.wrap(line, width, subsequent_indent=indent,
                                 break_long_words=False, break_on_hyphens=False) or [""])
    return out


def _comment(lines: list[str], prefix: str = " * ") -> str:
    body = "\n".join((prefix + line).rstrip() for line in _wrapped(lines))
    return "/*\n" + body + "\n */"


def header_lines(motor: MotorParameters, config: EkfConfig, precision: str,
                 counts: MeasuredCounts) -> list[str]:
    """The lines of the header comment of every generated file."""
    return _settings_lines(motor, config, precision) + [
        "Counts:",
        f"  floating-point operations per step: {counts.flops}",
        f"  state: {state_bytes(precision)} bytes (imekf_ekf_state, "
        f"{N_STATE_REALS} x {precision})",
        *(f"  stack, {line}" for line in counts.stack.splitlines()),
        f"  cycles per step, Cortex-M4F: {counts.cycles}",
        f"  {counts.instructions}",
    ]


def _list(values, precision: str) -> str:
    return ", ".join(f"K({c_literal(v, precision)})" for v in values)


def _init_lines(config: EkfConfig, precision: str) -> str:
    """Assignments of x0 and of the lower triangle of P0 = diag(initial_covariance)."""
    lines = [f"    s->x[{i}] = K({c_literal(v, precision)});"
             for i, v in enumerate(config.initial_state)]
    n = 0
    for i in range(5):
        for j in range(i + 1):
            value = config.initial_covariance[i] if i == j else 0.0
            lines.append(f"    s->p[{n}] = K({c_literal(value, precision)});")
            n += 1
    return "\n".join(lines)


def template_text(name: str) -> str:
    """A shipped template by file name (package data)."""
    return (resources.files("imekf.export") / "templates" / _TEMPLATES[name]).read_text(
        encoding="utf-8")


def substitutions(motor: MotorParameters, config: EkfConfig, precision: str,
                  counts: MeasuredCounts) -> dict[str, str]:
    """The values put into the templates' ``@NAME@`` fields."""
    check_precision(precision)
    constants = filter_model.filter_constants(motor.pack(), config.resolved_sample_period)
    xi, eta, b, inv_tau_r, lm, exp_sigma, expm1_sigma, inv_rho = constants
    lit = lambda v: c_literal(v, precision)  # noqa: E731
    lines = header_lines(motor, config, precision, counts)
    return {
        "HEADER_COMMENT": _comment(lines),
        "HEADER_COMMENT_MAKE": "\n".join(("# " + line).rstrip() for line in _wrapped(lines)),
        "PRECISION": precision,
        "SINGLE": "1" if precision == "float32" else "0",
        "REAL": "float" if precision == "float32" else "double",
        "DISCRETIZATION": config.discretization,
        "ZOH": "1" if config.discretization_code == filter_model.ZOH else "0",
        "SAMPLE_PERIOD_PUBLIC": lit(config.resolved_sample_period) + ("f" if precision == "float32"
                                                              else ""),
        "POLE_PAIRS": str(int(motor.pole_pairs)),
        "XI": lit(xi), "ETA": lit(eta), "B": lit(b), "INV_TAU_R": lit(inv_tau_r),
        "LM": lit(lm), "EXP_SIGMA": lit(exp_sigma), "EXPM1_SIGMA": lit(expm1_sigma),
        "INV_RHO": lit(inv_rho), "SAMPLE_PERIOD": lit(config.resolved_sample_period),
        "SERIES_BOUND": lit(filter_model.ZOH_SERIES_BOUND),
        "SHORT_SERIES_BOUND": lit(filter_model.ZOH_SHORT_SERIES_BOUND),
        "RPM_PER_RAD_S": lit(60.0 / (2.0 * math.pi * motor.pole_pairs)),
        # Q of one period, Q_k = q_c T (the config holds densities per second)
        "Q_CURRENT": lit(config.process_noise_per_step[0]),
        "Q_FLUX": lit(config.process_noise_per_step[1]),
        "Q_SPEED": lit(config.process_noise_per_step[2]),
        "R_CURRENT": lit(config.measurement_noise),
        # the speed noise that follows the commanded acceleration (registry.make_workspace)
        "SPEED_NOISE_RULE": "1" if config.speed_noise_follows_acceleration else "0",
        "SPEED_NOISE_ETA": lit(model_coefficients(motor.pack())[1]),
        "SPEED_NOISE_LAG": lit(motor.electrical_from_rpm(config.ramp_lag_budget_rpm)),
        "SPEED_NOISE_FLUX_FLOOR": lit(config.ramp_flux_floor),
        "COSH_M1": _list(filter_model._COSH_M1, precision),
        "SINH_M1": _list(filter_model._SINH_M1, precision),
        "COS_M1": _list(filter_model._COS_M1, precision),
        "SIN_T": _list(filter_model._SIN, precision),
        "INIT": _init_lines(config, precision),
        **{f"STATUS_{name}": str(code) for name, code in STATUS_CODES.items()},
    }


def _fill(text: str, values: dict[str, str]) -> str:
    for key, value in values.items():
        text = text.replace(f"@{key}@", value)
    left = re.search(r"@[A-Z0-9_]+@", text)
    if left:
        raise AssertionError(f"unfilled template field {left.group()}")  # a template bug
    return text


def generate_c(motor: MotorParameters, config: EkfConfig, precision: str = "float32",
               counts: MeasuredCounts | None = None) -> dict[str, str]:
    """The C sources of the filter for one motor and configuration.

    Parameters
    ----------
    motor : MotorParameters
        The filter's model of the motor.
    config : EkfConfig
        Filter settings (sample period in s, noise variances per sample, x0, P0,
        discretization). An unset sample period is the default one
        (:attr:`EkfConfig.resolved_sample_period`), written into the header as such.
    precision : str
        ``"float32"`` or ``"float64"``.
    counts : MeasuredCounts, optional
        Counts to print in the header comments.

    Returns
    -------
    dict
        File name -> text, for the names of :data:`FILES`.
    """
    config = config.with_changes(sample_period=config.resolved_sample_period)
    counts = MeasuredCounts() if counts is None else counts
    values = substitutions(motor, config, precision, counts)
    return {name: _fill(template_text(name), values) for name in FILES}

