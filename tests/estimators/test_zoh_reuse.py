"""The ZOH coefficients reused across speeds: ``EkfConfig.zoh_reuse_tolerance``.

- the setting: default 0, validated (>= 0, finite, a number), read from an ``[ekf]``
  table with errors that name the file and the key;
- tolerance 0 is the exact loop, bit for bit (the loop Numba compiles without the
  option's branches), and the Euler model ignores the option;
- a positive tolerance: the loop gives the numbers of its definition
  (``filter_model.reused_zoh_model`` step by step), the same in chunks as in one call,
  approaches the exact filter as the tolerance goes to 0, moves the estimates by no more
  than measured (docs/performance.md) at the measured 1 rad/s and reports a failure at
  the row the exact loop does.
(Plain Python against the compiled loop, with the option: ``test_step_shortcuts.py``.)
"""

import numpy as np
import pytest
from sim_data import loaded_steady_state_log

from imekf.errors import ImekfError, ParameterError
from imekf.estimators import ekf_kernel as kernel
from imekf.estimators import filter_model as fm
from imekf.estimators.config_file import ekf_config_from_mapping, read_ekf_config
from imekf.estimators.ekf import MEASURED_ZOH_REUSE_TOLERANCE, EkfConfig, run_ekf

# --- the setting ---------------------------------------------------------------------------


def test_default_is_the_exact_step():
    assert EkfConfig().zoh_reuse_tolerance == fm.DEFAULT_ZOH_REUSE_TOLERANCE == 0.0
    assert MEASURED_ZOH_REUSE_TOLERANCE == 1.0
    value = EkfConfig(zoh_reuse_tolerance=1).zoh_reuse_tolerance  # an integer becomes a float
    assert value == 1.0 and isinstance(value, float)


@pytest.mark.parametrize("value, message", [
    (-0.5, "must be zero or positive, got -0.5"),
    (float("nan"), "must be finite, got nan"),
    (float("inf"), "must be finite, got inf"),
    (True, "must be a number, got True"),
    ("1", "must be a number, got '1'"),
])
def test_bad_tolerances_are_refused_by_name(value, message):
    with pytest.raises(ParameterError, match="ekf.zoh_reuse_tolerance " + message):
        EkfConfig(zoh_reuse_tolerance=value)
    with pytest.raises(ImekfError, match=r"f\.toml \[ekf\]: .*zoh_reuse_tolerance"):
        ekf_config_from_mapping({"zoh_reuse_tolerance": value}, "f.toml [ekf]")


def test_config_file_key(tmp_path):
    path = tmp_path / "ekf.toml"
    path.write_text("[ekf]\nzoh_reuse_tolerance = 1\n")
    assert read_ekf_config(path).zoh_reuse_tolerance == 1.0
    path.write_text("[ekf]\nzoh_reuse_tolerance = -1.0\n")
    with pytest.raises(ImekfError, match=r"ekf\.toml \[ekf\]: .*zoh_reuse_tolerance.*-1\.0"):
        read_ekf_config(path)


# --- the loop ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def records(loaded_motor):
    """A loaded steady state (the filter converging from zero in its first rows) and a
    direct-on-line start at half load (the speed ramping), 0.15 s each."""
    loaded = loaded_steady_state_log(loaded_motor, loaded_motor.rated_torque, duration=0.15,
                                     settle=0.5)
    ramp = loaded_steady_state_log(loaded_motor, 0.5 * loaded_motor.rated_torque,
                                   duration=0.15, settle=0.0)
    return {"loaded": loaded, "ramp": ramp}


def _rows(motor, voltage, current, config, chunks=(0,), tolerance=None):
    """The record loop over the record (in consecutive calls starting at ``chunks``):
    run_rows without the tolerance (None), else run_sequence with it; states, covariance
    diagonals, innovations."""
    n = len(current)
    T = config.resolved_sample_period
    outputs = (np.empty((n, 5)), np.empty((n, 5)), np.empty((n, 2)))
    x, P = np.array(config.initial_state), config.initial_covariance_matrix.copy()
    bounds = (*chunks, n)
    for start, stop in zip(bounds[:-1], bounds[1:], strict=True):
        if tolerance is None:
            status, _ = kernel.run_rows(
                x, P, voltage, current, config.process_noise, config.measurement_covariance,
                fm.filter_constants(motor.pack(), T), T, config.discretization_code, start,
                stop, *outputs, np.empty(0))
        else:
            status, _ = kernel.run_sequence(
                x, P, voltage, current, config.process_noise, config.measurement_covariance,
                motor.pack(), T, config.discretization_code, start, stop, *outputs, tolerance)
        assert status == kernel.OK
    return outputs


