"""Instructions counted on an emulated Cortex-M4 (unicorn): the counter on a hand-counted
function, the encoding classifier against the disassembler, the emulated step against the
host build, and the line export-c prints."""

import ctypes
import re
import struct
import subprocess

import numpy as np
import pytest
from c_helpers import require, require_module

from imekf.estimators.ekf import EkfConfig
from imekf.export import emulate, export, flops, toolchain

ARM_OBJDUMP = "arm-none-eabi-objdump"

HAND_COUNTED = """\
    .syntax unified
    .cpu cortex-m4
    .fpu fpv4-sp-d16
    .thumb
    .text
    .global hand_counted
    .type hand_counted, %function
    .thumb_func
hand_counted:                  @ r0 = n >= 1 loops; s0, s1 in
    push {r4, lr}
    mov.w r4, #0
1:  vadd.f32 s0, s0, s1        @ the loop: 5 instructions, 2 of them FP
    vmul.f32 s2, s0, s1
    adds r4, r4, #1
    subs r0, r0, #1
    bne 1b
    vdiv.f32 s3, s0, s1
    vsqrt.f32 s4, s1
    vmla.f32 s5, s0, s1
    vfma.f32 s6, s0, s1
    vneg.f32 s7, s0
    vcmp.f32 s0, s1
    vmrs APSR_nzcv, fpscr
    ite gt
    movgt r1, #1
    movle r1, #2               @ condition fails: issued as no operation, counted
    itt le                     @ both fail (s0 > s1)
    vmovle.f32 s16, s0
    addle.w r1, r1, #4
    vpush {s0, s1}
    vpop {s0, s1}
    vstr s2, [sp, #-8]
    vldr s8, [sp, #-8]
    vmov r2, s2
    vmov s9, r2
    vmov r2, r3, s2, s3
    vmov.f32 s10, s0
    vmov.f32 s11, #1.0
    vcvt.s32.f32 s12, s0
    vabs.f32 s13, s0
    vsub.f32 s14, s0, s1
    vnmul.f32 s15, s0, s1
    mov r0, r4
    pop {r4, pc}
"""


def hand_count(n):
    """The count of HAND_COUNTED by hand, by kind."""
    return {"add": n + 1, "mul": n + 1, "multiply_accumulate": 2, "div": 1, "sqrt": 1,
            "other_arithmetic": 7,  # vneg vcmp vmovle.f32 vmov.f32 x2 vcvt vabs
            "load_store": 4,        # vpush vpop vstr vldr
            "transfer": 4,          # vmrs, vmov x3
            "other": 9 + 3 * n}     # push mov.w ite movgt movle itt addle.w mov pop;
    #                                 adds subs bne


@pytest.fixture(scope="module")
def hand_image(tmp_path_factory):
    require(*emulate.TOOLS)
    require_module(emulate.UNICORN)
    source = tmp_path_factory.mktemp("hand") / "hand.s"
    source.write_text(HAND_COUNTED)
    return emulate.build_image([source], entry_points=("hand_counted",))


@pytest.mark.parametrize("n", [1, 3])
def test_the_counter_counts_a_hand_counted_function(hand_image, n):
    m4 = emulate.CortexM4(hand_image)
    returned, counts = m4.call("hand_counted", n, (1.0, 0.5))
    assert returned == n
    assert counts == hand_count(n)
    assert sum(counts.values()) == 30 + 5 * n
    # the FPU executed them: s0 = 1 + n 0.5, s4 = sqrt(0.5), s15 = -s0 s1
    s = [struct.unpack("<f", struct.pack("<I", m4.uc.reg_read(
        m4._arm.UC_ARM_REG_S0 + k)))[0] for k in range(17)]
    assert s[0] == 1.0 + 0.5 * n and s[1] == 0.5
    assert s[4] == np.float32(np.sqrt(np.float32(0.5)))
    assert s[15] == -(s[0] * 0.5)
    assert m4.uc.reg_read(m4._arm.UC_ARM_REG_R1) == 1  # movle, addle.w not executed
    assert s[16] == 0.0  # vmovle not executed


def test_a_faulting_call_is_an_emulation_error(hand_image, monkeypatch):
    m4 = emulate.CortexM4(hand_image)
    m4.uc.mem_write(hand_image.symbols["hand_counted"], b"\x00\xde")  # udf #0
    with pytest.raises(emulate.EmulationError, match="hand_counted: the emulated call"):
        m4.call("hand_counted", 1)
    with pytest.raises(emulate.EmulationError, match="no such function"):
        m4.call("no_such_function")
    m4 = emulate.CortexM4(hand_image)
    m4.uc.mem_write(hand_image.symbols["hand_counted"], b"\xfe\xe7")  # b . (for ever)
    monkeypatch.setattr(emulate, "MAX_INSTRUCTIONS", 50)
    with pytest.raises(emulate.EmulationError, match="did not return within 50 "):
        m4.call("hand_counted", 1)


