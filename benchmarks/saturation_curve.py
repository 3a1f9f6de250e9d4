"""Derive the saturation curve of the shipped ``motulator-2.2kw-saturated`` motor.

Source: motulator's saturated 2.2 kW example (Aalto University), whose Gamma-model
stator inductance is L_s(psi_s) = 0.34 / (1 + (0.84 psi_s)^7) H (psi_s the stator flux
magnitude, Wb; fitted there to measured data after Qu et al., IEEE Trans. Ind. Appl.
48(3), 2012), with a rotor-side leakage L_ell = 23 mH.

imekf saturates the inverse-Gamma circuit's L_M as a function of the rotor flux
(docs/model.md, "Magnetic saturation"). At no load (zero rotor current) both circuits
carry the same stator current i_s and stator flux psi_s, so the no-load magnetization
curve maps point by point: i_s = psi_s / L_s(psi_s), psi_R = psi_s - L_sigma i_s
(L_sigma = 21 mH, motulator's inverse-Gamma leakage), L_M = psi_R / i_s. The curve form
L_M0 / (1 + (beta psi_R)^S) is fitted to those points (scipy least squares), and the
motor file's constant ``magnetizing_inductance`` is the curve's value at its own rated
no-load rotor flux (the fixed point of the equivalent circuit at 400 V, 50 Hz).

Run: python benchmarks/saturation_curve.py
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq, curve_fit

from imekf.motor.motor_file import load_motor
from imekf.simulation.drive import no_load_rotor_flux

L_SU, BETA, S = 0.34, 0.84, 7.0  # motulator's Gamma-model curve
L_SIGMA = 0.021  # H


def main() -> None:
    psi_s = np.linspace(0.05, 1.2, 300)
    i_s = psi_s * (1.0 + (BETA * psi_s) ** S) / L_SU
    psi_r = psi_s - L_SIGMA * i_s
    l_m = psi_r / i_s

    def curve(psi, l0, beta, s):
        return l0 / (1.0 + (beta * psi) ** s)

    (l0, beta, s), _ = curve_fit(curve, psi_r, l_m, p0=(0.32, 0.9, 7.0))
    error = np.max(np.abs(curve(psi_r, l0, beta, s) / l_m - 1.0))
    print(f"fit: L_M0 = {l0:.4f} H, beta = {beta:.4f} 1/Wb, S = {s:.3f} "
          f"(largest relative error {100 * error:.2f} % over psi_R {psi_r[0]:.2f}.."
          f"{psi_r[-1]:.2f} Wb)")
    l0, beta, s = round(l0, 3), round(beta, 3), round(s, 2)
    base = load_motor("motulator-2.2kw")

    def residual(psi):
        lm = curve(psi, l0, beta, s)
        motor = base.with_changes(magnetizing_inductance=lm, rotor_inductance=lm,
                                  stator_inductance=L_SIGMA + lm)
        return no_load_rotor_flux(motor) - psi

    psi_rated = brentq(residual, 0.5, 1.3)
    lm = curve(psi_rated, l0, beta, s)
    print(f"rounded: L_M0 = {l0} H, beta = {beta} 1/Wb, S = {s}")
    print(f"rated no-load rotor flux {psi_rated:.4f} Wb, L_M there {lm:.4f} H, "
          f"L_s = {L_SIGMA + lm:.4f} H")
    for factor in (1.0, 1.1, 1.15, 1.2):
        psi = factor * psi_rated
        lm = curve(psi, l0, beta, s)
        print(f"  {factor:.2f} x rated flux: L_M = {lm:.4f} H, magnetizing current "
              f"{psi / lm:.2f} A peak")


if __name__ == "__main__":
    main()
