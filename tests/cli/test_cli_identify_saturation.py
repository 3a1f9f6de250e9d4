"""`imekf identify` with no-load runs at several flux levels writes the motor file's
magnetising curve ([motor.saturation]), right against the saturated plant's curve."""

import json

import numpy as np
import pytest

from imekf.cli.main import main
from imekf.identify import runs
from imekf.motor.motor_file import load_motor

FLUXES = (0.948, 0.4, 0.6, 0.75, 0.9, 1.0)
"""Wb: the no-load runs' flux references, the rated no-load flux first."""


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    motor = load_motor("motulator-2.2kw-saturated")
    made = {"dc": runs.dc_test_log(motor, hold=1.0, dead_time=2e-6),
            "sa": runs.standstill_test_log(motor, duration=2.0, dwells=(0.002, 0.15),
                                           dead_time=2e-6)}
    made.update({f"nl{flux}": runs.no_load_log(motor, flux_reference=flux)
                 for flux in FLUXES})
    paths = {k: str(runs.write_log(v, folder / f"{k}.csv")) for k, v in made.items()}
    return motor, [paths["dc"], paths["sa"], *(paths[f"nl{flux}"] for flux in FLUXES)]


OPTIONS = ["--pole-pairs", "2", "--inertia", "0.015", "--no-progress", "--no-plots",
           "--no-html"]


def test_identify_writes_the_plants_magnetising_curve(tmp_path, logs, capsys):
    plant, paths = logs
    out = tmp_path / "sat.toml"
    assert main(["identify", *paths, "--out", str(out), "--split", "inverse-gamma",
                 *OPTIONS]) == 0
    assert "magnetising curve, 6 no-load runs" in capsys.readouterr().out
    curve = load_motor(out).saturation
    flux = np.linspace(0.4, 1.0, 25)  # the range of the runs
    np.testing.assert_allclose(curve.inductance(flux), plant.saturation.inductance(flux),
                               rtol=0.01)
    written = json.loads((tmp_path / "sat-fits.json").read_text())["magnetising_curve"]
    assert len(written["points"]) == len(FLUXES)
    for point in written["points"]:
        truth = plant.saturation.inductance(point["flux_wb"])
        assert point["inductance"]["value"] == pytest.approx(truth, rel=0.01)
    # magnetizing_inductance: the first run's, at the rated no-load flux (as the preset's)
    assert load_motor(out).magnetizing_inductance == pytest.approx(
        plant.magnetizing_inductance, rel=0.01)


def test_the_curve_needs_the_inverse_gamma_split(tmp_path, logs, capsys):
    _, paths = logs
    assert main(["identify", *paths, "--out", str(tmp_path / "sat.toml"), *OPTIONS]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "--split inverse-gamma" in err
    assert len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_two_flux_levels_are_refused(tmp_path, logs, capsys):
    _, paths = logs
    assert main(["identify", *paths[:4], "--out", str(tmp_path / "sat.toml"), "--split",
                 "inverse-gamma", *OPTIONS]) == 2
    err = capsys.readouterr().err
    assert "3 or more flux levels" in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
