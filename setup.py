"""The build's one step beyond setuptools': compile the first hour's loops into the wheel.

``pip install .`` builds a wheel; after copying the package, this runs
``python -m imekf.cli.warm_up`` on the built copy (docs/performance.md, "First run"),
which compiles the loops of the README's first commands for this machine into
``imekf/compiled/``. The user's first command then loads them instead of compiling.
Skipped for editable installs and when ``IMEKF_BUILD_CACHE=0`` (a wheel for other
machines: the cache is for this CPU, Numba and Python only, and unused elsewhere);
a warm-up that fails leaves the wheel without it, never the build failed.
"""

import os
import subprocess
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithCompiledCache(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False) or os.environ.get(
                "IMEKF_BUILD_CACHE", "1").strip() == "0":
            return
        built = Path(self.build_lib).resolve()
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [str(built), *filter(None, [os.environ.get("PYTHONPATH")])]))
        done = subprocess.run([sys.executable, "-m", "imekf.cli.warm_up",
                               str(built / "imekf" / "compiled")], env=env, check=False)
        if done.returncode != 0:
            print("imekf: the warm-up did not finish; the wheel has no compiled cache "
                  "(each loop compiles on first use)", file=sys.stderr)


setup(cmdclass={"build_py": BuildPyWithCompiledCache})
