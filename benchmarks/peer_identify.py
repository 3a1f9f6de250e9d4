"""The inverter of the peer case "LS, dead time" as `imekf identify` finds it.

The commissioning runs of ``imekf.identify.runs`` on the case's plant
(``motulator-2.2kw-saturated``) and inverter (switched, 2 us dead time, 1 V threshold,
smooth sign with i_c = 0.03 x rated peak current = 0.2121 A, 540 V DC link, 125 us):
the DC test at the five levels of ``runs.DC_CURVE_LEVELS`` and the single-axis test.
``imekf identify`` is run on them and the inverter file it writes is copied to
``benchmarks/peer-cases/ls-inverter.toml`` with a header naming this command; its
``[drive.inverter]`` values are those of ``benchmarks/peer-cases/ls-dead-time-identified.toml``.

Run: python benchmarks/peer_identify.py [--keep FOLDER] (about 10 s)
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

from imekf.cli.main import main as imekf_main
from imekf.identify import runs
from imekf.motor.motor_file import load_motor

PLANT = "motulator-2.2kw-saturated"
INVERTER = {"sample_period": 125e-6, "dead_time": 2e-6, "dc_link_voltage": 540.0,
            "sign_current": 0.2121, "threshold_voltage": 1.0}
"""The case's inverter (s, s, V, A, V), as ``runs.current_controlled_log`` takes it."""
TARGET = Path(__file__).resolve().parent / "peer-cases" / "ls-inverter.toml"
COMMAND = "python benchmarks/peer_identify.py"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", type=Path, help="folder for the logs, fits and plots")
    args = parser.parse_args(argv)
    work = args.keep or Path(tempfile.mkdtemp(prefix="peer-identify-"))
    work.mkdir(parents=True, exist_ok=True)
    here = Path.cwd()
    try:
        motor = load_motor(PLANT)
        runs.write_log(runs.dc_test_log(motor, levels=runs.DC_CURVE_LEVELS, hold=1.0,
                                        **INVERTER), work / "dc.csv")
        runs.write_log(runs.standstill_test_log(motor, duration=2.0, dwells=(0.002, 0.15),
                                                **INVERTER), work / "single-axis.csv")
        os.chdir(work)  # the logs by their names in the file written
        code = imekf_main(["identify", "dc.csv", "single-axis.csv", "--out", "ls.toml",
                           "--rated", PLANT, "--no-progress", "--no-html"])
        os.chdir(here)
        if code != 0:
            return code
        TARGET.write_text(f"# Made by `{COMMAND}` for the peer case \"LS, dead time\"; "
                          "do not edit, run the command again.\n"
                          + (work / "ls-inverter.toml").read_text())
        print(f"wrote {TARGET}")
    finally:
        os.chdir(here)
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
