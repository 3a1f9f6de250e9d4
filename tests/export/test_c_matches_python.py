"""The generated C against the Python kernel (imekf.estimators.ekf.run_ekf), through ctypes.

float64: the kernel's step (ExtendedKalmanFilter, the closed loop's step) and its record
loop (run_ekf) bit for bit, every state and covariance entry of every row; the getters
within 1e-9. float32: speed within 0.5 rpm and flux magnitude
within 0.1 % of the record's largest flux, over start-up, load step and reversal;
never failing where float64 does not, the float32 covariance positive definite.
"""

import numpy as np
import pytest
from c_helpers import rpm

from imekf.estimators.ekf import EkfConfig, ExtendedKalmanFilter, run_ekf
from imekf.logs.reading import read_log

DISCRETIZATIONS = ("zoh", "euler")


def _python(motor, voltage, current, discretization):
    result = run_ekf(motor, voltage, current, EkfConfig(discretization=discretization))
    states = np.column_stack([result.stator_current, result.rotor_flux,
                              result.electrical_speed])
    return result, states


def _relative(c, py):
    return np.abs(c - py).max(axis=0) / np.abs(py).max(axis=0)


@pytest.fixture(scope="module")
def reversal(simulate_log):
    log = read_log(simulate_log)
    return log.stator_voltage, log.stator_current


@pytest.mark.parametrize("discretization", DISCRETIZATIONS)
@pytest.mark.parametrize("data", ["reversal", "noisy"])
def test_float64_within_1e9_of_the_kernel(c_filters, motulator, reversal, noisy_log, data,
                                          discretization):
    voltage, current = reversal if data == "reversal" else noisy_log[:2]
    _, c_filter = c_filters["float64", discretization]
    states, status, _, getters = c_filter.run(voltage, current)
    assert (status == 0).all()
    result, py = _python(motulator, voltage, current, discretization)
    assert _relative(states, py).max() < 1e-9
    # the getters: flux magnitude, angle and rpm as imekf estimate computes them
    assert np.abs(getters[:, 0] - result.flux_magnitude).max() < 1e-9 * result.flux_magnitude.max()
    angle_error = np.angle(np.exp(1j * (getters[:, 1] - result.flux_angle)))
    assert np.abs(angle_error[result.flux_magnitude > 1e-3]).max() < 1e-6
    assert np.abs(getters[:, 2] - result.speed_rpm).max() < 1e-9 * np.abs(result.speed_rpm).max()


@pytest.mark.parametrize("discretization", DISCRETIZATIONS)
@pytest.mark.parametrize("data", ["reversal", "noisy"])
def test_float64_is_the_kernels_step_bit_for_bit(c_filters, motulator, reversal, noisy_log,
                                                 data, discretization):
    """The C transcribes ekf_step operation for operation (the 4-term series of the
    reversal's speeds, the two scalar updates), neither side fusing a multiply-add; the
    record loop (run_ekf) gives the same numbers."""
    voltage, current = reversal if data == "reversal" else noisy_log[:2]
    _, c_filter = c_filters["float64", discretization]
    states, status, p, _ = c_filter.run(voltage, current)
    assert (status == 0).all()
    ekf = ExtendedKalmanFilter(motulator, EkfConfig(discretization=discretization))
    rows = np.tril_indices(5)
    kernel_states = np.empty_like(states)
    kernel_p = np.empty_like(p)
    for k in range(len(current)):
        if k == 0:
            ekf.correct(current[0])
        else:
            ekf.step(voltage[k - 1], current[k])
        kernel_states[k] = ekf.state
        kernel_p[k] = ekf.covariance[rows]
    np.testing.assert_array_equal(states, kernel_states)
    np.testing.assert_array_equal(p, kernel_p)
    # and the record loop's, which no fastmath flag makes round otherwise
    np.testing.assert_array_equal(states, _python(motulator, voltage, current,
                                                  discretization)[1])


@pytest.mark.parametrize("discretization", DISCRETIZATIONS)
def test_float32_within_half_an_rpm_and_a_tenth_percent_of_flux(c_filters, motulator, reversal,
                                                                discretization):
    """The reversal log holds the start-up (0 to 0.9 s), the load step (0.9 s) and the
    reversal (1.8 to 2.8 s)."""
    voltage, current = reversal
    _, c_filter = c_filters["float32", discretization]
    states, status, p, _ = c_filter.run(voltage, current)
    assert (status == 0).all(), "float32 failed where float64 does not"
    result, py = _python(motulator, voltage, current, discretization)
    speed_error = np.abs(rpm(states[:, 4] - py[:, 4]))
    flux_c = np.hypot(states[:, 2], states[:, 3])
    flux_error = np.abs(flux_c - result.flux_magnitude) / result.flux_magnitude.max()
    t = np.arange(len(voltage)) * 1e-4
    for name, rows in (("start-up", t < 0.9), ("load step", (t >= 0.9) & (t < 1.8)),
                       ("reversal", t >= 1.8)):
        assert speed_error[rows].max() < 0.5, name
        assert flux_error[rows].max() < 1e-3, name
    # the stored triangle is the covariance: positive definite in double precision too
    for row in p[:: len(p) // 50]:
        full = np.zeros((5, 5))
        full[np.tril_indices(5)] = row
        full = full + np.tril(full, -1).T
        np.linalg.cholesky(full)


@pytest.mark.parametrize("discretization", DISCRETIZATIONS)
def test_float32_does_not_fail_on_the_noisy_log(c_filters, motulator, noisy_log,
                                                discretization):
    """Started from zero with the wide default P0 on a running, loaded motor: the first
    0.1 s converge, after that float32 stays within 0.5 rpm and 0.1 % flux."""
    voltage, current, _ = noisy_log
    _, c_filter = c_filters["float32", discretization]
    states, status, _, _ = c_filter.run(voltage, current)
    assert (status == 0).all()
    result, py = _python(motulator, voltage, current, discretization)
    settled = slice(1000, None)
    assert np.abs(rpm(states[settled, 4] - py[settled, 4])).max() < 0.5
    flux_c = np.hypot(states[:, 2], states[:, 3])
    assert (np.abs(flux_c - result.flux_magnitude)[settled].max()
            < 1e-3 * result.flux_magnitude.max())


def test_a_diverging_filter_is_reported_as_the_kernel_reports_it(c_filters, motulator):
    """Not-finite input: the C returns the kernel's NOT_FINITE status at the same row."""
    _, c_filter = c_filters["float64", "zoh"]
    voltage = np.zeros((20, 2))
    current = np.zeros((20, 2))
    current[7, 0] = np.inf
    _, status, _, _ = c_filter.run(voltage, current)
    from imekf.errors import DivergenceError
    from imekf.estimators import ekf_kernel

    with pytest.raises(DivergenceError) as caught:
        run_ekf(motulator, voltage, current, EkfConfig())
    assert len(status) == caught.value.sample_index + 1 == 8
    assert status[-1] == ekf_kernel.NOT_FINITE
