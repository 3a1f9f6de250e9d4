"""The generator: literals, folded values, determinism, bad input."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from imekf.errors import ParameterError
from imekf.estimators import ekf_kernel, filter_model
from imekf.estimators.ekf import EkfConfig
from imekf.export import c_code

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@given(finite)
def test_float64_literal_is_the_same_double(value):
    assert float(c_code.c_literal(value, "float64")) == value


@given(st.floats(allow_nan=False, allow_infinity=False, width=32))
def test_float32_literal_is_the_same_float(value):
    text = c_code.c_literal(value, "float32")
    assert np.float32(text) == np.float32(value)
    assert "e" in text or "." in text  # a floating literal, so the f suffix is valid C


def test_the_model_constants_are_folded_in(motulator):
    config = EkfConfig()
    source = c_code.generate_c(motulator, config, "float64")["imekf_ekf.c"]
    constants = filter_model.filter_constants(motulator.pack(), config.resolved_sample_period)
    for name, value in zip(("XI", "ETA", "B", "INV_TAU_R", "LM", "EXP_SIGMA", "EXPM1_SIGMA",
                            "INV_RHO"), constants, strict=True):
        line = next(x for x in source.splitlines() if x.startswith(f"#define {name} "))
        assert float(line.split("K(")[1].split(")")[0]) == value


def test_status_codes_are_the_kernels(motulator):
    header = c_code.generate_c(motulator, EkfConfig(), "float32")["imekf_ekf.h"]
    for name, code in (("OK", ekf_kernel.OK), ("NOT_FINITE", ekf_kernel.NOT_FINITE),
                       ("NOT_POSITIVE_DEFINITE", ekf_kernel.NOT_POSITIVE_DEFINITE),
                       ("INNOVATION_SINGULAR", ekf_kernel.INNOVATION_SINGULAR)):
        assert f"#define IMEKF_EKF_{name} {code}" in header


def test_same_inputs_same_bytes_and_the_header_names_them(motulator, paper_motor):
    config = EkfConfig(process_noise_speed_density=3000.0)
    counts = c_code.MeasuredCounts(flops="123", stack="456 bytes")
    first = c_code.generate_c(motulator, config, "float32", counts)
    assert first == c_code.generate_c(motulator, config, "float32", counts)
    assert first != c_code.generate_c(paper_motor, config, "float32", counts)
    header = first["imekf_ekf.h"]
    for text in ("motulator-2.2kw", "process_noise_speed_density = 3000", "imekf 0.1.0", "123",
                 "456 bytes", "88 bytes"):
        assert text in header
    assert all(text.startswith("/*\n * imekf") or text.startswith("# imekf")
               for text in first.values())


def test_no_dynamic_memory_no_globals_only_math_h(motulator):
    for precision in c_code.PRECISIONS:
        source = c_code.generate_c(motulator, EkfConfig(), precision)["imekf_ekf.c"]
        includes = [line for line in source.splitlines() if line.startswith("#include")]
        assert includes == ["#include <math.h>", '#include "imekf_ekf.h"']
        assert "malloc" not in source
        # file-scope variables: only const tables
        for line in source.splitlines():
            if line.startswith("static ") and "(" not in line:
                assert line.startswith("static const "), line


def test_unknown_precision_is_named(motulator):
    with pytest.raises(ParameterError, match="precision must be one of float32, float64"):
        c_code.generate_c(motulator, EkfConfig(), "float16")
