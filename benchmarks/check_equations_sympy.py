"""The equations of docs/model.md and docs/corrections.md, checked with a computer-algebra system.

Symbolically (sympy), from the continuous model as docs/model.md writes it:

- the paper's two forms of the current damping xi are equal;
- the forward-Euler filter model is x + T dx/dt, and its Jacobian is the matrix of
  docs/model.md; the paper's printed Jacobian differs from it exactly in the
  entries docs/corrections.md lists (errors 7 and 8, and the flux rows' current
  columns that follow from error 5);
- the complex form (the matrix M of the ZOH model) is the real model; det M, the
  closed form of M^-1 and d(q^2)/d omega_r are as written;
- in rotor-flux coordinates: omega_s = omega_r + Rr Lm i_q / (Lr psi_r) and
  R_sigma = xi / b = Rs + Rr (Lm/Lr)^2.

Numerically, that the code is those equations: the Euler model and Jacobian of
``imekf.estimators.filter_model.euler_predict`` against the symbolic ones at
random states of each shipped motor (relative 1e-12).

    python benchmarks/check_equations_sympy.py

Needs sympy (``pip install -e ".[bench]"``). Prints one line per check and exits 1
if any fails.
"""

from __future__ import annotations

import sys

import numpy as np
import sympy as sp

from imekf.estimators.filter_model import euler_predict
from imekf.motor.motor_file import load_motor

Rs, Rr, Ls, Lr, Lm, T, w = sp.symbols("R_s R_r L_s L_r L_m T omega_r", positive=True)
ia, ib, pa, pb, ua, ub = sp.symbols("i_sa i_sb psi_ra psi_rb u_sa u_sb", real=True)
sigma = 1 - Lm**2 / (Ls * Lr)
tau_r = Lr / Rr
xi = Rs / (sigma * Ls) + Lm**2 / (sigma * Ls * Lr * tau_r)
eta = Lm / (sigma * Ls * Lr)
b = 1 / (sigma * Ls)
x = sp.Matrix([ia, ib, pa, pb, w])
dxdt = sp.Matrix([
    -xi * ia + eta / tau_r * pa + eta * w * pb + b * ua,
    -xi * ib - eta * w * pa + eta / tau_r * pb + b * ub,
    Lm / tau_r * ia - pa / tau_r - w * pb,
    Lm / tau_r * ib + w * pa - pb / tau_r,
])
EULER_F = sp.Matrix([  # f1 .. f5 as docs/model.md writes them
    (1 - xi * T) * ia + eta * T / tau_r * pa + eta * T * w * pb + b * T * ua,
    (1 - xi * T) * ib - eta * T * w * pa + eta * T / tau_r * pb + b * T * ub,
    Lm * T / tau_r * ia + (1 - T / tau_r) * pa - T * w * pb,
    Lm * T / tau_r * ib + T * w * pa + (1 - T / tau_r) * pb,
    w,
])
EULER_A = sp.Matrix([  # the Jacobian as docs/model.md writes it
    [1 - xi * T, 0, eta * T / tau_r, eta * T * w, eta * T * pb],
    [0, 1 - xi * T, -eta * T * w, eta * T / tau_r, -eta * T * pa],
    [Lm * T / tau_r, 0, 1 - T / tau_r, -T * w, -T * pb],
    [0, Lm * T / tau_r, T * w, 1 - T / tau_r, T * pa],
    [0, 0, 0, 0, 1],
])


def is_zero(expression) -> bool:
    return sp.simplify(expression) == 0


