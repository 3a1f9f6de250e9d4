"""The example main.c: builds with make and with `gcc *.c -lm`, runs a log like
`imekf estimate` does."""

import subprocess

import numpy as np
import pyarrow.csv as pacsv
import pytest
from c_helpers import require

from imekf.cli.main import main
from imekf.reports.estimate_report import DIAGNOSTIC_COLUMNS, OUTPUT_COLUMNS


@pytest.fixture(scope="module")
def float64_folder(c_filters):
    return c_filters["float64", "zoh"][0]


def test_builds_with_make_and_by_hand(float64_folder, tmp_path):
    require("make", "gcc")
    subprocess.run(["make", "-s", "-C", str(float64_folder)], check=True, capture_output=True)
    assert (float64_folder / "example").is_file()
    sources = sorted(str(p) for p in float64_folder.glob("*.c"))
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    *sources, "-lm", "-o", str(tmp_path / "a.out")], check=True)


def test_example_output_matches_imekf_estimate(float64_folder, simulate_log, tmp_path):
    require("gcc")
    exe = tmp_path / "example"
    subprocess.run(["gcc", "-O2", *sorted(str(p) for p in float64_folder.glob("*.c")), "-lm",
                    "-o", str(exe)], check=True)
    with open(tmp_path / "c.csv", "w") as out:
        subprocess.run([str(exe), str(simulate_log)], stdout=out, check=True)
    assert main(["estimate", str(simulate_log), "--motor", "motulator-2.2kw", "--out",
                 str(tmp_path / "py.csv"), "--no-progress", "--digits", "17"]) == 0
    c = pacsv.read_csv(tmp_path / "c.csv")
    py = pacsv.read_csv(tmp_path / "py.csv")
    # the estimates, named as imekf estimate names them; its innovation diagnostics
    # (nis, log_likelihood) come after them and are not computed by the C filter
    assert c.column_names == list(OUTPUT_COLUMNS)
    assert py.column_names == list(OUTPUT_COLUMNS) + list(DIAGNOSTIC_COLUMNS)
    for name in c.column_names:
        a = c[name].to_numpy()
        b = py[name].to_numpy()
        if name == "psi_angle_hat":
            a, b = np.exp(1j * a), np.exp(1j * b)
        scale = max(np.abs(b).max(), 1e-300)
        assert np.abs(a - b).max() <= 1e-9 * scale + 1e-12, name


def test_example_names_a_missing_column(float64_folder, tmp_path):
    require("gcc")
    exe = tmp_path / "example"
    subprocess.run(["gcc", *sorted(str(p) for p in float64_folder.glob("*.c")), "-lm", "-o",
                    str(exe)], check=True)
    log = tmp_path / "bad.csv"
    log.write_text("t,u_alpha,u_beta,i_alpha\n0,1,2,3\n")
    done = subprocess.run([str(exe), str(log)], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.strip() == f"error: {log}: no column i_beta"
    log.write_text("t,u_alpha,u_beta,i_alpha,i_beta\n0,1,2,3,4\n1e-4,1,x,3,4\n")
    done = subprocess.run([str(exe), str(log)], capture_output=True, text=True)
    assert done.returncode == 2
    assert "row 2: column u_beta: not a number: x" in done.stderr
