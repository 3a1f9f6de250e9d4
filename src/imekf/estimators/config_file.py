"""Configuration files (TOML) for the estimator and the drive.

An EKF configuration file holds one ``[ekf]`` table whose keys are the fields
of :class:`imekf.estimators.ekf.EkfConfig` (SI units; Q as continuous-time spectral
densities, per second, Q_k = q_c T; R per sample)::

    [ekf]
    sample_period = 1e-4                   # s (leave out to take the drive's or log's)
    discretization = "zoh"                 # or "euler" (the paper's)
    process_noise_current_density = 4.0    # A^2/s         ((0.02 A)^2 per 100 us)
    process_noise_flux_density = 1e-4      # Wb^2/s        ((1e-4 Wb)^2 per 100 us)
    process_noise_speed_density = 2500.0   # (el. rad/s)^2/s ((0.5 rad/s)^2 per 100 us)
    measurement_noise = 2.5e-3             # A^2 per sample
    initial_covariance = [1, 1, 0.1, 0.1, 40000]
    initial_state = [0, 0, 0, 0, 0]  # A, A, Wb, Wb, electrical rad/s
    speed_noise_follows_acceleration = true  # q_w follows a drive's commanded acceleration
    ramp_lag_budget_rpm = 3.0              # rpm: the ramp lag it holds the estimate to
    ramp_flux_floor = 0.05                 # Wb: the flux it assumes at least
    zoh_reuse_tolerance = 0.0              # el. rad/s: 0 = exact ZOH step; 1.0 measured
                                           # (faster, an approximation: docs/performance.md)

Keys left out keep their defaults. An unknown key is an error that names it. Per-step
Q keys (``process_noise_current``, ``process_noise_flux``, ``process_noise_speed``) are
refused with the density key to use instead: a per-step value means a different filter
at each sample period.
"""

from __future__ import annotations

from pathlib import Path

from imekf.errors import InputDataError, ParameterError
from imekf.estimators.ekf import PER_STEP_KEYS, EkfConfig, per_step_message
from imekf.io.toml_file import check_keys, kinds_of, read_toml, typed_values


def ekf_config_from_mapping(table: dict, where: str = "[ekf]",
                            base: EkfConfig | None = None) -> EkfConfig:
    """An :class:`EkfConfig` from the keys of an ``[ekf]`` table over ``base``.

    Each key is read with the type of its field (a boolean is never a number).
    """
    base = EkfConfig() if base is None else base
    for key in table if isinstance(table, dict) else ():
        if key in PER_STEP_KEYS:
            raise InputDataError(f"{where}: {per_step_message(key, table[key])}")
    values = typed_values(table, kinds_of(EkfConfig), where)
    try:
        return base.with_changes(**values)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def read_ekf_config(path: str | Path, base: EkfConfig | None = None) -> EkfConfig:
    """Read an EKF configuration file (one ``[ekf]`` table)."""
    data = read_toml(path)
    check_keys(data, ["ekf"], str(path))
    if "ekf" not in data:
        raise InputDataError(f"{path}: no [ekf] table")
    return ekf_config_from_mapping(data["ekf"], f"{path} [ekf]", base)
