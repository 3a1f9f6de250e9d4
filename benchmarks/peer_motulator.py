"""The peer's side of the peer cases: motulator's sensorless current-vector control on
each case of ``benchmarks/peer_cases.py``, its traces written for that script.

Runs under a Python that has motulator (0.18 needs Python >= 3.12) and imports
nothing of imekf: ``peer_cases.py`` calls it as

    PYTHON -m ... benchmarks/peer_motulator.py OUT_FOLDER [CASE ...]

and reads ``OUT_FOLDER/CASE.npz`` (``t`` s, the control system's sample times;
``speed_rpm`` the true speed sampled there; ``estimated_speed_rpm`` the observer's) and
``OUT_FOLDER/motulator.json`` (its version, each case's settings and run time).

Each case is one of motulator's own examples (``examples/drive/current_vector`` of its
0.18 sources) or built from their pieces, with their settings (observer, current and
speed controllers, limits); where a case changes an example, its ``settings`` say how.
"""

from __future__ import annotations

import json
import os
import sys
import time
from math import pi
from pathlib import Path

import numpy as np


def _cases():
    import motulator
    import motulator.drive.control.im as control
    from motulator.drive import model, utils

    nom = utils.NominalValues(U=400, I=5, f=50, P=2.2e3, tau=14.6)
    base = utils.BaseValues.from_nominal(nom, n_p=2)
    unsaturated = model.InductionMachineInvGammaPars(
        n_p=2, R_s=3.7, R_R=2.1, L_sgm=0.021, L_M=0.224)
    saturated = model.InductionMachinePars(
        n_p=2, R_s=3.7, R_r=2.5, L_ell=0.023,
        L_s=lambda psi: 0.34 / (1 + (0.84 * psi) ** 7))
    rpm = base.w_M / 1500.0  # mechanical rad/s per rpm (base.w_M: 1500 rpm)

    def ramp(times, values_rpm):
        return lambda t: float(np.interp(t, times, values_rpm)) * rpm

    def drive(par, u_th=0.0, t_d=0.0, sign=None, **kwargs):
        converter = (model.VoltageSourceConverter(u_dc=540) if t_d == 0.0 and u_th == 0.0
                     else model.VoltageSourceConverter(u_dc=540, t_d=t_d, u_th=u_th,
                                                       sign=sign))
        return model.Drive(model.InductionMachine(par), model.MechanicalSystem(J=0.015),
                           converter, **kwargs)

    def cvc(est_par, psi_s_nom, speed_ctrl, pwm=None):
        cfg = control.CurrentVectorControllerCfg(psi_s_nom=psi_s_nom, i_s_max=1.5 * base.i,
                                                 T_s=125e-6, sensorless=True)
        return control.VectorControlSystem(control.CurrentVectorController(est_par, cfg),
                                           speed_ctrl, pwm)

    def s1(speed, t_stop=1.6):
        mdl = drive(unsaturated)
        mdl.mechanics.set_external_load_torque(lambda t: (t > 1.0) * nom.tau)
        ctrl = cvc(unsaturated, base.psi, control.SpeedController(J=0.015, alpha_s=2 * pi * 4))
        ctrl.set_speed_ref(speed)
        return mdl, ctrl, t_stop

    def s2():
        # the paper's motor in inverse-Gamma form (imekf's preset paper-2.2kw), its base
        # flux at 380 V, 50 Hz; magnetised from zero flux at t = 0 (the model starts
        # de-energised), no load
        paper = model.InductionMachineInvGammaPars(
            n_p=2, R_s=0.3955, R_R=0.48527928976923507, L_sgm=0.2216761771726926,
            L_M=0.6957338228273073)
        mdl = drive(paper)
        psi_nom = np.sqrt(2 / 3) * 380 / (2 * pi * 50)
        cfg = control.CurrentVectorControllerCfg(psi_s_nom=psi_nom,
                                                 i_s_max=1.5 * np.sqrt(2) * 4.5,
                                                 T_s=125e-6, sensorless=True)
        ctrl = control.VectorControlSystem(control.CurrentVectorController(paper, cfg),
                                           control.SpeedController(J=0.015,
                                                                   alpha_s=2 * pi * 4))
        ctrl.set_speed_ref(ramp([0.0, 0.2, 1.2], [0.0, 0.0, 1500.0]))
        return mdl, ctrl, 2.5

    def sat(plant, speed_rpm, load, t_load):
        mdl = drive(plant)
        mdl.mechanics.set_external_load_torque(lambda t: (t > t_load) * load)
        ctrl = cvc(unsaturated, 0.95 * base.psi,
                   control.SpeedController(J=0.015, alpha_s=2 * pi * 4))
        ctrl.set_speed_ref(lambda t: (t > 0.2) * speed_rpm * rpm)
        return mdl, ctrl, 1.5

    def smooth_sign(i):
        return 2 / pi * np.arctan(i / (0.03 * base.i))

    def ls(dead_time):
        t_d, u_th = (2e-6, 1.0) if dead_time else (0.0, 0.0)
        mdl = drive(saturated, u_th=u_th, t_d=t_d, sign=smooth_sign, delay=2,
                    single_update=True)
        mdl.mechanics.set_external_load_torque(lambda t: (t > 0.8) * 0.7 * nom.tau)
        pwm = (control.PWM(d_err=control.InverterNonlinearity(t_d, u_th, sign=smooth_sign),
                           single_update=True) if dead_time
               else control.PWM(single_update=True))
        ctrl = cvc(saturated, 0.95 * base.psi,
                   control.SpeedController(J=0.015, alpha_s=2 * pi * 4), pwm)
        ctrl.set_speed_ref(lambda t: ((t > 0.2) - 2 * (t > 1.4)) * 75.0 * rpm)
        return mdl, ctrl, 2.4

    cases = {
        "s1-step": (lambda: s1(lambda t: (t > 0.2) * 1000.0 * rpm),
                    "motulator-2.2kw (unsaturated, inverse-Gamma), observer and controller "
                    "told the same; 2DOF speed PI alpha_s 2 pi 4 rad/s, J 0.015; step to "
                    "1000 rpm at 0.2 s, 14.6 N m from 1.0 s; averaged converter"),
        "s1-ramp": (lambda: s1(ramp([0.0, 0.2, 0.7], [0.0, 0.0, 1000.0])),
                    "as s1-step with a ramp to 1000 rpm during 0.2-0.7 s"),
        "s2": (s2, "paper's motor (inverse-Gamma of imekf's paper-2.2kw) from zero flux, "
                   "ramp 0 -> 1500 rpm during 0.2-1.2 s, no load, i_s_max 1.5 x rated peak"),
        "fw": (lambda: sat(unsaturated, 3000.0, 0.5 * nom.tau, 0.8),
               "example plot_2kw_im_sat_cvc's field-weakening lines on the unsaturated "
               "plant, its model known, the speed PI of s1-step: step to 3000 rpm at 0.2 s, "
               "7.3 N m from 0.8 s"),
        "sat": (lambda: sat(saturated, 750.0, nom.tau, 0.75),
                "example plot_2kw_im_sat_cvc: saturated plant, constant unsaturated model, "
                "the speed PI of s1-step (the example's PIController(1, 10) replaced); step "
                "to 750 rpm at 0.2 s, 14.6 N m from 0.75 s"),
        "ls": (lambda: ls(False),
               "example plot_2kw_im_dead_time_cvc without the inverter's errors: +75 rpm "
               "at 0.2 s, -75 rpm at 1.4 s, 10.2 N m from 0.8 s, single update at 8 kHz, "
               "the saturated model known"),
        "ls-dead-time": (lambda: ls(True),
                         "example plot_2kw_im_dead_time_cvc compensated: 2 us dead time, "
                         "1 V threshold, smooth sign (2/pi) atan(i / 0.21 A), the same "
                         "model in the PWM's compensation"),
    }
    return motulator.__version__ if hasattr(motulator, "__version__") else "", cases


