"""The closed loop's compile time, family by family, as a user meets it.

    python benchmarks/compile_families.py [--estimators ekf,mras,ekf-rs-rr,...]

A fresh cache folder (``IMEKF_CACHE_DIR``) shared by one new process per estimator, in
the order given: each runs 10 ms of ``load-step`` with that estimator and prints the
wall time, the CPU time of its thread and the seconds in Numba's compiler
(:func:`imekf.precompiled.compile_seconds`). The first compiles the part every family
shares (plant, inverter, controller); an estimator whose family's loop is already
compiled loads it.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

_ONE = """
import sys, time
from imekf import precompiled
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario
scenario = load_scenario("load-step").with_drive(estimator={"name": sys.argv[1]})
wall, cpu = time.perf_counter(), time.thread_time()
run_scenario(scenario.shortened(0.01))
print(f"{sys.argv[1]:14} wall {time.perf_counter() - wall:5.1f} s, "
      f"CPU {time.thread_time() - cpu:5.1f} s, compiler {precompiled.compile_seconds():5.1f} s")
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--estimators",
                        default="ekf,mras,ekf-rs-rr,ekf-sat,ukf,ekf-load,current-model")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="imekf-compile-") as cache:
        env = dict(os.environ, IMEKF_CACHE_DIR=cache)
        env.pop("NUMBA_CACHE_DIR", None)
        for name in args.estimators.split(","):
            subprocess.run([sys.executable, "-c", _ONE, name], env=env, check=True)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
