"""The stable API: every name of ``imekf.__all__`` imports from ``imekf`` itself, and
``import imekf`` alone loads no compiled code."""

import subprocess
import sys

import imekf


def test_every_public_name_imports_from_the_package():
    for name in imekf.__all__:
        assert getattr(imekf, name) is not None, name
    assert {"load_motor", "run_ekf", "EkfConfig", "simulate_drive", "DriveConfig", "Profile",
            "REGISTRY", "run_estimator"} <= set(imekf.__all__)


def test_import_imekf_loads_no_compiled_code():
    code = "import sys, imekf; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "False"