def _equal(a, b):
    return all(np.array_equal(u, v) for u, v in zip(a, b, strict=True))


@pytest.mark.parametrize("discretization", ["zoh", "euler"])
def test_tolerance_zero_is_the_exact_loop_bit_for_bit(loaded_motor, records, discretization):
    voltage, current, _ = records["ramp"]
    config = EkfConfig(discretization=discretization)
    exact = _rows(loaded_motor, voltage, current, config)
    assert _equal(_rows(loaded_motor, voltage, current, config, tolerance=0.0), exact)
    result = run_ekf(loaded_motor, voltage, current, config)  # run_sequence, tolerance 0
    assert _equal((np.column_stack([result.stator_current, result.rotor_flux,
                                    result.electrical_speed]), result.covariance_diagonal,
                   result.innovation), exact)
    reused = run_ekf(loaded_motor, voltage, current, config.with_changes(
        zoh_reuse_tolerance=1.0))
    if discretization == "euler":  # ignored
        assert np.array_equal(reused.electrical_speed, result.electrical_speed)
    else:  # the check above could fail: a tolerance does move the estimates
        assert not np.array_equal(reused.electrical_speed, result.electrical_speed)


def _by_definition(motor, voltage, current, config, tolerance):
    """The filter with filter_model.reused_zoh_model at each step, step by step."""
    T = config.resolved_sample_period
    constants = fm.filter_constants(motor.pack(), T)
    q = kernel.lower_triangle(config.process_noise)
    R = config.measurement_covariance
    r = (R[0, 0], R[1, 0], R[1, 1])
    x = tuple(config.initial_state)
    p = kernel.lower_triangle(config.initial_covariance_matrix)
    speeds = []
    for k in range(len(current)):
        if k > 0:
            x, jacobian = fm.reused_zoh_model(x, voltage[k - 1, 0], voltage[k - 1, 1],
                                              constants, T, tolerance)
            p = kernel.covariance_prediction(p, jacobian, q)
        x, p, _, ok = kernel.update(x, p, current[k, 0], current[k, 1], r)
        assert ok
        speeds.append(x[4])
    return np.array(speeds)


def test_the_loop_is_its_definition(loaded_motor, records):
    """Coefficients kept between grid points (two of them) give the model of the
    definition at every step (equal to rounding: the loop is one compiled function,
    the definition's pieces others, with other fused multiply-adds)."""
    voltage, current, _ = records["ramp"]
    voltage, current = voltage[:400], current[:400]
    config = EkfConfig()
    states, _, _ = _rows(loaded_motor, voltage, current, config, tolerance=1.0)
    want = _by_definition(loaded_motor, voltage, current, config, 1.0)
    np.testing.assert_allclose(states[:, 4], want, rtol=0,
                               atol=1e-12 * np.abs(want).max())


@pytest.mark.parametrize("name", ["loaded", "ramp"])
def test_chunks_give_the_whole_run_bit_for_bit(loaded_motor, records, name):
    """Which coefficients a step uses depends on the speed alone, not on the call."""
    voltage, current, _ = records[name]
    config = EkfConfig()
    whole = _rows(loaded_motor, voltage, current, config, tolerance=1.0)
    chunked = _rows(loaded_motor, voltage, current, config, chunks=(0, 333, 334, 1000),
                    tolerance=1.0)
    assert _equal(chunked, whole)


def test_a_small_tolerance_is_the_exact_filter(loaded_motor, records):
    voltage, current, _ = records["loaded"]
    config = EkfConfig()
    exact = _rows(loaded_motor, voltage, current, config)
    reused = _rows(loaded_motor, voltage, current, config, tolerance=1e-9)
    for got, want in zip(reused, exact, strict=True):
        scale = np.abs(want).max(axis=0)
        np.testing.assert_allclose(got / scale, want / scale, rtol=0, atol=1e-11)


