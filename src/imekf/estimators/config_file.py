"""Configuration files (TOML) for the estimator and the drive.

An EKF configuration file holds one ``[ekf]`` table whose keys are the fields
of :class:`imekf.estimators.ekf.EkfConfig` (SI units, variances per sample)::

    [ekf]
    sample_period = 1e-4             # s
    discretization = "zoh"           # or "euler" (the paper's)
    process_noise_current = 4e-4     # A^2
    process_noise_flux = 1e-8        # Wb^2
    process_noise_speed = 0.25       # (electrical rad/s)^2
    measurement_noise = 2.5e-3       # A^2
    initial_covariance = [1, 1, 0.1, 0.1, 40000]
    initial_state = [0, 0, 0, 0, 0]  # A, A, Wb, Wb, electrical rad/s

Keys left out keep their defaults. An unknown key is an error that names it.
"""

from __future__ import annotations

from pathlib import Path

from imekf.errors import InputDataError, ParameterError
from imekf.estimators.ekf import EkfConfig
from imekf.io.toml_file import check_keys, kinds_of, read_toml, typed_values


def ekf_config_from_mapping(table: dict, where: str = "[ekf]",
                            base: EkfConfig | None = None) -> EkfConfig:
    """An :class:`EkfConfig` from the keys of an ``[ekf]`` table over ``base``.

    Each key is read with the type of its field (a boolean is never a number).
    """
    base = EkfConfig() if base is None else base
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
