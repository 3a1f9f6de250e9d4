"""Floating-point operations per EKF step, counted by running the step on counting numbers.

Both counts are measured, not estimated from the source:

- the Python kernel's: :func:`count_python_step` runs one step of
  :mod:`imekf.estimators.ekf_kernel` (model, covariance prediction,
  correction, status, as :func:`~imekf.estimators.ekf_kernel.ekf_step` does)
  as plain Python (``NUMBA_DISABLE_JIT=1``, in a child process) on
  :class:`CountedReal` numbers, the ``complex`` of the filter models replaced
  by :class:`CountedComplex` (a complex product is 4 products and 2 sums);
- the generated C's: :func:`count_c_step` compiles the C as C++ with
  ``imekf_real`` a class that counts its operations (template
  ``flopcount.cpp``) and runs one step.

Counted: additions and subtractions, multiplications, divisions, square roots
(the flops); expm1, sin and cos separately as library calls. Not counted:
negations, comparisons, fabs, copysign. The per-record constants of
:func:`~imekf.estimators.filter_model.filter_constants` are not part of a step.
A step normally takes the power-series path of the ZOH model; at large
|omega_r T| it takes the closed forms (``closed_form=True``).

Counted is the step's path, the one the C transcribes: with R diagonal the two
scalar updates of :func:`~imekf.estimators.ekf_kernel.sequential_correction`
(:func:`~imekf.estimators.ekf_kernel.update`), and the ZOH model's 4-term power
series below :data:`~imekf.estimators.filter_model.ZOH_SHORT_SERIES_BOUND` (the
counted speed, 150 electrical rad/s, is below it).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
from collections import Counter
from importlib import resources
from pathlib import Path

from imekf.errors import ImekfError

KINDS = ("add", "mul", "div", "sqrt", "call")
"""Counted kinds; flops are the first four."""

CLOSED_FORM_SPEED = 1.0e5
"""Electrical rad/s of the state used to count the closed-form path (|omega T / 2| = 5 at
100 us, far beyond the series bound)."""

_COUNTS: Counter = Counter()


def flops_of(counts: dict[str, int]) -> int:
    """Additions, multiplications, divisions and square roots of a count."""
    return sum(counts.get(k, 0) for k in ("add", "mul", "div", "sqrt"))


def _value(v):
    return v.v if isinstance(v, CountedReal) else v


class CountedReal:
    """A float that counts the arithmetic done with it in :data:`_COUNTS`."""

    __slots__ = ("v",)

    def __init__(self, v):
        self.v = float(_value(v))

    def _op(self, kind, result):
        _COUNTS[kind] += 1
        return CountedReal(result)

    def __add__(self, o):
        return self._op("add", self.v + _value(o))

    __radd__ = __add__

    def __sub__(self, o):
        return self._op("add", self.v - _value(o))

    def __rsub__(self, o):
        return self._op("add", _value(o) - self.v)

    def __mul__(self, o):
        if isinstance(o, CountedComplex):
            return o * self
        return self._op("mul", self.v * _value(o))

    __rmul__ = __mul__

    def __truediv__(self, o):
        return self._op("div", self.v / _value(o))

    def __rtruediv__(self, o):
        return self._op("div", _value(o) / self.v)

    def __neg__(self):
        return CountedReal(-self.v)

    def __abs__(self):
        return CountedReal(abs(self.v))

    def __lt__(self, o):
        return self.v < _value(o)

    def __le__(self, o):
        return self.v <= _value(o)

    def __gt__(self, o):
        return self.v > _value(o)

    def __ge__(self, o):
        return self.v >= _value(o)

    def __eq__(self, o):
        return self.v == _value(o)

    def __hash__(self):
        return hash(self.v)

    def __float__(self):
        return self.v


class CountedComplex:
    """complex(re, im) on :class:`CountedReal` parts: its operations count as real ones."""

    __slots__ = ("real", "imag")

    def __init__(self, re=0.0, im=0.0):
        self.real = re if isinstance(re, CountedReal) else CountedReal(re)
        self.imag = im if isinstance(im, CountedReal) else CountedReal(im)

    def __add__(self, o):
        if isinstance(o, CountedComplex):
            return CountedComplex(self.real + o.real, self.imag + o.imag)
        return CountedComplex(self.real + o, self.imag)

    __radd__ = __add__

    def __sub__(self, o):
        if isinstance(o, CountedComplex):
            return CountedComplex(self.real - o.real, self.imag - o.imag)
        return CountedComplex(self.real - o, self.imag)

    def __rsub__(self, o):
        return CountedComplex(o - self.real, -self.imag)

    def __mul__(self, o):
        if isinstance(o, CountedComplex):
            return CountedComplex(self.real * o.real - self.imag * o.imag,
                                  self.real * o.imag + self.imag * o.real)
        # a real times a complex: Numba converts the real, so a full product
        return self * CountedComplex(o, 0.0)

    __rmul__ = __mul__

    def __neg__(self):
        return CountedComplex(-self.real, -self.imag)

    def conjugate(self):
        return CountedComplex(self.real, -self.imag)


class _CountedMath:
    """The functions of :mod:`math` the filter models call, counting."""

    @staticmethod
    def sqrt(x):
        _COUNTS["sqrt"] += 1
        return CountedReal(math.sqrt(_value(x)))

    @staticmethod
    def copysign(x, y):
        return CountedReal(math.copysign(_value(x), _value(y)))

    def __getattr__(self, name):
        function = getattr(math, name)
        if name in ("expm1", "sin", "cos", "exp"):
            def counted(*args):
                _COUNTS["call"] += 1
                return CountedReal(function(*(_value(a) for a in args)))
            return counted
        return function


def _count_in_this_process(discretization: str, closed_form: bool) -> dict[str, int]:
    """One step of the kernel on counting numbers (needs ``NUMBA_DISABLE_JIT=1``)."""
    from imekf.estimators import ekf_kernel, filter_model
    from imekf.estimators.ekf import EkfConfig
    from imekf.motor.motor_file import load_motor

    if not os.environ.get("NUMBA_DISABLE_JIT") == "1":
        raise RuntimeError("counting needs NUMBA_DISABLE_JIT=1")
    filter_model.complex = CountedComplex
    filter_model.math = _CountedMath()
    config = EkfConfig(discretization=discretization)
    motor = load_motor("motulator-2.2kw")
    C = CountedReal
    constants = tuple(C(c) for c in filter_model.filter_constants(motor.pack(),
                                                                  config.resolved_sample_period))
    q = tuple(C(v) for v in ekf_kernel.lower_triangle(config.process_noise))
    R = config.measurement_covariance
    r = (C(R[0, 0]), C(R[1, 0]), C(R[1, 1]))
    w = CLOSED_FORM_SPEED if closed_form else 150.0
    x = (C(1.0), C(-0.5), C(0.6), C(0.3), C(w))
    p = tuple(C(v) for v in ekf_kernel.lower_triangle(config.initial_covariance_matrix))
    _COUNTS.clear()
    x, p = ekf_kernel._prediction(x, p, C(100.0), C(-40.0), q, constants,
                                  C(config.resolved_sample_period), config.discretization_code)
    x, p, _, ok = ekf_kernel.update(x, p, C(1.1), C(-0.4), r)
    status = ekf_kernel.step_status(x, p, ok)
    if status != ekf_kernel.OK:
        raise RuntimeError(f"counted step failed with status {status}")
    return {k: _COUNTS.get(k, 0) for k in KINDS}


def count_python_step(discretization: str = "zoh", closed_form: bool = False) -> dict[str, int]:
    """Operations of one step of the Python kernel, by kind (:data:`KINDS`).

    Runs in a child Python with ``NUMBA_DISABLE_JIT=1`` (about a second).
    """
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    code = ("import json, sys; from imekf.export.flops import _count_in_this_process as c; "
            f"print(json.dumps(c({discretization!r}, {closed_form!r})))")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=300)
    if done.returncode != 0:
        raise RuntimeError(f"counting the Python kernel failed: {done.stderr.strip()}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def count_c_step(folder: str | Path, cxx: str = "g++") -> dict[str, dict[str, int]]:
    """Operations of one step of the generated C in ``folder``, by kind, on both paths.

    Compiles ``imekf_ekf.c`` as C++ with the counting number type of the
    shipped ``flopcount.cpp`` and runs it.

    Returns
    -------
    dict
        ``{"series": counts, "closed_form": counts}`` (ZOH) or ``{"series":
        counts}`` (Euler, whose step has one path).

    Raises
    ------
    ImekfError
        If the compiler fails.
    """
    folder = Path(folder)
    templates = resources.files("imekf.export") / "templates"
    with tempfile.TemporaryDirectory(prefix="imekf-flops-") as tmp:
        for name in ("flopcount.hpp", "flopcount.cpp"):
            (Path(tmp) / name).write_text((templates / name).read_text())
        exe = Path(tmp) / "flopcount"
        cmd = [cxx, "-std=c++11", "-O0", "-DIMEKF_EKF_REAL=counted_real",
               "-include", str(Path(tmp) / "flopcount.hpp"), "-I", str(folder),
               "-x", "c++", str(folder / "imekf_ekf.c"), str(Path(tmp) / "flopcount.cpp"),
               "-o", str(exe)]
        built = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        if built.returncode != 0:
            raise ImekfError(f"counting the C failed to compile: {built.stderr.strip()[:2000]}")
        ran = subprocess.run([str(exe), repr(CLOSED_FORM_SPEED)], capture_output=True,
                             text=True, timeout=60)
        if ran.returncode != 0:
            raise ImekfError(f"counting the C failed: {ran.stderr.strip()}")
    return json.loads(ran.stdout)