@pytest.mark.parametrize("name, after_convergence", [("loaded", 1e-3), ("ramp", 1e-3)])
def test_the_measured_tolerance_moves_the_estimates_little(loaded_motor, records, name,
                                                           after_convergence):
    """At 1 rad/s (measured on these records: speed moved by up to 3.2e-2 rad/s
    while the filter converges from zero, 2.4e-4 after 0.1 s; rms speed error against the
    plant's after 0.1 s changed by 5e-5 of itself)."""
    voltage, current, truth = records[name]
    exact = run_ekf(loaded_motor, voltage, current, EkfConfig())
    reused = run_ekf(loaded_motor, voltage, current,
                     EkfConfig(zoh_reuse_tolerance=MEASURED_ZOH_REUSE_TOLERANCE))
    moved = np.abs(reused.electrical_speed - exact.electrical_speed)
    assert 0 < moved.max() < 0.1  # rad/s
    assert moved[1000:].max() < after_convergence
    assert np.abs(reused.rotor_flux - exact.rotor_flux).max() < 5e-3  # Wb

    def rms(result):
        return np.sqrt(np.mean((result.electrical_speed[1000:] - truth[1000:, 4]) ** 2))

    assert abs(rms(reused) - rms(exact)) < 1e-3 * rms(exact)


def test_a_failure_is_reported_where_the_exact_loop_reports_it(loaded_motor, records):
    voltage, current, _ = records["loaded"]
    voltage = voltage.copy()
    voltage[40] = np.inf
    n = len(current)
    reports = []
    for tolerance in (0.0, 1.0):
        config = EkfConfig(zoh_reuse_tolerance=tolerance)
        status, row = kernel.run_sequence(
            np.zeros(5), config.initial_covariance_matrix, voltage, current,
            config.process_noise, config.measurement_covariance, loaded_motor.pack(),
            config.resolved_sample_period, config.discretization_code, 0, n,
            np.empty((n, 5)), np.empty((n, 5)), np.empty((n, 2)), tolerance)
        reports.append((status, row))
    assert reports[0] == reports[1]
    assert reports[0][0] != kernel.OK and reports[0][1] == 41


def test_imekf_estimate_takes_the_setting(tmp_path, loaded_motor, records, capsys):
    """From an [ekf] file through the streamed record loop: the summary names the option
    and the speeds are those of run_ekf with it (to the 17 digits written)."""
    from imekf.cli.main import main
    from imekf.io.tables import read_table, write_table

    voltage, current, _ = records["ramp"]
    n = len(current)
    log = tmp_path / "log.csv"
    write_table(log, {"t": np.arange(n) * 1e-4, "u_alpha": voltage[:, 0],
                      "u_beta": voltage[:, 1], "i_alpha": current[:, 0],
                      "i_beta": current[:, 1]})
    config = tmp_path / "ekf.toml"
    config.write_text("[ekf]\nzoh_reuse_tolerance = 1.0\n")
    out = tmp_path / "est.csv"
    assert main(["estimate", str(log), "--motor", "motulator-2.2kw", "--config", str(config),
                 "--out", str(out), "--no-progress", "--digits", "17"]) == 0
    assert "coefficients reused within 1 rad/s" in capsys.readouterr().out
    logged = read_table(log)
    want = run_ekf(loaded_motor, np.column_stack([logged["u_alpha"], logged["u_beta"]]),
                   np.column_stack([logged["i_alpha"], logged["i_beta"]]),
                   EkfConfig(zoh_reuse_tolerance=1.0))
    exact = run_ekf(loaded_motor, voltage, current, EkfConfig())
    got = read_table(out)["omega_hat"]
    np.testing.assert_allclose(got, want.electrical_speed, rtol=1e-15, atol=0)
    assert not np.allclose(got, exact.electrical_speed, rtol=1e-9, atol=0)


def test_the_c_export_says_it_runs_the_exact_step(loaded_motor):
    from imekf.export.c_code import _settings_lines

    def line(config):
        return next(x for x in _settings_lines(loaded_motor, config, "double")
                    if "zoh_reuse_tolerance" in x)

    assert line(EkfConfig()) == "  zoh_reuse_tolerance = 0.0"
    assert "not in this C: it runs the exact step" in line(EkfConfig(zoh_reuse_tolerance=1.0))