def checks():
    """(description, passed) of every symbolic check."""
    out = [("xi = Rs/(sigma Ls) + (1 - sigma)/(sigma tau_r) (the paper's section-II form)",
            is_zero(xi - (Rs / (sigma * Ls) + (1 - sigma) / (sigma * tau_r))))]
    euler = sp.Matrix(list(x[:4, 0] + T * dxdt) + [w])
    out.append(("Euler model x + T dx/dt = f1 .. f5",
                all(is_zero(e) for e in euler - EULER_F)))
    out.append(("Jacobian of the Euler model = the matrix of docs/model.md",
                all(is_zero(e) for e in euler.jacobian(x) - EULER_A)))
    printed = EULER_A.copy()  # the paper's printed Jacobian, rows 1-4
    printed[1, 3] = -eta * T / tau_r
    printed[1, 4] = -eta * T * pb
    printed[3, 3] = -T / tau_r
    printed[2, 0] = -Lm * T / tau_r
    printed[3, 1] = -Lm * T / tau_r
    differ = [(i + 1, j + 1) for i in range(5) for j in range(5)
              if not is_zero(printed[i, j] - EULER_A[i, j])]
    out.append((f"the printed entries called wrong differ from the derivative at (row, column) "
                f"{differ} (+ row 5)",
                differ == [(2, 4), (2, 5), (3, 1), (4, 2), (4, 4)]))
    m11, m12, m21, m22 = -xi, eta * (1 / tau_r - sp.I * w), Lm / tau_r, -1 / tau_r + sp.I * w
    M = sp.Matrix([[m11, m12], [m21, m22]])
    rhs = M * sp.Matrix([ia + sp.I * ib, pa + sp.I * pb]) + sp.Matrix([b * (ua + sp.I * ub), 0])
    real = [sp.re(rhs[0]), sp.im(rhs[0]), sp.re(rhs[1]), sp.im(rhs[1])]
    out.append(("complex form d/dt [i; psi] = M [i; psi] + [b u; 0] is the real model",
                all(is_zero(sp.expand(r) - d) for r, d in zip(real, dxdt, strict=True))))
    out.append(("det M = (Rs / (sigma Ls)) (1/tau_r - j omega_r)",
                is_zero(M.det() - Rs / (sigma * Ls) * (1 / tau_r - sp.I * w))))
    inverse = -(sigma * Ls / Rs) * sp.Matrix([[1, eta], [-m21 / m22, m11 / m22]])
    out.append(("M^-1 = -(sigma Ls / Rs) [1 eta; -m21/m22 m11/m22]",
                all(is_zero(e) for e in inverse * M - sp.eye(2))))
    h = (m11 - m22) / 2
    out.append(("d(q^2)/d omega_r = -j h - j eta m21",
                is_zero(sp.diff(h**2 + m12 * m21, w) - (-sp.I * h - sp.I * eta * m21))))
    psi_r, i_q = sp.symbols("psi_r i_q", positive=True)
    out.append(("omega_s = omega_r + Rr Lm i_q / (Lr psi_r)",
                is_zero((Lm / tau_r * i_q + w * psi_r) / psi_r
                        - (w + Rr * Lm * i_q / (Lr * psi_r)))))
    out.append(("R_sigma = xi / b = Rs + Rr (Lm/Lr)^2", is_zero(xi / b - (Rs + Rr * (Lm / Lr)**2))))
    return out


def code_matches(samples=20, seed=1):
    """Largest relative difference of euler_predict from the symbolic model."""
    rng = np.random.default_rng(seed)
    f_num = sp.lambdify((x, ua, ub, Rs, Rr, Ls, Lr, Lm, T), EULER_F, "numpy")
    a_num = sp.lambdify((x, ua, ub, Rs, Rr, Ls, Lr, Lm, T), EULER_A, "numpy")
    worst = 0.0
    for name in ("paper-2.2kw", "motulator-2.2kw", "simscape-4kw"):
        m = load_motor(name)
        values = (m.stator_resistance, m.rotor_resistance, m.stator_inductance,
                  m.rotor_inductance, m.magnetizing_inductance)
        for _ in range(samples):
            state = np.concatenate([rng.uniform(-10, 10, 2), rng.uniform(-1.2, 1.2, 2),
                                    rng.uniform(-1000, 1000, 1)])
            u = rng.uniform(-330, 330, 2)
            period = rng.choice([50e-6, 100e-6, 1e-3])
            x_pred, A = np.zeros(5), np.zeros((5, 5))
            euler_predict(state, u[0], u[1], m.pack(), period, x_pred, A)
            want_x = np.asarray(f_num(state, *u, *values, period), float).ravel()
            want_a = np.asarray(a_num(state, *u, *values, period), float)
            worst = max(worst, np.abs(x_pred - want_x).max() / np.abs(want_x).max(),
                        np.abs(A - want_a).max() / np.abs(want_a).max())
    return worst


def main() -> int:
    results = checks()
    worst = code_matches()
    results.append((f"euler_predict = the symbolic model and Jacobian (largest relative "
                    f"difference {worst:.1e})", worst < 1e-12))
    for text, passed in results:
        print(("ok    " if passed else "FAIL  ") + text)
    return 0 if all(passed for _, passed in results) else 1


if __name__ == "__main__":
    sys.exit(main())
