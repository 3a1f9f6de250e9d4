"""TOML plumbing: reading a file, a shipped file or a user's file by name, typed values.

For the loaders beside what they load (motor, estimator, scenario files). Every key is
read with its expected kind (:func:`typed_values`), from the annotation of the dataclass
field it fills (:func:`kinds_of`): a boolean is never a number, a string never a table,
an integer takes no fraction. Files may start with a UTF-8 byte-order mark.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from imekf.errors import InputDataError

MAX_TOML_BYTES = 1 << 20
"""Largest TOML file read, bytes: settings files are a few hundred bytes."""


def _decode(data: bytes, where: str) -> str:
    """UTF-8 text of a TOML file; a leading byte-order mark is dropped."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputDataError(
            f"{where}: not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line}); "
            "save the file as UTF-8"
        ) from None


def _parse(text: str, where: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputDataError(f"{where}: not valid TOML ({exc})") from None


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file (UTF-8, optionally with a byte-order mark); errors name the file."""
    path = Path(path)
    try:
        if path.is_dir():
            raise InputDataError(f"{path}: is a folder, expected a .toml file")
        size = path.stat().st_size
        if size > MAX_TOML_BYTES:
            raise InputDataError(
                f"{path}: {size} bytes, larger than any settings file "
                f"(limit {MAX_TOML_BYTES} bytes, imekf.io.toml_file.MAX_TOML_BYTES)"
            )
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputDataError(f"{path}: file not found") from None
    except OSError as exc:
        raise InputDataError(f"{path}: cannot read ({exc.strerror or exc})") from None
    return _parse(_decode(data, str(path)), str(path))


# --------------------------------------------------------------------------- typed values

NUMBER = "number"
INTEGER = "integer"
BOOLEAN = "boolean"
STRING = "string"
TABLE = "table"


def numbers(count: int | None = None) -> str:
    """The kind "a list of ``count`` numbers" (any length if None)."""
    return "numbers" if count is None else f"numbers[{count}]"


_ANNOTATION_KINDS = {
    "float": NUMBER,
    "int": INTEGER,
    "bool": BOOLEAN,
    "str": STRING,
}


def kinds_of(cls: type, skip: tuple[str, ...] = ()) -> dict[str, str]:
    """Expected TOML kind of each field of a dataclass, from its type annotation.

    ``float``: number, ``int``: integer, ``bool``: boolean, ``str``: string,
    ``tuple[float, ...]`` of n items: n numbers; ``X | None`` is X. Fields of other
    types and those in ``skip`` are left out (their keys are then unknown).
    """
    kinds = {}
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        text = str(f.type).replace(" ", "")
        if text.endswith("|None"):
            text = text[: -len("|None")]
        if text in _ANNOTATION_KINDS:
            kinds[f.name] = _ANNOTATION_KINDS[text]
        elif text.startswith("tuple[float") and text.endswith("]"):
            kinds[f.name] = numbers(text.count("float"))
    return kinds


_TYPE_NAMES = ((bool, "a boolean"), (int, "an integer"), (float, "a number"),
               (str, "a string"), (list, "a list"), (dict, "a table"))


def type_name(value: Any) -> str:
    """What a TOML value is, for messages ("a boolean", "an integer", "a table", ...)."""
    for kind, name in _TYPE_NAMES:  # bool before int: True is an int too
        if isinstance(value, kind):
            return name
    return f"a {type(value).__name__}"  # dates and times


def shown(value: Any) -> str:
    """A TOML value as a message shows it (TOML's true/false, at most 40 characters)."""
    text = repr(value) if isinstance(value, str) else str(value)
    if isinstance(value, bool):
        text = "true" if value else "false"
    return text if len(text) <= 40 else text[:37] + "..."


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


_ACCEPTS = {
    INTEGER: lambda value: isinstance(value, int) and not isinstance(value, bool),
    BOOLEAN: lambda value: isinstance(value, bool),
    STRING: lambda value: isinstance(value, str),
    TABLE: lambda value: isinstance(value, dict),
}
_EXPECTED = {
    NUMBER: "a number",
    INTEGER: "an integer",
    BOOLEAN: "true or false",
    STRING: "a string (in quotes)",
    TABLE: "a table",
}


def typed_value(value: Any, kind: str, where: str, key: str) -> Any:
    """One TOML value checked against its kind: numbers as float, lists of numbers as
    tuples of float; an error names ``where`` (file and table) and the key."""
    def fail(expected: str) -> InputDataError:
        return InputDataError(
            f"{where}: key '{key}' must be {expected}, got {shown(value)} ({type_name(value)})"
        )

    if kind == NUMBER:
        if not _is_number(value):
            raise fail(_EXPECTED[NUMBER])
        if isinstance(value, int) and abs(value) > 2**63:
            raise fail("a number of a sensible size")
        number = float(value)
        if not math.isfinite(number):
            raise fail("a finite number")
        return number
    if kind in _ACCEPTS:
        if not _ACCEPTS[kind](value):
            hint = f" ([{key}] or {key} = {{...}})" if kind == TABLE else ""
            raise fail(_EXPECTED[kind] + hint)
        return value
    if kind.startswith("numbers"):
        count = int(kind[8:-1]) if kind != "numbers" else None
        size = f"{count} " if count is not None else ""
        expected = f"a list of {size}numbers"
        if not isinstance(value, list) or (count is not None and len(value) != count):
            raise fail(expected)
        items = []
        for i, item in enumerate(value):
            if not _is_number(item) or not math.isfinite(float(item)):
                raise InputDataError(
                    f"{where}: key '{key}' must be {expected}; item {i + 1} is "
                    f"{shown(item)} ({type_name(item)})"
                )
            items.append(float(item))
        return tuple(items)
    raise ValueError(f"unknown kind {kind!r}")  # a programming error, not a user's


def typed_values(table: Any, kinds: Mapping[str, str], where: str,
                 required: tuple[str, ...] | list[str] = ()) -> dict[str, Any]:
    """Read a TOML table whose keys have known kinds.

    Parameters
    ----------
    table : Any
        The parsed table (anything else is an error naming ``where``).
    kinds : mapping of str to str
        Expected kind of each allowed key (:data:`NUMBER`, :data:`INTEGER`,
        :data:`BOOLEAN`, :data:`STRING`, :data:`TABLE`, :func:`numbers`).
    where : str
        File and table for messages, e.g. ``"motor.toml [motor]"``.
    required : sequence of str
        Keys that must be present.

    Returns
    -------
    dict
        The checked values, converted (see :func:`typed_value`).

    Raises
    ------
    InputDataError
        An unknown key (with a close match), a missing required key, or a value of the
        wrong type, naming the file, the table and the key.
    """
    check_keys(table, list(kinds), where)  # a table, of known keys
    missing = [k for k in required if k not in table]
    if missing:
        plural = "s" if len(missing) > 1 else ""
        raise InputDataError(
            f"{where}: missing key{plural} {', '.join(repr(k) for k in missing)}"
        )
    return {key: typed_value(value, kinds[key], where, key) for key, value in table.items()}


def shipped_names(package: str, folder: str) -> list[str]:
    """Stems of the TOML files shipped in ``package``/``folder``."""
    directory = resources.files(package) / folder
    return sorted(p.name[:-5] for p in directory.iterdir() if p.name.endswith(".toml"))


def read_named_toml(name_or_path: str | Path, package: str, folder: str,
                    kind: str) -> tuple[dict[str, Any], str, Path | None]:
    """(document, name or path for messages, folder of a user's file or None) of a shipped
    TOML file by name or a user's by path; an unknown name's error lists the shipped."""
    text = str(name_or_path)
    names = shipped_names(package, folder)
    if not text.strip():
        raise InputDataError(f"empty {kind} name: give a shipped {kind} "
                             f"({', '.join(names)}) or a .toml file")
    if text in names:
        resource = resources.files(package) / folder / f"{text}.toml"
        return _parse(_decode(resource.read_bytes(), text), text), text, None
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
    if not isinstance(table, dict):
        raise InputDataError(
            f"{where} must be a table, got {shown(table)} ({type_name(table)})"
        )
    for key in table:
        if key not in allowed:
            message = f"{where}: unknown key '{key}'"
            close = difflib.get_close_matches(key, list(allowed), n=1)
            if close:
                message += f" (did you mean '{close[0]}'?)"
            else:
                message += f" (known keys: {', '.join(allowed)})"
            raise InputDataError(message)
