"""The stable API: every name of ``imekf.__all__`` imports from ``imekf`` itself, and
``import imekf`` alone loads no compiled code."""

import subprocess
import sys
from pathlib import Path

import pytest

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
    names = {}
    exec(compile(code, "README.md", "exec"), names)
    printed = float(capsys.readouterr().out.split()[-1])
    assert printed == names["estimate"].mean_nis
    # an independent prediction: each of the 2 innovations carries the sensor noise and
    # the ADC's quantisation (uniform, q^2 / 12), scaled by the filter's R; the state's
    # own uncertainty adds a little
    drive = names["result"].config
    q = 2 * drive.sensing.adc_full_scale / 2**drive.sensing.adc_bits
    noise = drive.sensing.current_noise
    predicted = 2 * (noise**2 + q**2 / 12) / names["EkfConfig"]().measurement_noise
    assert predicted == pytest.approx(0.325, abs=1e-3)
    assert printed == pytest.approx(predicted, rel=0.15)


def test_import_imekf_loads_no_compiled_code():
    code = "import sys, imekf; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "False"