_CORE_REGISTER = re.compile(r"\b(r\d+|sp|lr|ip|fp|sl|pc|apsr_nzcv)\b", re.IGNORECASE)
_CONDITIONS = ("eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge",
               "lt", "gt", "le", "al")
_KIND_OF = {
    **dict.fromkeys(("vadd", "vsub"), "add"), **dict.fromkeys(("vmul", "vnmul"), "mul"),
    **dict.fromkeys(("vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"),
                    "multiply_accumulate"),
    "vdiv": "div", "vsqrt": "sqrt",
    **dict.fromkeys(("vabs", "vneg", "vcmp", "vcmpe", "vcvt", "vcvtr", "vcvtb", "vcvtt"),
                    "other_arithmetic"),
    **dict.fromkeys(("vldr", "vstr", "vpush", "vpop", "vldmia", "vldmdb", "vstmia", "vstmdb",
                     "vldm", "vstm"), "load_store"),
    **dict.fromkeys(("vmrs", "vmsr"), "transfer"),
}


def _disassembler_kind(mnemonic, operands):
    """The kind from objdump's mnemonic (independent of the encoding classifier)."""
    base = mnemonic.split(".")[0].lower()
    if not base.startswith("v"):
        return "other"
    if base not in _KIND_OF and base != "vmov" and base[-2:] in _CONDITIONS:
        base = base[:-2]
    if base == "vmov":
        return "transfer" if _CORE_REGISTER.search(operands) else "other_arithmetic"
    return _KIND_OF[base]


@pytest.fixture(scope="module")
def step_images(c_filters, tmp_path_factory):
    """discretization -> (Image, ELF path) of the float32 filter."""
    require(*emulate.TOOLS)
    require_module(emulate.UNICORN)
    built = {}
    for discretization in ("zoh", "euler"):
        folder, _ = c_filters["float32", discretization]
        elf = tmp_path_factory.mktemp("m4") / "image.elf"
        built[discretization] = (emulate.build_image([folder / "imekf_ekf.c"], elf=elf), elf)
    return built


def test_the_classifier_agrees_with_the_disassembler(step_images):
    """Every instruction of the linked image (the filter and newlib's libm), its kind
    from its encoding and from objdump's mnemonic."""
    require(ARM_OBJDUMP)
    image, elf = step_images["zoh"]
    listing = subprocess.run([ARM_OBJDUMP, "-d", str(elf)], capture_output=True, text=True,
                             check=True).stdout
    seen = dict.fromkeys(emulate.KINDS, 0)
    for match in re.finditer(r"^\s*([0-9a-f]+):\s+((?:[0-9a-f]{4} ?){1,2})\s+(\S+)\s*([^\n;@]*)",
                             listing, re.MULTILINE):
        address, raw, mnemonic, operands = match.groups()
        if mnemonic.startswith("."):  # data (.word, .short)
            continue
        size = 2 * len(raw.split())
        start = int(address, 16) - emulate.BASE
        kind = emulate.instruction_kind(image.code[start:start + size])
        assert kind == _disassembler_kind(mnemonic, operands), (address, mnemonic, operands)
        seen[kind] += 1
    assert all(seen.values()), seen  # every kind occurs (libm has fused and scalar forms)
    assert sum(seen.values()) > 3000


@pytest.mark.parametrize("discretization", ["zoh", "euler"])
def test_the_emulated_step_gives_the_host_builds_numbers(c_filters, step_images, motulator,
                                                          discretization):
    """The float32 state after each step, emulated Cortex-M4 against the host build
    (gcc -std=c99, no contraction on either): bit for bit, on steady-state samples with
    a current noise, from the configuration's x0 and wide P0."""
    _, host = c_filters["float32", discretization]
    voltage, current = emulate.steady_state_samples(
        motulator, EkfConfig().resolved_sample_period, 41)
    current = current + np.random.default_rng(1).normal(0.0, 0.02, current.shape)
    steps = emulate.emulate_steps(None, voltage, current, image=step_images[discretization][0])
    states, statuses, _, _ = host.run(voltage, current)
    assert steps.statuses == tuple(statuses) == (0,) * 41
    assert steps.states.dtype == np.float32
    np.testing.assert_array_equal(steps.states, states.astype(np.float32))
    assert steps.states[-1, 4] > 1.0  # the speed estimate moved off zero


