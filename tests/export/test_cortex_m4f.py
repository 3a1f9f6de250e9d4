"""Cross build for a Cortex-M4F (Debian gcc-arm-none-eabi): single precision only."""

import pytest
from c_helpers import require

from imekf.export import toolchain

ARM_TOOLS = (toolchain.ARM_CC, toolchain.ARM_SIZE, toolchain.ARM_NM)


@pytest.mark.parametrize("discretization", ["zoh", "euler"])
def test_float32_builds_with_no_double_precision_operation(c_filters, discretization):
    require(*ARM_TOOLS)
    folder, _ = c_filters["float32", discretization]
    build = toolchain.cortex_m4f_build(folder)  # -Wdouble-promotion -Werror
    assert build.soft_double_calls == ()
    # nothing from elsewhere but math.h (no libc, no run-time helpers)
    assert set(build.undefined) <= {"sqrtf", "expm1f", "sinf", "cosf", "hypotf", "atan2f"}, \
        build.undefined
    assert 1000 < build.text < 20000
    assert build.data == build.bss == 0  # no globals
    assert 0 < build.stack.usual <= build.stack.worst < 2048
    assert "imekf_ekf_step" in build.stack.frames


def test_the_double_check_is_live(c_filters):
    """The same check finds the software-double helpers of a float64 build."""
    require(*ARM_TOOLS)
    folder, _ = c_filters["float64", "zoh"]
    build = toolchain.cortex_m4f_build(folder)
    assert "__aeabi_dmul" in build.soft_double_calls
    assert "__aeabi_dadd" in build.soft_double_calls