def main() -> None:
    os.environ.setdefault("TQDM_DISABLE", "1")  # motulator's progress bar
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    from motulator.drive import model

    version, cases = _cases()
    if not version:
        from importlib.metadata import version as dist_version

        version = dist_version("motulator")
    names = sys.argv[2:] or list(cases)
    settings = {}
    for name in names:
        build, text = cases[name]
        start = time.perf_counter()
        mdl, ctrl, t_stop = build()
        res = model.Simulation(mdl, ctrl).simulate(t_stop=t_stop)
        elapsed = time.perf_counter() - start
        to_rpm = 60.0 / (2 * pi)
        t = np.asarray(res.ctrl.t)
        true_rpm = np.interp(t, res.mdl.t, res.mdl.machine.w_M) * to_rpm
        np.savez(out / f"{name}.npz", t=t, speed_rpm=true_rpm,
                 estimated_speed_rpm=np.asarray(res.ctrl.fbk.w_M) * to_rpm)
        settings[name] = {"settings": text, "run_time_s": round(elapsed, 2)}
        print(f"motulator {name}: {elapsed:.1f} s", file=sys.stderr, flush=True)
    (out / "motulator.json").write_text(json.dumps({"motulator": version, "cases": settings},
                                                   indent=2) + "\n")


if __name__ == "__main__":
    main()