def test_the_closed_form_branch_runs_newlibs_functions(c_filters, step_images, motulator):
    """Above the series bound (|omega_r T / 2|^2 > 1/16: 6000 electrical rad/s at 10 kHz)
    the ZOH step takes the closed forms, calling newlib's expm1f, sinf and cosf: more
    instructions, and the host's state (glibc's functions) to float32 rounding."""
    _, host = c_filters["float32", "zoh"]
    voltage, current = emulate.steady_state_samples(
        motulator, EkfConfig().resolved_sample_period, 2)
    m4 = emulate.CortexM4(step_images["zoh"][0])
    state = host.State()
    ref = ctypes.byref(state)
    host.lib.imekf_ekf_init(ref)
    m4.call("imekf_ekf_init", emulate.STATE)
    state.x[4] = 6000.0
    m4.uc.mem_write(emulate.STATE + 16, struct.pack("<f", 6000.0))
    assert host.lib.imekf_ekf_correct(ref, *current[0]) == 0
    assert m4.call("imekf_ekf_correct", emulate.STATE, current[0])[0] == 0
    _, closed = m4.call("imekf_ekf_step", emulate.STATE, (*voltage[0], *current[1]))
    assert host.lib.imekf_ekf_step(ref, *voltage[0], *current[1]) == 0
    np.testing.assert_allclose(m4.read_reals(emulate.STATE, 20),
                               np.array(state.x[:] + state.p[:], dtype=np.float32),
                               rtol=1e-5, atol=1e-7)
    m4.call("imekf_ekf_init", emulate.STATE)
    m4.call("imekf_ekf_correct", emulate.STATE, current[0])
    _, usual = m4.call("imekf_ekf_step", emulate.STATE, (*voltage[0], *current[1]))
    assert sum(closed.values()) > sum(usual.values()) + 100


@pytest.mark.parametrize("discretization", ["zoh", "euler"])
def test_the_counts_agree_with_the_operation_count(c_filters, step_images, motulator,
                                                    discretization):
    """The emulated step runs the counted operations: as many divisions, no more
    additions or multiplications than counted (the compiler may share subexpressions),
    no contraction into multiply-accumulate (ISO C mode), no square root on the series
    path; and the same instructions every step."""
    require("g++")
    folder, _ = c_filters["float32", discretization]
    counted = flops.count_c_step(folder, "g++")["series"]
    voltage, current = emulate.steady_state_samples(
        motulator, EkfConfig().resolved_sample_period, 11)
    steps = emulate.emulate_steps(None, voltage, current, image=step_images[discretization][0])
    assert len(set(steps.totals)) == 1
    kinds = steps.per_step[-1]
    assert kinds["div"] == counted["div"]
    assert kinds["sqrt"] == counted["sqrt"] == 0
    assert kinds["multiply_accumulate"] == 0
    assert 0.85 * counted["add"] <= kinds["add"] <= counted["add"]
    assert 0.85 * counted["mul"] <= kinds["mul"] <= counted["mul"]
    assert steps.text().startswith(f"{steps.totals[0]} per step (min / median / max ")


def test_export_prints_the_count_beside_the_cycle_estimate(tmp_path, motulator):
    require(*emulate.TOOLS, "g++")
    require_module(emulate.UNICORN)
    report = export.export_c(motulator, EkfConfig(discretization="euler"), "float32",
                             tmp_path / "c")
    lines = report.summary_lines()
    cycles = next(line for line in lines if line.startswith("cycles per step, Cortex-M4F: "))
    assert "an estimate" in cycles and "not a measurement" in cycles
    version = emulate.unicorn_version()
    counted = lines[lines.index(cycles) + 1]
    assert counted.startswith(f"instructions on an emulated Cortex-M4 (unicorn {version}): ")
    assert report.emulated is not None and len(report.emulated.per_step) == export.EMULATED_STEPS
    assert f"{report.emulated.totals[0]} per step" in counted
    assert counted in (tmp_path / "c" / "imekf_ekf.h").read_text().replace("\n *       ", " ")


def test_without_unicorn_the_count_is_said_not_measured(tmp_path, monkeypatch):
    monkeypatch.setattr(emulate, "unicorn_version", lambda: None)
    monkeypatch.setattr(export.flops, "count_c_step", lambda folder, cxx: None)
    monkeypatch.setattr(toolchain, "host_stack", lambda folder: None)
    monkeypatch.setattr(toolchain, "cortex_m4f_build", lambda folder: None)
    *_, text, emulated = export.measure(tmp_path, "zoh", "float32", samples=((), ()))
    assert emulated is None
    assert text.instructions == ("instructions on an emulated Cortex-M4: not measured "
                                 "(unicorn not found)")
    *_, text, _ = export.measure(tmp_path, "zoh", "float64", samples=((), ()))
    assert text.instructions.startswith("instructions on an emulated Cortex-M4: not measured "
                                        "(float64")
