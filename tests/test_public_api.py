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


def test_the_readme_example_runs_through_the_public_names():
    motor = imekf.load_motor("motulator-2.2kw")
    result = imekf.simulate_drive(motor, imekf.DriveConfig(),
                                  imekf.Profile.ramp(0.4, 0.6, 0.0, 600.0), 0.0, 0.8)
    estimate = imekf.run_ekf(motor, result.applied_voltage, result.sampled_current,
                             imekf.EkfConfig(initial_covariance=(0.01, 0.01, 1e-6, 1e-6, 1.0)))
    assert abs(estimate.speed_rpm[-1] - result.speed_rpm[-1]) < 10.0


def test_import_imekf_loads_no_compiled_code():
    code = "import sys, imekf; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "False"
