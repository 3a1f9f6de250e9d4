"""Accuracy of the ZOH filter model against a 40-digit matrix exponential (mpmath).

The zero-order-hold filter model (``imekf.estimators.filter_model.zoh_predict``:
closed-form 2 x 2 complex exponential, power series at the usual rates) is
compared with the exact discretization computed by ``mpmath.expm`` at 40
significant digits, built here from the continuous model of docs/model.md:

    G = [[A_c(omega_r), b u], [0, 0]]  (5 x 5: the electrical state and a held input)
    exp(G T) = [[Phi, Gamma u], [0, 1]],   x_e~ = Phi x_e + Gamma u,

and the Jacobian's speed column from the block-triangular identity (Van Loan)

    exp([[G, dG], [0, G]] T) = [[exp(G T), d exp(G T) / d omega_r], [0, exp(G T)]],
    dG = [[dA_c / d omega_r, 0], [0, 0]],

one 10 x 10 exponential per sample (the other Jacobian columns are Phi). Nothing
of the filter model is used for the reference; the continuous matrix is checked
against the motor model (``imekf.motor.model.electrical_derivatives``) at each
sample, to 1e-12, so that both describe the same motor.

Samples: random states on the three shipped motors (currents within 1.5 x rated
peak, fluxes within 1.2 Wb, voltages within 330 V), speeds within 3 x the
synchronous electrical speed at T = 50, 100, 200 us (the model's power-series
branch; a tenth of them at standstill, within 1 rad/s and one at exactly 0) and
within 3000 rad/s at T = 1 and 2 ms (mostly the closed-form
branch); each sample is labelled by the branch the model takes
(``zoh_in_series_range``; "short series": the 4-term series within
``ZOH_SHORT_SERIES_BOUND``), the series samples within 1 rad/s of standstill
apart ("standstill").

Error measure, per quantity: the predicted current and flux (2-vectors) and
the blocks of rows 0-3 of the Jacobian (2 x 2 blocks d i/d i, d i/d psi,
d psi/d i, d psi/d psi, each a multiplication by one complex number, and the
2-vectors d i/d omega_r, d psi/d omega_r): the largest absolute difference of
its entries over the samples of one motor and sample period (and branch)
divided by the largest magnitude of its entries over the same samples ("of the
quantity's range");
the table gives the largest of these per group and overall, for the ZOH model
and, as the baseline of a good double-precision exponential, for
``scipy.linalg.expm`` of the same block matrix in float64; and for the ZOH model
with its coefficients reused (``EkfConfig.zoh_reuse_tolerance`` = h,
``--reuse-tolerance``, default the measured 1 rad/s) at its worst: the
coefficients taken at the speed h below the state's and moved by h
(``filter_model.zoh_from_coefficients``; in the filter the distance is at most h).

    python benchmarks/accuracy_zoh_mpmath.py [--samples 100] [--reuse-tolerance 1.0]
                                             [--json out.json]

Needs mpmath (``pip install -e ".[bench]"``). About a minute at the default
100 samples per motor and period.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import mpmath
import numpy as np
from scipy.linalg import expm

from imekf.estimators.ekf import MEASURED_ZOH_REUSE_TOLERANCE
from imekf.estimators.filter_model import (
    _in_short_series_range,
    _q2,
    filter_constants,
    zoh_coefficients,
    zoh_from_coefficients,
    zoh_in_series_range,
    zoh_predict,
)
from imekf.motor.model import electrical_derivatives
from imekf.motor.motor_file import load_motor

DIGITS = 40
MOTORS = ("paper-2.2kw", "motulator-2.2kw", "simscape-4kw")
SERIES_PERIODS = (50e-6, 100e-6, 200e-6)
LONG_PERIODS = (1e-3, 2e-3)
GROUPS = {  # each a 2-vector or a 2 x 2 block (one complex number of the model)
    "current": [("x", 0), ("x", 1)],
    "flux": [("x", 2), ("x", 3)],
    "d i/d i": [("F", 5 * i + j) for i in (0, 1) for j in (0, 1)],
    "d i/d psi": [("F", 5 * i + j) for i in (0, 1) for j in (2, 3)],
    "d psi/d i": [("F", 5 * i + j) for i in (2, 3) for j in (0, 1)],
    "d psi/d psi": [("F", 5 * i + j) for i in (2, 3) for j in (2, 3)],
    "d i/d w": [("F", 5 * i + 4) for i in (0, 1)],
    "d psi/d w": [("F", 5 * i + 4) for i in (2, 3)],
}


SOURCES = ("imekf", "reused", "scipy", "mpmath")


def continuous_matrix(motor, omega_r):
    """A_c(omega_r) and its speed derivative, and b, in mpmath (docs/model.md)."""
    rs, rr = mpmath.mpf(motor.stator_resistance), mpmath.mpf(motor.rotor_resistance)
    ls, lr = mpmath.mpf(motor.stator_inductance), mpmath.mpf(motor.rotor_inductance)
    lm = mpmath.mpf(motor.magnetizing_inductance)
    sigma = 1 - lm**2 / (ls * lr)
    tau_r = lr / rr
    xi = rs / (sigma * ls) + lm**2 / (sigma * ls * lr * tau_r)
    eta = lm / (sigma * ls * lr)
    b = 1 / (sigma * ls)
    w = mpmath.mpf(omega_r)
    a_c = mpmath.matrix([
        [-xi, 0, eta / tau_r, eta * w],
        [0, -xi, -eta * w, eta / tau_r],
        [lm / tau_r, 0, -1 / tau_r, -w],
        [0, lm / tau_r, w, -1 / tau_r],
    ])
    da_c = mpmath.matrix([[0, 0, 0, eta], [0, 0, -eta, 0], [0, 0, 0, -1], [0, 0, 1, 0]])
    return a_c, da_c, b


def block_matrix(motor, x, u):
    """[[G, dG], [0, G]] (10 x 10, mpmath) of the module docstring, and A_c and b."""
    a_c, da_c, b = continuous_matrix(motor, x[4])
    big = mpmath.zeros(10, 10)
    for i in range(4):
        for j in range(4):
            big[i, j] = a_c[i, j]
            big[5 + i, 5 + j] = a_c[i, j]
            big[i, 5 + j] = da_c[i, j]
    for i in range(2):
        big[i, 4] = b * mpmath.mpf(u[i])
        big[5 + i, 9] = b * mpmath.mpf(u[i])
    return big, a_c, b


def from_exponential(e, x):
    """Prediction (4,) and rows 0-3 of the Jacobian (20,) from exp([[G, dG], [0, G]] T)."""
    xe = list(x[:4]) + [1.0]
    prediction = [sum(e[i, j] * xe[j] for j in range(5)) for i in range(4)]
    speed_column = [sum(e[i, 5 + j] * xe[j] for j in range(5)) for i in range(4)]
    rows = []
    for i in range(4):
        rows += [e[i, j] for j in range(4)] + [speed_column[i]]
    return np.array([float(v) for v in prediction]), np.array([float(v) for v in rows])


def reference(motor, x, u, T):
    """Prediction and Jacobian rows from a 40-digit expm (:func:`from_exponential`)."""
    big, a_c, b = block_matrix(motor, x, u)
    e = mpmath.expm(big * mpmath.mpf(T))
    # the continuous matrix is the project's motor model
    derivative = electrical_derivatives(*x, *u, motor.pack())
    mine = [float(sum(a_c[i, j] * mpmath.mpf(x[j]) for j in range(4))
                  + (b * mpmath.mpf(u[i]) if i < 2 else 0)) for i in range(4)]
    scale = max(abs(v) for v in derivative) + 1.0
    assert max(abs(m - d) for m, d in zip(mine, derivative, strict=True)) < 1e-12 * scale
    return from_exponential(e, [mpmath.mpf(v) for v in x])


def float64_expm(motor, x, u, T):
    """The same from ``scipy.linalg.expm`` in float64: the baseline of a good
    double-precision exponential on the same samples."""
    big, _, _ = block_matrix(motor, x, u)
    g = np.array([[float(big[i, j]) for j in range(10)] for i in range(10)])
    return from_exponential(expm(g * T), x)


def samples(motor, periods, speed_limit, n, rng, standstill=0):
    """(x, u, T) tuples: random states within the bounds of the module docstring;
    ``standstill`` of the ``n`` per period with the speed within 1 rad/s (one of
    them exactly 0)."""
    peak = 1.5 * math.sqrt(2.0) * motor.rated.current
    out = []
    for T in periods:
        for k in range(n):
            limit = 1.0 if k < standstill else speed_limit
            speed = 0.0 if k == 0 and standstill else rng.uniform(-limit, limit)
            x = np.concatenate([rng.uniform(-peak, peak, 2), rng.uniform(-1.2, 1.2, 2),
                                [speed]])
            out.append((x, rng.uniform(-330.0, 330.0, 2), T))
    return out


def relative_errors(got_x, got_a, want_x, want_a):
    """Per group of :data:`GROUPS`: the largest error of its entries over the samples
    divided by the largest magnitude of its entries (module docstring)."""
    got = {"x": np.array(got_x), "F": np.array(got_a)}
    want = {"x": np.array(want_x), "F": np.array(want_a)}
    row = {}
    for group, members in GROUPS.items():
        error = max(np.abs(got[k][:, i] - want[k][:, i]).max() for k, i in members)
        magnitude = max(np.abs(want[k][:, i]).max() for k, i in members)
        row[group] = float(error / magnitude)
    row["all"] = max(row.values())
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100,
                        help="random states per motor and sample period (default 100)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--reuse-tolerance", type=float, default=MEASURED_ZOH_REUSE_TOLERANCE,
                        help="h of the reused coefficients, electrical rad/s (default 1)")
    parser.add_argument("--json", help="also write the results as JSON")
    args = parser.parse_args()
    mpmath.mp.dps = DIGITS
    rng = np.random.default_rng(args.seed)
    start = time.perf_counter()
    # per (branch of the model, motor, period): prediction and Jacobian rows of imekf,
    # of scipy's float64 expm and of the 40-digit reference
    sets = {}
    for name in MOTORS:
        motor = load_motor(name)
        params = motor.pack()
        synchronous = 2.0 * math.pi * motor.rated.frequency
        cases = (samples(motor, SERIES_PERIODS, 3.0 * synchronous, args.samples, rng,
                         standstill=max(args.samples // 10, 1))
                 + samples(motor, LONG_PERIODS, 3000.0, args.samples, rng))
        for x, u, T in cases:
            x_pred, F = np.zeros(5), np.zeros((5, 5))
            zoh_predict(x, u[0], u[1], params, T, x_pred, F)
            constants = filter_constants(params, T)
            series = zoh_in_series_range(x[4], constants, T)
            short = _in_short_series_range(_q2(x[4], constants)[1], 0.5 * x[4] * T, T)
            branch = ("closed form" if not series
                      else "standstill" if abs(x[4]) <= 1.0
                      else "short series" if short else "series")
            key = (branch, name, T)
            lists = sets.setdefault(key, {s: ([], []) for s in SOURCES})
            h = args.reuse_tolerance
            reused_x, reused_a = zoh_from_coefficients(
                tuple(x), u[0], u[1], constants[2], zoh_coefficients(x[4] - h, constants, T), h)
            for source, (px, pa) in (("imekf", (x_pred[:4], F[:4, :].ravel())),
                                     ("reused", (np.array(reused_x[:4]), np.array(reused_a))),
                                     ("scipy", float64_expm(motor, x, u, T)),
                                     ("mpmath", reference(motor, x, u, T))):
                lists[source][0].append(px)
                lists[source][1].append(pa)
    print(f"ZOH filter model vs a {DIGITS}-digit matrix exponential (mpmath): largest error "
          "of each quantity / its largest magnitude (per motor and period), worst per group")
    print(f"{'branch':12} {'model':14} {'samples':>7}  " + "  ".join(f"{g:>11}" for g in GROUPS)
          + f"  {'all':>8}  (worst: motor, period)")
    results = {}
    for branch in ("short series", "series", "standstill", "closed form"):
        keys = [k for k in sets if k[0] == branch]
        if not keys:
            continue
        count = sum(len(sets[k]["mpmath"][0]) for k in keys)
        results[branch] = {"samples": count}
        for source, label in (("imekf", "imekf zoh"), ("scipy", "scipy expm f64"),
                              ("reused", f"reused, {args.reuse_tolerance:g}")):
            rows = [relative_errors(*sets[k][source], *sets[k]["mpmath"]) for k in keys]
            row = {g: max(r[g] for r in rows) for g in rows[0]}
            worst = max(range(len(keys)), key=lambda i: rows[i]["all"])
            row["worst at"] = f"{keys[worst][1]}, T = {keys[worst][2] * 1e6:g} us"
            results[branch][source] = row
            results[branch][source + " per motor and period"] = {
                f"{k[1]}, T = {k[2] * 1e6:g} us": r for k, r in zip(keys, rows, strict=True)}
            print(f"{branch:12} {label:14} {count:7d}  "
                  + "  ".join(f"{row[g]:11.1e}" for g in GROUPS) + f"  {row['all']:8.1e}"
                  + f"  ({row['worst at']})")
    print(f"({time.perf_counter() - start:.0f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
