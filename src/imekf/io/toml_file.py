"""TOML plumbing: reading a file, a shipped file or a user's file by name, key checks.

Used by the loaders that live beside what they load: :mod:`imekf.motor.motor_file`,
:mod:`imekf.estimators.config_file`, :mod:`imekf.scenarios.scenario_file`.
"""

from __future__ import annotations

import difflib
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from imekf.errors import InputDataError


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
