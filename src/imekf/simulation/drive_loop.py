"""The compiled closed loop of the drive: plant, current sampling, EKF, FOC, inverter.

Timing of one period k (t_k = k T), as on a DSP that samples at the start of
the PWM period, computes during it, and loads the new duty cycles for the next:

1. sample the plant current at t_k (true current + noise + offset on phases
   a and b, quantised by the ADC, c = -a - b, Clarke);
2. estimator step (k >= 1, :func:`imekf.estimators.registry.estimator_step`):
   predict over [t_k-1, t_k) with the voltage applied over that interval (the
   command computed at t_k-2, or the inverter's true average voltage of that
   interval), correct with the current of step 1; at k = 0 the initial
   estimate stands;
3. controller (:func:`imekf.control.foc.foc_step`) from the estimate
   (sensorless) or the true plant state (sensored): the voltage reference
   u*_k, which the inverter applies over [t_k+1, t_k+2);
4. the plant integrates [t_k, t_k+1) with the command computed at t_k-1
   (zero at k = 0), RK4 sub-steps (:func:`imekf.motor.plant.rk4_advance`):
   averaged inverter, one constant voltage (ideal, or with the inverter's dead time
   and drops from the currents at t_k,
   :func:`imekf.inverter.svm.average_voltage_with_errors`); switched inverter, each
   segment of :func:`imekf.inverter.svm.switched_segments` in turn (dead time and
   drops, currents from t_k).

Constants come in NamedTuples (:class:`DriveSettings`, :class:`References`,
:class:`~imekf.control.foc.ControllerSettings`); everything the loop remembers lives
in arrays passed in (the plant state, the estimator's
:class:`~imekf.estimators.registry.Workspace`, the controller state, the loop memory),
so consecutive calls over [k_start, k_stop) continue exactly. Row k of the log (row
k - k_start of a call's log) holds the values at t_k (plant state before step 4,
posterior estimate, references) and the voltages of period k (slots ``L_*``).
:func:`run_drive_logged` runs a long range in blocks of :data:`LOG_BLOCK_ROWS` rows and
keeps the log as one record of separate quantities (the arrays of the result).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from imekf.control.foc import (
    N_OUTPUTS,
    O_FLUX_REF,
    O_I_D,
    O_I_D_REF,
    O_I_Q,
    O_I_Q_REF,
    O_SPEED_REF,
    O_SYNCHRONOUS_SPEED,
    O_TORQUE_REF,
    O_U_ALPHA,
    O_U_BETA,
    foc_step,
)
from imekf.estimators.filter_model import filter_constants
from imekf.estimators.registry import loop_estimator_step
from imekf.estimators.speed_noise import S_ACCELERATION
from imekf.estimators.status import OK
from imekf.frames import clarke, inverse_clarke
from imekf.inverter.svm import (
    MAX_SWITCHED_SEGMENTS,
    average_voltage,
    average_voltage_with_errors,
    compensate_dead_time,
    duty_cycles,
    half_carrier_segments,
    switched_segments,
)
from imekf.motor.model import electromagnetic_torque
from imekf.motor.parameters import POLE_PAIRS
from imekf.motor.plant import rk4_advance
from imekf.precompiled import njit
from imekf.simulation.profiles import evaluate

INVERTER_AVERAGED = 0
INVERTER_SWITCHED = 1
INVERTER_AVERAGED_ERRORS = 2
FEED_COMMANDED = 0
FEED_TRUE_AVERAGE = 1
FEED_RECONSTRUCTED = 2


class DriveSettings(NamedTuple):
    """Constant settings of the loop (one argument of :func:`run_drive`).

    Attributes
    ----------
    sample_period : float
        T, s: sampling, control, PWM and estimator period (the only copy the loop has).
    dc_link_voltage : float
        u_dc of the inverter, V.
    dead_time : float
        The inverter's dead time, s (not the ideal averaged inverter).
    inverter : int
        :data:`INVERTER_AVERAGED`, :data:`INVERTER_SWITCHED` or
        :data:`INVERTER_AVERAGED_ERRORS`.
    estimator_voltage : int
        :data:`FEED_COMMANDED`, :data:`FEED_TRUE_AVERAGE` or :data:`FEED_RECONSTRUCTED`
        (:func:`imekf.inverter.svm.average_voltage_with_errors` from the duty cycles, the
        DC link, the measured currents and the ``compensation_*`` model).
    sensorless : bool
        The controller uses the estimate (True) or the plant's true flux and speed.
    discretization : int
        Filter model code of the paper's EKF.
    substeps : int
        RK4 sub-steps per period.
    adc_lsb : float
        A per code; 0 = no quantisation.
    adc_min_code, adc_max_code : float
        Most negative and most positive ADC code.
    offset_a, offset_b : float
        ADC offsets of phases a and b, A.
    estimator : int
        Registry code of the estimator (:mod:`imekf.estimators.registry`).
    covariance_logged : int
        Diagonal entries of the estimator's covariance written to the log (0 for an
        estimator without one, at most 5).
    extras_logged : int
        State entries after the paper's five written to the log (an EKF variant's extra
        states, :attr:`~imekf.estimators.registry.EstimatorSpec.extras`; at most
        :data:`N_LOGGED_EXTRAS`).
    double_update : bool
        PWM with double update: each period is half a carrier period, rising halves
        at even k, falling at odd k (switched inverter,
        :func:`imekf.inverter.svm.half_carrier_segments`); False: one carrier period
        per sample period (single update).
    overmodulation : bool
        Duty cycles from voltages up to the SVM hexagon (else the linear range).
    dead_time_compensation : bool
        Feed the inverter's voltage error forward into the duty cycles from the currents
        measured when the command was computed, with the ``compensation_*`` model
        (:func:`imekf.inverter.svm.compensate_dead_time`).
    sign_current, threshold_voltage, on_resistance : float
        The inverter's i_c of the smooth sign (A, 0: the hard sign), device threshold
        voltage (V) and on-state resistance (ohm)
        (:func:`imekf.inverter.svm.duty_error`).
    compensation_dead_time, compensation_sign_current, compensation_threshold_voltage, \
