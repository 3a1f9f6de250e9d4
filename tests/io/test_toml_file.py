"""The one TOML value reader: kinds from dataclass annotations, typed values, files."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
from hypothesis import given
from hypothesis import strategies as st

from imekf.errors import InputDataError
from imekf.io.toml_file import (
    BOOLEAN,
    INTEGER,
    NUMBER,
    STRING,
    TABLE,
    kinds_of,
    numbers,
    read_toml,
    typed_value,
    typed_values,
)


@dataclass(frozen=True)
class Example:
    period: float
    bits: int | None
    on: bool
    name: str
    offset: tuple[float, float]
    limit: float | None = None
    other: dict | None = None


def test_kinds_follow_the_annotations():
    assert kinds_of(Example) == {"period": NUMBER, "bits": INTEGER, "on": BOOLEAN,
                                 "name": STRING, "offset": numbers(2), "limit": NUMBER}
    assert "period" not in kinds_of(Example, skip=("period",))


@pytest.mark.parametrize("value, kind, expected", [
    (1, NUMBER, 1.0), (2.5, NUMBER, 2.5), (3, INTEGER, 3), (True, BOOLEAN, True),
    ("x", STRING, "x"), ({"a": 1}, TABLE, {"a": 1}), ([1, 2.5], numbers(2), (1.0, 2.5)),
    ([], numbers(), ()),
])
def test_good_values(value, kind, expected):
    got = typed_value(value, kind, "f.toml [t]", "k")
    assert got == expected and type(got) is type(expected)


@pytest.mark.parametrize("value, kind, words", [
    (True, NUMBER, "got true (a boolean)"), (False, INTEGER, "got false (a boolean)"),
    ("1s", NUMBER, "got '1s' (a string)"), (1.5, INTEGER, "must be an integer"),
    (1, BOOLEAN, "must be true or false"), (0, STRING, "must be a string"),
    ("e", TABLE, "must be a table"), ([1, 2], numbers(3), "a list of 3 numbers"),
    ([1, True], numbers(2), "item 2 is true"), (float("nan"), NUMBER, "finite"),
    (10**30, NUMBER, "sensible size"), ([[1]], numbers(1), "item 1"),
])
def test_bad_values_name_the_file_table_and_key(value, kind, words):
    with pytest.raises(InputDataError) as info:
        typed_value(value, kind, "f.toml [t]", "k")
    assert str(info.value).startswith("f.toml [t]: key 'k' must be")
    assert words in str(info.value)


@given(st.booleans(), st.sampled_from([NUMBER, INTEGER, numbers(1)]))
def test_a_boolean_is_never_a_number(value, kind):
    with pytest.raises(InputDataError, match="boolean"):
        typed_value([value] if kind == numbers(1) else value, kind, "f", "k")


def test_typed_values_checks_unknown_missing_and_non_tables():
    kinds = {"a": NUMBER, "b": STRING}
    assert typed_values({"a": 1}, kinds, "w") == {"a": 1.0}
    with pytest.raises(InputDataError, match="w: unknown key 'c'"):
        typed_values({"c": 1}, kinds, "w")
    with pytest.raises(InputDataError, match="w: missing keys 'a', 'b'"):
        typed_values({}, kinds, "w", required=("a", "b"))
    with pytest.raises(InputDataError, match="w must be a table, got 'e' \\(a string\\)"):
        typed_values("e", kinds, "w")


def test_read_toml_accepts_a_byte_order_mark_and_names_bad_bytes(tmp_path):
    path = tmp_path / "f.toml"
    path.write_bytes(b"\xef\xbb\xbfa = 1\n")
    assert read_toml(path) == {"a": 1}
    path.write_bytes(b"a = 1\nb = '\xe9'\n")
    with pytest.raises(InputDataError, match=r"f.toml: not UTF-8 text \(byte 0xe9 on line 2\)"):
        read_toml(path)
    with pytest.raises(InputDataError, match="is a folder"):
        read_toml(tmp_path)
