"""The stable API: every name of ``imekf.__all__`` imports from ``imekf`` itself, and
``import imekf`` alone loads no compiled code."""

import subprocess
import sys
from pathlib import Path

import imekf


def test_every_public_name_imports_from_the_package():
    for name in imekf.__all__:
        assert getattr(imekf, name) is not None, name
    assert {"load_motor", "run_ekf", "EkfConfig", "simulate_drive", "DriveConfig", "Profile",
            "REGISTRY", "run_estimator"} <= set(imekf.__all__)


def test_the_readme_example_runs(capsys):
    """The Python example of the README, as printed there, runs and prints a NIS."""
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = readme.split("```python\n", 1)[1].split("```", 1)[0]
    assert "from imekf import" in code
    exec(compile(code, "README.md", "exec"), {})
    # about 0.36: the default R, (0.05 A)^2, is above this run's 0.02 A of noise
    assert 0.1 < float(capsys.readouterr().out.split()[-1]) < 2.0


def test_import_imekf_loads_no_compiled_code():
    code = "import sys, imekf; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "False"