compensation_on_resistance : float
        The drive's model of its inverter, which the compensation and the reconstruction
        use (s, A, V, ohm).
    compensation_linear_sign : bool
        That model's soft sign is a linear zone (else the smooth atan).
    offset_correction_a, offset_correction_b : float
        Offsets subtracted from the ADC readings of phases a and b (the standstill
        calibration), A.
    overcurrent_trip : float
        Trip when a measured phase current exceeds this magnitude, A (0: off).
    overspeed_trip : float
        Trip when the controller's output (synchronous) frequency exceeds this
        magnitude, electrical rad/s (0: off): what a sensorless drive knows of its speed.
    """

    sample_period: float
    dc_link_voltage: float
    dead_time: float
    inverter: int
    estimator_voltage: int
    sensorless: bool
    discretization: int
    substeps: int
    adc_lsb: float
    adc_min_code: float
    adc_max_code: float
    offset_a: float
    offset_b: float
    estimator: int
    covariance_logged: int
    extras_logged: int
    double_update: bool
    overmodulation: bool
    dead_time_compensation: bool
    sign_current: float
    threshold_voltage: float
    on_resistance: float
    compensation_dead_time: float
    compensation_linear_sign: bool
    compensation_sign_current: float
    compensation_threshold_voltage: float
    compensation_on_resistance: float
    offset_correction_a: float
    offset_correction_b: float
    overcurrent_trip: float
    overspeed_trip: float


class References(NamedTuple):
    """Speed reference and load torque corners (:class:`~.profiles.Profile` arrays).

    Attributes
    ----------
    speed_times, speed_values : ndarray
        s, electrical rad/s.
    load_times, load_values : ndarray
        s, N m.
    """

    speed_times: np.ndarray
    speed_values: np.ndarray
    load_times: np.ndarray
    load_values: np.ndarray


# Slots of the loop memory carried between periods and chunks.
M_U_NEXT_ALPHA = 0  # command computed at t_k-1, applied over [t_k, t_k+1), V
M_U_NEXT_BETA = 1
M_U_FILTER_ALPHA = 2  # voltage the estimator uses over [t_k-1, t_k), V
M_U_FILTER_BETA = 3
M_I_A = 4  # measured phase currents a, b when the command applied next was computed, A
M_I_B = 5
M_ACCELERATION = 6  # |acceleration| commanded up to t_k-1, held, electrical rad/s^2
N_MEMORY = 7

# Columns of the log (one row per sample instant t_k).
L_CURRENT = 0  # true stator current alpha, beta (2), A
L_FLUX = 2  # true rotor flux alpha, beta (2), Wb
L_SPEED = 4  # true rotor speed, electrical rad/s
L_TORQUE = 5  # electromagnetic torque, N m
L_ESTIMATE = 6  # estimator posterior (5): current (2), flux (2), speed
L_SPEED_REF = 11  # speed reference used, electrical rad/s
L_FLUX_REF = 12  # psi*, Wb
L_CURRENT_REF = 13  # i_d*, i_q* (2), A
L_CURRENT_DQ = 15  # measured i_d, i_q in the controller frame (2), A
L_VOLTAGE_REF = 17  # voltage reference computed at t_k, alpha, beta (2), V
L_VOLTAGE_APPLIED = 19  # average voltage applied over [t_k, t_k+1) (2), V
L_LOAD = 21  # load torque over [t_k, t_k+1), N m
L_SAMPLED_CURRENT = 22  # ADC current alpha, beta (2), A
L_COVARIANCE = 24  # diagonal of P (5)
L_TORQUE_REF = 29  # T*, N m
L_EXTRAS = 30  # entries 5, 6, 7 of a variant's state (N_LOGGED_EXTRAS; NaN if none)
N_LOGGED_EXTRAS = 3
L_VOLTAGE_ESTIMATOR = 33  # voltage the estimator is given for [t_k, t_k+1) (2), V
N_LOG = 35

PLANT_NOT_FINITE = 101
"""Status returned when the plant state stops being finite (estimator codes are below 100)."""
TRIP_OVERCURRENT = 102
"""The drive tripped: a measured phase current above :attr:`DriveSettings.overcurrent_trip`."""
TRIP_OVERSPEED = 103
"""The drive tripped: its output frequency above :attr:`DriveSettings.overspeed_trip`."""


@njit(cache=True)
def adc_sample(current, noise, offset, lsb, min_code, max_code):
    """One phase current through the sensor and the ADC, A.

    Mid-tread quantiser: code = round((i + noise + offset) / lsb) clipped to
    [min_code, max_code]; value = code lsb. ``lsb`` zero skips quantisation.
    """
    value = current + noise + offset
    if lsb > 0.0:
        code = math.floor(value / lsb + 0.5)
        code = min(max(code, min_code), max_code)
        value = code * lsb
    return value


CATCH_UP_ERROR_RPM = 10.0
"""rpm: while the speed feedback is further than this from the reference, the drive is
still executing the acceleration its reference commanded (a motor held back by a limit,
e.g. the breakdown limit at low flux, catching up after the reference has stopped
ramping), and the commanded acceleration is held. Above the speed estimate's ramp lag
of the shipped scenarios (at most 4 rpm with the rule) and below the 310 rpm by which
`magnetise-from-zero`'s motor trails its reference at the ramp's end."""


@njit(cache=True, nogil=True)  # releases the GIL: drives can run in parallel threads
def run_drive(k_start, k_stop, plant_params, model_params, drive, controller, references,
              noise, x, workspace, control_state, memory, log, estimator):
    """Run periods k_start .. k_stop - 1 of the closed loop, state updated in place.

    Parameters
    ----------
    k_start, k_stop : int
        Period range.
    plant_params, model_params : ndarray
        Packed parameters of the true motor and of the controller's and
        estimator's model of it.
    drive : DriveSettings
        Loop settings.
    controller : ControllerSettings
        :func:`imekf.control.foc.controller_settings`.
    references : References
        Speed reference and load torque corners.
    noise : ndarray, shape (k_stop - k_start, 2)
        Current-sensor noise of phases a and b for these periods, A.
    x : ndarray, shape (5,)
        Plant state at t_k_start; advanced.
    workspace : Workspace
        The estimator's arrays (:func:`imekf.estimators.registry.make_workspace`),
        posterior at t_k_start - 1 (or the initial estimate); advanced.
    control_state : ndarray
        Controller memory; updated.
    memory : ndarray, shape (N_MEMORY,)
        Loop memory (slots ``M_*``); updated.
    log : ndarray, shape (k_stop - k_start, N_LOG)
        Row k - k_start is written for period k (slots ``L_*``; :func:`run_drive_logged`
        keeps these rows of a long run).

    Returns
    -------
    (int, int)
        (status, index): (0, -1) when all periods ran; otherwise the estimator
        status code (or :data:`PLANT_NOT_FINITE`, a trip code) and the period where it
        failed (log rows from it on are not valid).
    """
    T = drive.sample_period
    u_dc = drive.dc_link_voltage
    switched = drive.inverter == INVERTER_SWITCHED
    with_errors = drive.inverter == INVERTER_AVERAGED_ERRORS
    true_average = drive.estimator_voltage == FEED_TRUE_AVERAGE
    reconstructed = drive.estimator_voltage == FEED_RECONSTRUCTED
    n_substeps = drive.substeps
    estimate = workspace.state
    P = workspace.covariance

    constants = filter_constants(model_params, T)
    hold_decay = math.exp(-T * 2.0 * controller.ki_speed / controller.kp_speed)
    catch_up_error = CATCH_UP_ERROR_RPM * 2.0 * math.pi / 60.0 * model_params[POLE_PAIRS]
    out = np.zeros(N_OUTPUTS)
    seg_duration = np.zeros(MAX_SWITCHED_SEGMENTS)
    seg_u_alpha = np.zeros(MAX_SWITCHED_SEGMENTS)
    seg_u_beta = np.zeros(MAX_SWITCHED_SEGMENTS)

    for k in range(k_start, k_stop):
        t = k * T
        j = k - k_start

        # 1. current sampling at t_k
        i_a, i_b, _ = inverse_clarke(x[0], x[1])
        s_a = adc_sample(i_a, noise[j, 0], drive.offset_a, drive.adc_lsb, drive.adc_min_code,
                         drive.adc_max_code) - drive.offset_correction_a
        s_b = adc_sample(i_b, noise[j, 1], drive.offset_b, drive.adc_lsb, drive.adc_min_code,
                         drive.adc_max_code) - drive.offset_correction_b
        y_alpha, y_beta = clarke(s_a, s_b, -s_a - s_b)
        if drive.overcurrent_trip > 0.0 and max(abs(s_a), abs(s_b), abs(s_a + s_b)) \
                > drive.overcurrent_trip:
            return TRIP_OVERCURRENT, k

        # 2. estimator over [t_k-1, t_k), told the acceleration commanded at t_k-1
        #    (imekf.estimators.speed_noise; read only when the rule is on)
        if k > 0:
            workspace.schedule[S_ACCELERATION] = memory[M_ACCELERATION]
            status = loop_estimator_step(estimator, workspace, memory[M_U_FILTER_ALPHA],
                                         memory[M_U_FILTER_BETA], y_alpha, y_beta, x[4],
                                         model_params, constants, T, drive.discretization)
            if status != OK:
                return status, k

        # 3. controller
        speed_ref, speed_slope = evaluate(t, references.speed_times, references.speed_values, T)
        if drive.sensorless:
            foc_step(t, T, speed_ref, speed_slope, y_alpha, y_beta, estimate[2], estimate[3],
                     estimate[4], model_params, controller, control_state, out)
        else:
            foc_step(t, T, speed_ref, speed_slope, y_alpha, y_beta, x[2], x[3], x[4],
                     model_params, controller, control_state, out)

        if drive.overspeed_trip > 0.0 and abs(out[O_SYNCHRONOUS_SPEED]) > drive.overspeed_trip:
            return TRIP_OVERSPEED, k

        row = log[j]
        for m in range(2):
            row[L_CURRENT + m] = x[m]
            row[L_FLUX + m] = x[2 + m]
        row[L_SPEED] = x[4]
        row[L_TORQUE] = electromagnetic_torque(x[0], x[1], x[2], x[3], plant_params)
        for m in range(5):
            row[L_ESTIMATE + m] = estimate[m]
        for m in range(drive.covariance_logged):
            row[L_COVARIANCE + m] = P[m, m]
        for m in range(N_LOGGED_EXTRAS):
            row[L_EXTRAS + m] = estimate[5 + m] if m < drive.extras_logged else math.nan
        row[L_SPEED_REF] = out[O_SPEED_REF]
        row[L_FLUX_REF] = out[O_FLUX_REF]
        row[L_CURRENT_REF] = out[O_I_D_REF]
        row[L_CURRENT_REF + 1] = out[O_I_Q_REF]
        row[L_CURRENT_DQ] = out[O_I_D]
        row[L_CURRENT_DQ + 1] = out[O_I_Q]
        row[L_VOLTAGE_REF] = out[O_U_ALPHA]
        row[L_VOLTAGE_REF + 1] = out[O_U_BETA]
        row[L_SAMPLED_CURRENT] = y_alpha
        row[L_SAMPLED_CURRENT + 1] = y_beta
        row[L_TORQUE_REF] = out[O_TORQUE_REF]

        # 4. plant over [t_k, t_k+1) with the command computed at t_k-1
        load, _ = evaluate(t, references.load_times, references.load_values, T)
        u_alpha = memory[M_U_NEXT_ALPHA]
        u_beta = memory[M_U_NEXT_BETA]
        d_a, d_b, d_c = duty_cycles(u_alpha, u_beta, u_dc, drive.overmodulation)
        if drive.dead_time_compensation:
            m_a = memory[M_I_A]
            m_b = memory[M_I_B]
            d_a, d_b, d_c = compensate_dead_time(
                d_a, d_b, d_c, m_a, m_b, -m_a - m_b, u_dc, drive.compensation_dead_time, T,
                drive.compensation_sign_current, drive.compensation_threshold_voltage,
                drive.compensation_on_resistance, drive.compensation_linear_sign)
        if switched:
            i_a, i_b, i_c = inverse_clarke(x[0], x[1])
            if drive.double_update:
                count = half_carrier_segments(d_a, d_b, d_c, u_dc, drive.dead_time, i_a, i_b,
                                              i_c, T, k % 2 == 1, seg_duration, seg_u_alpha,
                                              seg_u_beta, drive.sign_current,
                                              drive.threshold_voltage, drive.on_resistance)
            else:
                count = switched_segments(d_a, d_b, d_c, u_dc, drive.dead_time, i_a, i_b,
                                          i_c, T, seg_duration, seg_u_alpha, seg_u_beta,
                                          drive.sign_current, drive.threshold_voltage,
                                          drive.on_resistance)
            avg_alpha = 0.0
            avg_beta = 0.0
            for s in range(count):
                duration = seg_duration[s]
                steps = max(1, int(math.ceil(n_substeps * duration / T - 1e-9)))
                rk4_advance(x, seg_u_alpha[s], seg_u_beta[s], load, False, plant_params,
                            duration, steps)
                avg_alpha += duration * seg_u_alpha[s]
                avg_beta += duration * seg_u_beta[s]
            avg_alpha /= T
            avg_beta /= T
        else:
            if with_errors:
                i_a, i_b, i_c = inverse_clarke(x[0], x[1])
                avg_alpha, avg_beta = average_voltage_with_errors(
                    d_a, d_b, d_c, i_a, i_b, i_c, u_dc, drive.dead_time, T,
                    drive.sign_current, drive.threshold_voltage, drive.on_resistance)
            else:
                avg_alpha, avg_beta = average_voltage(d_a, d_b, d_c, u_dc)
            rk4_advance(x, avg_alpha, avg_beta, load, False, plant_params, T, n_substeps)
        row[L_VOLTAGE_APPLIED] = avg_alpha
        row[L_VOLTAGE_APPLIED + 1] = avg_beta
        row[L_LOAD] = load

        if true_average:
            memory[M_U_FILTER_ALPHA] = avg_alpha
            memory[M_U_FILTER_BETA] = avg_beta
        elif reconstructed:
            memory[M_U_FILTER_ALPHA], memory[M_U_FILTER_BETA] = average_voltage_with_errors(
                d_a, d_b, d_c, s_a, s_b, -s_a - s_b, u_dc, drive.compensation_dead_time, T,
                drive.compensation_sign_current, drive.compensation_threshold_voltage,
                drive.compensation_on_resistance, drive.compensation_linear_sign)
        else:
            memory[M_U_FILTER_ALPHA] = u_alpha
            memory[M_U_FILTER_BETA] = u_beta
        row[L_VOLTAGE_ESTIMATOR] = memory[M_U_FILTER_ALPHA]
        row[L_VOLTAGE_ESTIMATOR + 1] = memory[M_U_FILTER_BETA]
        memory[M_U_NEXT_ALPHA] = out[O_U_ALPHA]
        memory[M_U_NEXT_BETA] = out[O_U_BETA]
        memory[M_I_A] = s_a
        memory[M_I_B] = s_b
        # the acceleration the reference commands (zero while magnetising), its
        # magnitude held while the speed has not caught up with the reference and then
        # decaying with the speed loop's bandwidth alpha_s = 2 ki / kp
        slope = 0.0 if t < controller.magnetizing_time else abs(speed_slope)
        feedback = estimate[4] if drive.sensorless else x[4]
        held = memory[M_ACCELERATION]
        if abs(out[O_SPEED_REF] - feedback) <= catch_up_error:
            held *= hold_decay
        memory[M_ACCELERATION] = max(slope, held)

        for m in range(5):
            if not math.isfinite(x[m]):
                return PLANT_NOT_FINITE, k
    return OK, -1


LOG_COLUMNS = (
    (L_CURRENT, 2), (L_FLUX, 2), (L_SPEED, 1), (L_TORQUE, 1), (L_ESTIMATE, 2),
    (L_ESTIMATE + 2, 2), (L_ESTIMATE + 4, 1), (L_COVARIANCE, 5), (L_SPEED_REF, 1),
    (L_FLUX_REF, 1), (L_TORQUE_REF, 1), (L_CURRENT_REF, 2), (L_CURRENT_DQ, 2),
    (L_VOLTAGE_REF, 2), (L_VOLTAGE_APPLIED, 2), (L_LOAD, 1), (L_SAMPLED_CURRENT, 2),
    (L_EXTRAS, N_LOGGED_EXTRAS), (L_VOLTAGE_ESTIMATOR, 2),
)
"""(first slot, width) of each quantity of the log, in the order of the record of
:func:`run_drive_logged` (every slot once)."""
LOG_BLOCK_ROWS = 512
"""Rows of the log block :func:`run_drive_logged` fills and copies in turn: 127 kB,
which stays in a core's cache (a whole 3-s run's log is 7.4 MB)."""


@njit(cache=True, nogil=True)  # releases the GIL: drives can run in parallel threads
def run_drive_logged(k_start, k_stop, plant_params, model_params, drive, controller,
                     references, noise, x, workspace, control_state, memory, block, record,
                     estimator):
    """:func:`run_drive` over periods k_start .. k_stop - 1, logged into ``record``.

    The loop writes its log rows into ``block`` (shape (B, N_LOG), zeros at the start of
    the run), B rows at a time; after each B periods the rows are copied into
    ``record`` by quantity (:func:`copy_rows`), so that the log of a long run is written
    once, in the layout of the result, and read back from the cache instead of memory.
    Arguments as :func:`run_drive`; ``record`` has shape (N * N_LOG,) for a run of N
    periods (:func:`record_quantities`). Returns (status, index) as :func:`run_drive`;
    the record holds the periods before ``index``.
    """
    n = record.shape[0] // N_LOG
    rows = block.shape[0]
    for first in range(k_start, k_stop, rows):
        stop = min(first + rows, k_stop)
        status, index = run_drive(first, stop, plant_params, model_params, drive, controller,
                                  references, noise[first - k_start:stop - k_start], x,
                                  workspace, control_state, memory, block, estimator)
        copy_rows(block, first, stop if status == OK else index, record, n)
        if status != OK:
            return status, index
    return OK, -1


@njit(cache=True)
def copy_rows(block, first, stop, record, n):
    """Copy log rows of periods first .. stop - 1 (rows 0 .. of ``block``) into ``record``.

    ``record`` (shape (n * N_LOG,)) holds the quantities of :data:`LOG_COLUMNS` one after
    the other, each as an (n, width) array in C order.
    """
    for k in range(first, stop):
        row = block[k - first]
        offset = 0
        for j in range(len(LOG_COLUMNS)):
            slot, width = LOG_COLUMNS[j]
            base = offset + k * width
            for m in range(width):
                record[base + m] = row[slot + m]
            offset += n * width


def record_quantities(record: np.ndarray, rows: int) -> list[np.ndarray]:
    """The quantities of a record (:func:`run_drive_logged`) as C-contiguous views.

    Parameters
    ----------
    record : ndarray, shape (N * N_LOG,)
        Filled for periods 0 .. ``rows`` - 1.
    rows : int
        Valid periods (N, or fewer when the run stopped early).

    Returns
    -------
    list of ndarray
        In the order of :data:`LOG_COLUMNS`: (rows, width) arrays, or (rows,) for width 1.
    """
    n = record.shape[0] // N_LOG
    arrays = []
    offset = 0
    for _, width in LOG_COLUMNS:
        segment = record[offset:offset + rows * width]
        arrays.append(segment.reshape(rows, width) if width > 1 else segment)
        offset += n * width
    return arrays
