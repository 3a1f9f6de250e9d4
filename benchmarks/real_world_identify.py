"""The motor file of the shipped `real-world` scenario, identified from the plant's own runs.

The plant is ``motulator-2.2kw-saturated`` at its cold (nominal) resistances. The
commissioning runs of ``imekf.identify.runs`` are made on it with the inverter of the
scenario (switched, 2 us dead time, smooth sign with i_c = 0.21 A, 1 V threshold; no
on-state resistance) and its current sensors (12-bit ADC, 0.02 A noise; no offsets):

- a DC test at the five levels of ``runs.DC_CURVE_LEVELS`` (1 s each, about ten rotor
  time constants of this machine), which gives R_s and the inverter's voltage-error curve;
- a single-axis standstill test (2 s, dwells 2 ms to 0.15 s);
- no-load runs at six flux references (0.948 Wb, the rated no-load flux, first; then
  0.4 to 1.0 Wb), the drive on the same switched inverter without compensation, the
  first with the encoder's speed logged (its start-up gives the inertia).

``imekf identify`` is run on them with ``--split inverse-gamma`` (the magnetising curve)
and ``--rated motulator-2.2kw-saturated`` (the nameplate only: pole pairs and rated
values; the inertia comes from the first no-load run), and its motor file and inverter
file are written into ``src/imekf/scenarios/library/motors/`` as
``real-world-motor.toml`` and ``real-world-motor-inverter.toml``, each with a header
naming this command. The logs, fits and plots stay in a temporary folder (or in
``--keep FOLDER``).

Run: python benchmarks/real_world_identify.py [--keep FOLDER] [--out FOLDER]
(about 45 s on a first run, which compiles the loops; 8 s after)
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from imekf.cli.main import main as imekf_main
from imekf.identify import runs
from imekf.motor.motor_file import load_motor
from imekf.simulation.drive import DriveConfig

PLANT = "motulator-2.2kw-saturated"
INVERTER = {"dead_time": 2e-6, "sign_current": 0.21, "threshold_voltage": 1.0}
"""The scenario's inverter (s, A, V), as ``runs.current_controlled_log`` takes it."""
FLUXES = (0.948, 0.4, 0.6, 0.75, 0.9, 1.0)
"""Wb: the no-load runs' flux references, the rated no-load flux first."""
TARGET = Path(__file__).resolve().parent.parent / "src/imekf/scenarios/library/motors"
MOTOR_FILE = "real-world-motor.toml"
COMMAND = "python benchmarks/real_world_identify.py"


def make_logs(folder: Path) -> list[str]:
    """The identification logs of the cold plant, written into ``folder``; their names."""
    motor = load_motor(PLANT)
    drive = DriveConfig().with_changes(inverter={"model": "switched", **INVERTER})
    made = [("dc", runs.dc_test_log(motor, levels=runs.DC_CURVE_LEVELS, hold=1.0,
                                    **INVERTER)),
            ("single-axis", runs.standstill_test_log(motor, duration=2.0,
                                                     dwells=(0.002, 0.15), **INVERTER))]
    for k, flux in enumerate(FLUXES):
        made.append((f"no-load-{flux}", runs.no_load_log(
            motor, config=drive, flux_reference=flux, with_speed=k == 0)))
    for name, log in made:
        runs.write_log(log, folder / f"{name}.csv")
    return [f"{name}.csv" for name, _ in made]


def _with_header(text: str) -> str:
    return (f"# Made by `{COMMAND}` for the shipped `real-world` scenario:\n"
            f"# identified from the runs of {PLANT} at its cold resistances on the\n"
            "# scenario's inverter and sensors; do not edit, run the command again.\n" + text)


@contextmanager
def identification_folder(keep: Path | None, prefix: str):
    """The folder of the logs, fits and plots: ``keep``, or a temporary one removed
    afterwards."""
    work = keep or Path(tempfile.mkdtemp(prefix=prefix))
    work.mkdir(parents=True, exist_ok=True)
    try:
        yield work
    finally:
        if keep is None:
            shutil.rmtree(work, ignore_errors=True)


def identify_in(work: Path, arguments: list[str]) -> int:
    """``imekf identify ARGUMENTS --no-progress --no-html`` run in ``work``, so that the
    files it writes name the logs by their names, not a temporary path; its exit code."""
    here = Path.cwd()
    os.chdir(work)
    try:
        return imekf_main(["identify", *arguments, "--no-progress", "--no-html"])
    finally:
        os.chdir(here)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", type=Path, help="folder for the logs, fits and plots")
    parser.add_argument("--out", type=Path, default=TARGET,
                        help="folder of the two files written (default: the library's)")
    args = parser.parse_args(argv)
    with identification_folder(args.keep, "real-world-identify-") as work:
        logs = make_logs(work)
        code = identify_in(work, [*logs, "--out", MOTOR_FILE, "--split", "inverse-gamma",
                                  "--rated", PLANT])
        if code != 0:
            return code
        args.out.mkdir(parents=True, exist_ok=True)
        for name in (MOTOR_FILE, MOTOR_FILE.replace(".toml", "-inverter.toml")):
            (args.out / name).write_text(_with_header((work / name).read_text()))
            print(f"wrote {args.out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
