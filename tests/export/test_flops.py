"""Operations per step: the counting numbers, the Python kernel's count and the C's."""

import pytest
from c_helpers import require

from imekf.export import flops


def test_counting_numbers_count_a_complex_product():
    flops._COUNTS.clear()
    a = flops.CountedComplex(1.0, 2.0)
    b = flops.CountedComplex(3.0, -1.0)
    c = a * b
    assert (c.real.v, c.imag.v) == (5.0, 5.0)
    assert dict(flops._COUNTS) == {"mul": 4, "add": 2}
    flops._COUNTS.clear()
    d = 2.0 - flops.CountedReal(0.5) / 4.0 + flops.CountedReal(1.0) * 3.0
    assert d.v == 4.875
    assert dict(flops._COUNTS) == {"add": 2, "div": 1, "mul": 1}


@pytest.fixture(scope="module")
def python_zoh():
    return flops.count_python_step("zoh")


def test_python_kernel_count(python_zoh):
    # the ZOH step: model (complex arithmetic, the 4-term series), F P F^T + Q, the two
    # scalar Joseph updates, the checks; the count docs/export-c.md quotes: a change of the
    # kernel's arithmetic changes it (and the C's, test below), and the figure in the docs
    # must follow
    assert dict(python_zoh) == {"add": 464, "mul": 585, "div": 4, "sqrt": 0, "call": 0}
    assert flops.flops_of(python_zoh) == 1053
    # div: |m22|^2, 1 / s00 and s00 / det S of the two updates, det of the current block;
    # series path: no library call


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_c_count_is_the_kernels_less_what_was_folded(c_filters, python_zoh, precision):
    """The C does the kernel's arithmetic except what the generator folds: the zero
    entries of Q and R (10 sums with Q's off-diagonal, 1 with R's in S), 1 sum of the
    finiteness test (the C sums x and P in one) and the 15 products of constants (1
    sum, 14 products) that the kernel receives as numbers."""
    require("g++")
    counts = flops.count_c_step(c_filters[precision, "zoh"][0])
    c = counts["series"]
    assert c["div"] == python_zoh["div"]
    assert (python_zoh["add"] - c["add"], python_zoh["mul"] - c["mul"]) == (10 + 1 + 1 + 1, 14)
    closed = counts["closed_form"]
    assert closed["sqrt"] == 2 and closed["call"] == 5  # expm1, 2 sin, 2 cos


def test_the_stack_text_names_the_path_its_bytes_add_up_on():
    """The figure printed is the deepest call path's, its frames add up to it, and the
    sum of every function's frame is said apart, as what it is."""
    import re

    from imekf.export import toolchain

    frames = {"imekf_ekf_step": 336, "closed_form_functions": 96, "correct_into": 472,
              "series": 8, "deep_closed_form": 500}
    callees = {"imekf_ekf_step": {"closed_form_functions", "correct_into", "series"},
               "closed_form_functions": {"deep_closed_form", "expm1f"}}
    use = toolchain._stack("gcc", (frames | {"expm1f": None}, callees))
    assert (use.usual, use.usual_path) == (808, ("imekf_ekf_step", "correct_into"))
    assert (use.worst, use.worst_path) == (
        932, ("imekf_ekf_step", "closed_form_functions", "deep_closed_form"))
    assert use.all_frames == 1412
    text = use.text()
    paths = re.findall(r"(?:deepest call path|with the closed-form branch) (\d+) bytes "
                       r"\(([^)]*)\)", text)
    assert [int(total) for total, _ in paths] == [808, 932]
    for total, path in paths:
        assert int(total) == sum(int(n) for n in re.findall(r" (\d+)", " " + path))
    everything = re.search(r"frames of all 5 functions (\d+) bytes \(([^)]*)\)", text)
    assert int(everything.group(1)) == 1412 == sum(
        int(n) for n in re.findall(r" (\d+)", everything.group(2)))
    assert "expm1f" in text


def test_the_stack_text_has_no_sum_of_frames_when_one_path_holds_them_all():
    from imekf.export import toolchain

    use = toolchain._stack("gcc", ({"imekf_ekf_step": 200, "correct_into": 300},
                                   {"imekf_ekf_step": {"correct_into"}}))
    assert use.text() == ("deepest call path 500 bytes (imekf_ekf_step 200 + correct_into 300)"
                          " (gcc -O2)")
