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

import difflib
import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Any

from imekf.errors import InputDataError, ParameterError
from imekf.estimators.ekf import EkfConfig


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; errors name the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputDataError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputDataError(f"{path}: cannot read ({exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputDataError(f"{path}: not valid TOML ({exc})") from None


def shipped_names(package: str, folder: str) -> list[str]:
    """Stems of the TOML files shipped in ``package``/``folder``."""
    directory = resources.files(package) / folder
    return sorted(p.name[:-5] for p in directory.iterdir() if p.name.endswith(".toml"))


def read_named_toml(name_or_path: str | Path, package: str, folder: str,
                    kind: str) -> tuple[dict[str, Any], str, Path | None]:
    """Parse a shipped TOML file by name, or a user's TOML file by path.

    Returns
    -------
    (document, where, folder)
        The parsed document, the name or path for messages, and the folder of
        a user's file (None for a shipped one), to resolve relative paths in it.

    Raises
    ------
    InputDataError
        Naming the shipped choices (and the closest one) for an unknown name.
    """
    text = str(name_or_path)
    names = shipped_names(package, folder)
    if text in names:
        resource = resources.files(package) / folder / f"{text}.toml"
        return tomllib.loads(resource.read_text(encoding="utf-8")), text, None
    path = Path(text)
    if path.suffix.lower() == ".toml" or path.exists():
        return read_toml(path), str(path), path.parent
    message = f"unknown {kind} '{text}': not a shipped one ({', '.join(names)}) nor a .toml file"
    close = difflib.get_close_matches(text, names, n=1)
    if close:
        message += f"; did you mean '{close[0]}'?"
    raise InputDataError(message)


def check_keys(table: dict, allowed: list[str] | tuple[str, ...], where: str) -> None:
    """Raise InputDataError naming the first key of ``table`` not in ``allowed``."""
    for key in table:
        if key not in allowed:
            message = f"{where}: unknown key '{key}'"
            close = difflib.get_close_matches(key, list(allowed), n=1)
            if close:
                message += f" (did you mean '{close[0]}'?)"
            else:
                message += f" (known keys: {', '.join(allowed)})"
            raise InputDataError(message)


def ekf_config_from_mapping(table: dict, where: str = "[ekf]",
                            base: EkfConfig | None = None) -> EkfConfig:
    """An :class:`EkfConfig` from the keys of an ``[ekf]`` table over ``base``."""
    base = EkfConfig() if base is None else base
    names = [f.name for f in fields(EkfConfig)]
    check_keys(table, names, where)
    values = dict(table)
    for key in ("initial_covariance", "initial_state"):
        if key in values:
            if not isinstance(values[key], list):
                raise InputDataError(f"{where}: {key} must be a list of 5 numbers")
            values[key] = tuple(values[key])
    try:
        return base.with_changes(**values)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def read_ekf_config(path: str | Path, base: EkfConfig | None = None) -> EkfConfig:
    """Read an EKF configuration file (one ``[ekf]`` table)."""
    data = read_toml(path)
    check_keys(data, ["ekf"], str(path))
    if "ekf" not in data or not isinstance(data["ekf"], dict):
        raise InputDataError(f"{path}: no [ekf] table")
    return ekf_config_from_mapping(data["ekf"], f"{path} [ekf]", base)
