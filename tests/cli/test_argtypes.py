"""The option types: numbers in range pass, anything else is one named line."""

import argparse

import pytest

from imekf.cli.argtypes import int_in, open_fraction, positive_int, positive_seconds


def test_good_values_pass():
    assert positive_int("3") == 3 and int_in(1, 17)("17") == 17
    assert positive_seconds("2e-4") == 2e-4 and open_fraction("0.7") == 0.7


@pytest.mark.parametrize("kind, text", [
    (positive_int, "0"), (positive_int, "1.5"), (positive_int, "x"),
    (int_in(1, 17), "18"), (positive_seconds, "0"), (positive_seconds, "inf"),
    (positive_seconds, "1s"), (open_fraction, "1"), (open_fraction, "0"),
])
def test_bad_values_name_themselves(kind, text):
    with pytest.raises(argparse.ArgumentTypeError, match=repr(text).replace(".", r"\.")):
        kind(text)
