"""Instructions of a step counted on an emulated Cortex-M4.

The generated ``imekf_ekf.c`` is cross-compiled with the flags of
:func:`~.toolchain.cortex_m4f_build` (:data:`~.toolchain.CORTEX_M4F_FLAGS`),
linked into a bare-metal image (no start-up code, no operating system; the
toolchain's newlib ``libm`` for the math.h functions the file names) laid out
flat in RAM by :data:`LINKER_SCRIPT`, and run in the ``unicorn`` emulator
(Python package) as a Cortex-M4 (Thumb, M-profile, the ``UC_CPU_ARM_CORTEX_M4``
model): each function is called the way the AAPCS hard-float convention calls
it (pointer in r0, reals in s0-s3 or d0-d3) and returns to a sentinel address.
A ``UC_HOOK_CODE`` hook counts every instruction the emulator executes, sorted
by its encoding (:func:`instruction_kind`) into the FPv4-SP instructions
(coprocessors 10 and 11) of each kind and the rest. An instruction of an IT
block whose condition fails is counted too (the processor issues it as a no
operation); unicorn does not call the hook for it, so the hook counts an IT
block's instructions at its IT instruction.

An instruction count is not a cycle count: the emulator has no pipeline, no
wait states of the flash, no bus or memory latency, and gives every
instruction the same weight (a division or a load the same as an addition).

The FPU: unicorn maps no System Control Space (a read of CPACR at 0xE000ED88
is an unmapped access) and has no CPACR register for the M profile; its reset
of an M-profile CPU grants CP10 and CP11 full access, as an image's start-up
code would. That the floating-point instructions execute (rather than fault)
is checked by the tests on a hand-written function and by the emulated step
giving the host build's numbers.
"""

from __future__ import annotations

import re
import struct
import tempfile
from dataclasses import dataclass
from pathlib import Path
from statistics import median

import numpy as np

from imekf.errors import ImekfError
from imekf.export import toolchain

ARM_OBJCOPY = "arm-none-eabi-objcopy"
UNICORN = "unicorn"
"""The emulator: the Python package of that name."""

TOOLS = (toolchain.ARM_CC, toolchain.ARM_NM, ARM_OBJCOPY)
"""External programs the image is built with."""

BASE = 0x2000_0000
"""Address of the image (the Cortex-M SRAM region): code, constants and data."""
MEMORY = 0x4_0000
"""Bytes mapped at :data:`BASE`: the image, the filter's state, the stack."""
STATE = BASE + 0x3_0000
"""Address of the caller's ``imekf_ekf_state``."""
STACK_TOP = BASE + MEMORY - 0x100
"""Initial stack pointer (the stack grows down towards :data:`STATE`)."""
SENTINEL = BASE + MEMORY - 0x10
"""Return address of every call (a branch to itself is stored there, never run)."""
MAX_INSTRUCTIONS = 10_000_000
"""Instructions one call may execute before it is stopped as not returning."""

LINKER_SCRIPT = f"""\
MEMORY {{ RAM (rwx) : ORIGIN = {BASE:#x}, LENGTH = {STATE - BASE:#x} }}
SECTIONS {{
  .text : {{ *(.text*) *(.rodata*) }} > RAM
  .ARM.exidx : {{ *(.ARM.exidx*) }} > RAM
  .data : {{ *(.data*) }} > RAM
  .bss : {{ *(.bss*) *(COMMON) }} > RAM
  end = .;
}}
"""
"""One region, loaded as linked (so .data needs no copying; .bss is the emulator's
zeroed memory)."""

LINK_FLAGS = (*toolchain.CORTEX_M4F_MACHINE,
              "-nostartfiles", "--specs=nano.specs", "--specs=nosys.specs",
              "-Wl,--gc-sections")
"""Link of the bare-metal image: newlib-nano's libm and libgcc, no start files."""

ENTRY_POINTS = ("imekf_ekf_init", "imekf_ekf_correct", "imekf_ekf_step")
"""The functions of the filter the image keeps and the emulator calls."""

FP_KINDS = ("add", "mul", "multiply_accumulate", "div", "sqrt", "other_arithmetic",
            "load_store", "transfer")
"""Kinds of floating-point (VFP) instruction :func:`instruction_kind` tells apart:
vadd/vsub; vmul/vnmul; vmla/vmls/vnmla/vnmls and the fused vfma/vfms/vfnma/vfnms;
vdiv; vsqrt; vabs, vneg, vcmp, vcvt and vmov between FP registers or of an
immediate; vldr, vstr, vldm, vstm, vpush, vpop; vmov between core and FP registers,
vmrs, vmsr."""
KINDS = (*FP_KINDS, "other")
"""Every kind; ``other`` is every instruction outside the coprocessor 10/11 space."""


class EmulationError(ImekfError):
    """The emulated call faulted, or the image could not be made."""


def unicorn_version() -> str | None:
    """Version of the installed ``unicorn`` package, or None if it is not installed."""
    try:
        import unicorn
    except ImportError:
        return None
    return str(unicorn.__version__)


def missing_tool() -> str | None:
    """The first tool the emulated count needs that is not installed, or None."""
    for tool in TOOLS:
        if not toolchain.have(tool):
            return tool
    return None if unicorn_version() is not None else UNICORN


def instruction_kind(code: bytes) -> str:
    """Kind of one Thumb instruction (:data:`KINDS`) from its 2 or 4 bytes.

    The floating-point instructions of the FPv4-SP are the 32-bit coprocessor
    instructions ``1110 110x`` and ``1110 1110`` (the high byte of the first
    halfword) on coprocessor 10 or 11
    (bits 11-8 of the second halfword ``101x``); the kinds follow the opcode
    fields of the ARMv7-M encoding (ARM DDI 0403, A6.4 and A7.9).

    Parameters
    ----------
    code : bytes
        The instruction as stored (little-endian halfwords).

    Returns
    -------
    str
        One of :data:`KINDS`.
    """
    if len(code) != 4:
        return "other"
    hw1, hw2 = struct.unpack("<2H", code)
    if hw1 >> 8 not in (0xEC, 0xED, 0xEE) or (hw2 >> 8) & 0xE != 0xA:
        return "other"
    if hw1 & 0x0200 == 0:  # 1110 110x: loads, stores, two-register transfers
        return "transfer" if hw1 & 0xFFE0 == 0xEC40 else "load_store"
    if hw2 & 0x0010:  # 1110 1110 with bit 4 set: vmov core <-> FP, vmrs, vmsr
        return "transfer"
    opc1 = ((hw1 >> 5) & 0x4) | ((hw1 >> 4) & 0x3)  # bits 23, 21, 20 of the A32 view
    if opc1 != 0b111:
        return ("multiply_accumulate", "multiply_accumulate", "mul", "add", "div",
                "multiply_accumulate", "multiply_accumulate")[opc1]
    opc2, opc3 = hw1 & 0xF, (hw2 >> 6) & 0x3
    return "sqrt" if opc2 == 0b0001 and opc3 == 0b11 else "other_arithmetic"


@dataclass(frozen=True)
class Image:
    """A linked bare-metal image.

    Attributes
    ----------
    code : bytes
        The image from :data:`BASE` (``objcopy -O binary``).
    symbols : dict
        Address of each global function and object, by name.
    compiler : str
        The compiler's name and version.
    """

    code: bytes
    symbols: dict
    compiler: str


def build_image(sources, entry_points=ENTRY_POINTS,
                flags: tuple[str, ...] = toolchain.CORTEX_M4F_FLAGS,
                elf: str | Path | None = None) -> Image:
    """Compile (or assemble) ``sources`` and link them into an :class:`Image`.

    Parameters
    ----------
    sources : iterable of path
        C files, compiled with ``flags``, or assembly files (``.s``).
    entry_points : iterable of str
        Functions kept by the linker (nothing calls them from inside the image).
    flags : tuple of str
        Compiler flags of the C files.
    elf : path, optional
        Where to keep a copy of the linked ELF file (for a disassembler).

    Returns
    -------
    Image
    """
    cc = toolchain.need(toolchain.ARM_CC)
    with tempfile.TemporaryDirectory(prefix="imekf-m4-") as tmp:
        tmp_path = Path(tmp)
        objects = []
        for k, source in enumerate(sources):
            obj = tmp_path / f"{k}.o"
            source_flags = (flags if str(source).endswith(".c")
                            else toolchain.CORTEX_M4F_MACHINE)
            toolchain.run_tool([cc, *source_flags, "-c", str(source), "-o", str(obj)],
                               f"{toolchain.ARM_CC} build")
            objects.append(str(obj))
        script = tmp_path / "image.ld"
        script.write_text(LINKER_SCRIPT)
        elf_path = tmp_path / "image.elf"
        keep = [f"-Wl,--undefined={name}" for name in entry_points]
        toolchain.run_tool([cc, *LINK_FLAGS, "-T", str(script), *keep, *objects, "-lm",
                            "-o", str(elf_path)], f"{toolchain.ARM_CC} link")
        binary = tmp_path / "image.bin"
        toolchain.run_tool([toolchain.need(ARM_OBJCOPY), "-O", "binary", str(elf_path),
                            str(binary)], ARM_OBJCOPY)
        symbols = {}
        for line in toolchain.run_tool([toolchain.need(toolchain.ARM_NM), str(elf_path)],
                                       toolchain.ARM_NM).splitlines():
            match = re.match(r"([0-9a-f]+) [TtDdBbRr] (\S+)$", line)
            if match:
                symbols[match.group(2)] = int(match.group(1), 16)
        code = binary.read_bytes()
        if elf is not None:
            Path(elf).write_bytes(elf_path.read_bytes())
    if len(code) > STATE - BASE:
        raise EmulationError(f"image of {len(code)} bytes does not fit below the state")
    return Image(code, symbols, toolchain.compiler_version(toolchain.ARM_CC))


class CortexM4:
    """A Cortex-M4 in unicorn with an :class:`Image` loaded, counting instructions.

    Parameters
    ----------
    image : Image
        Loaded at :data:`BASE`.
    """

    def __init__(self, image: Image):
        try:
            import unicorn
            from unicorn import arm_const
        except ImportError:
            raise toolchain.ToolMissing(f"{UNICORN} not found (pip install unicorn)") from None
        self._unicorn = unicorn
        self._arm = arm_const
        self.image = image
        self.version = str(unicorn.__version__)
        uc = unicorn.Uc(unicorn.UC_ARCH_ARM, unicorn.UC_MODE_THUMB | unicorn.UC_MODE_MCLASS)
        uc.ctl_set_cpu_model(arm_const.UC_CPU_ARM_CORTEX_M4)
        uc.mem_map(BASE, MEMORY)
        uc.mem_write(BASE, image.code)
        uc.mem_write(SENTINEL, b"\xfe\xe7")  # b . (the emulation stops before it)
        self.uc = uc
        self.counts = dict.fromkeys(KINDS, 0)
        self._seen: dict[int, tuple[str, tuple[tuple[int, str], ...]]] = {}
        self._pending: set[int] = set()
        uc.hook_add(unicorn.UC_HOOK_CODE, self._count)

    def _decode(self, address: int, size: int) -> tuple[str, tuple[tuple[int, str], ...]]:
        """Kind of the instruction at ``address`` and, for an IT instruction, the
        addresses and kinds of the instructions of its block."""
        code = bytes(self.uc.mem_read(address, size))
        kind = instruction_kind(code)
        block: list[tuple[int, str]] = []
        if size == 2 and code[1] == 0xBF and code[0] & 0x0F:  # IT{x{y{z}}} cond
            mask = code[0] & 0x0F
            length = 4 - (mask & -mask).bit_length() + 1
            at = address + 2
            for _ in range(length):
                first = int.from_bytes(self.uc.mem_read(at, 2), "little")
                width = 4 if first >> 11 in (0b11101, 0b11110, 0b11111) else 2
                block.append((at, instruction_kind(bytes(self.uc.mem_read(at, width)))))
                at += width
        return kind, tuple(block)

    def _count(self, uc, address: int, size: int, _user) -> None:
        """The hook: count the instruction, and with an IT instruction the whole block.

        unicorn does not call the hook for an instruction of an IT block whose
        condition fails; the processor still issues it (as no operation), so the
        block is counted at its IT instruction and its instructions skipped here."""
        if self._pending:
            if address in self._pending:
                self._pending.discard(address)
                return
            self._pending.clear()
        seen = self._seen.get(address)
        if seen is None:
            seen = self._seen[address] = self._decode(address, size)
        kind, block = seen
        self.counts[kind] += 1
        for at, block_kind in block:
            self.counts[block_kind] += 1
            self._pending.add(at)

    def call(self, name: str, pointer: int = 0, reals=(), precision: str = "float32"
             ) -> tuple[int, dict]:
        """Call the image's function ``name`` and count the instructions it executes.

        Parameters
        ----------
        name : str
            A function of the image.
        pointer : int
            The first (integer or pointer) argument, in r0.
        reals : sequence of float
            The floating-point arguments, in s0, s1, ... (float32) or d0, d1, ...
            (float64), as the hard-float calling convention passes them.
        precision : str
            ``"float32"`` or ``"float64"``.

        Returns
        -------
        tuple
            (r0 on return, instructions executed by kind).
        """
        arm = self._arm
        uc = self.uc
        uc.reg_write(arm.UC_ARM_REG_SP, STACK_TOP)
        uc.reg_write(arm.UC_ARM_REG_LR, SENTINEL | 1)
        uc.reg_write(arm.UC_ARM_REG_R0, pointer)
        if precision == "float32":
            words = struct.unpack(f"<{len(reals)}I", struct.pack(f"<{len(reals)}f", *reals))
        else:
            words = struct.unpack(f"<{2 * len(reals)}I", struct.pack(f"<{len(reals)}d", *reals))
        for k, word in enumerate(words):
            uc.reg_write(arm.UC_ARM_REG_S0 + k, word)
        self.counts = dict.fromkeys(KINDS, 0)
        self._pending.clear()
        try:
            uc.emu_start(self.image.symbols[name] | 1, SENTINEL, count=MAX_INSTRUCTIONS)
        except KeyError:
            raise EmulationError(f"{name}: no such function in the image") from None
        except self._unicorn.UcError as exc:
            pc = uc.reg_read(arm.UC_ARM_REG_PC)
            raise EmulationError(f"{name}: the emulated call stopped at {pc:#x}: {exc}"
                                 ) from None
        if uc.reg_read(arm.UC_ARM_REG_PC) != SENTINEL:
            raise EmulationError(f"{name}: the emulated call did not return within "
                                 f"{MAX_INSTRUCTIONS} instructions")
        return uc.reg_read(arm.UC_ARM_REG_R0), dict(self.counts)

    def read_reals(self, address: int, n: int, precision: str = "float32") -> np.ndarray:
        """``n`` reals of ``precision`` from the emulated memory at ``address``."""
        dtype = np.float32 if precision == "float32" else np.float64
        size = n * np.dtype(dtype).itemsize
        return np.frombuffer(bytes(self.uc.mem_read(address, size)), dtype=dtype).copy()


def fp_total(counts: dict) -> int:
    """Floating-point (VFP) instructions of a count by kind."""
    return sum(counts[k] for k in FP_KINDS)


@dataclass(frozen=True)
class EmulatedSteps:
    """Instructions of ``imekf_ekf_step`` counted on the emulated Cortex-M4.

    Attributes
    ----------
    emulator, compiler : str
        ``unicorn <version>`` and the cross compiler's name and version.
    precision : str
        Of the emulated build.
    per_step : tuple of dict
        Instructions executed by each step, by kind (:data:`KINDS`).
    states : numpy.ndarray
        The state estimate x after the first correction and after each step,
        read from the emulated memory, shape (steps + 1, 5).
    statuses : tuple of int
        Status codes of the correction and of each step.
    samples : str
        What the steps were run on, for :meth:`text`.
    """

    emulator: str
    compiler: str
    precision: str
    per_step: tuple[dict, ...]
    states: np.ndarray
    statuses: tuple[int, ...]
    samples: str = "steady-state samples"

    @property
    def totals(self) -> tuple[int, ...]:
        """Instructions of each step."""
        return tuple(sum(c.values()) for c in self.per_step)

    @property
    def floating_point(self) -> tuple[int, ...]:
        """Floating-point (VFP) instructions of each step."""
        return tuple(fp_total(c) for c in self.per_step)

    def median_by_kind(self) -> dict:
        """Median over the steps of each kind's count."""
        return {k: median(c[k] for c in self.per_step) for k in KINDS}

    def text(self) -> str:
        """``N per step (min / median / max ...)``, the floating-point share and its
        kinds, the build, and that these are instructions, not cycles."""
        def span(values) -> str:
            return f"{min(values)} / {median(values):g} / {max(values)}"

        kinds = self.median_by_kind()
        names = {"add": "add/sub", "mul": "mul", "multiply_accumulate": "mul-add",
                 "div": "div", "sqrt": "sqrt", "other_arithmetic": "abs/neg/cmp/cvt/mov",
                 "load_store": "load/store", "transfer": "core-FP moves"}
        fp = ", ".join(f"{kinds[k]:g} {names[k]}" for k in FP_KINDS if kinds[k])
        return (f"{median(self.totals):g} per step (min / median / max {span(self.totals)} "
                f"over {len(self.per_step)} steps on {self.samples}), of them "
                f"floating-point {median(self.floating_point):g} ({fp}); "
                f"{self.compiler} -O2 {self.precision}; instructions executed, not cycles")


def emulate_steps(folder: str | Path | None, voltage, current, precision: str = "float32",
                  image: Image | None = None, samples: str = "steady-state samples"
                  ) -> EmulatedSteps:
    """Run the filter in ``folder`` on an emulated Cortex-M4 and count each step.

    Row 0 is a correction (``imekf_ekf_correct`` with ``current[0]``), row k a step
    (``imekf_ekf_step`` with ``voltage[k-1]``, ``current[k]``), as :func:`run_ekf`.

    Parameters
    ----------
    folder : path or None
        Holds the generated ``imekf_ekf.c`` and ``imekf_ekf.h`` (None when ``image``
        is given).
    voltage, current : array_like, shape (N, 2)
        Alpha-beta samples, V and A.
    precision : str
        The precision the C was generated in.
    image : Image, optional
        The image of ``folder``'s C, if already built (:func:`build_image`).
    samples : str
        What ``voltage`` and ``current`` are, for the text of the result.

    Returns
    -------
    EmulatedSteps

    Raises
    ------
    ToolMissing
        If the cross toolchain or the ``unicorn`` package is missing.
    EmulationError
        If an emulated call faults.
    """
    if image is None:
        image = build_image([Path(folder) / "imekf_ekf.c"])
    m4 = CortexM4(image)
    voltage = np.asarray(voltage, dtype=float)
    current = np.asarray(current, dtype=float)
    m4.call("imekf_ekf_init", STATE, precision=precision)
    status, _ = m4.call("imekf_ekf_correct", STATE, current[0], precision)
    statuses = [status]
    states = [m4.read_reals(STATE, 5, precision)]
    per_step = []
    for k in range(1, len(current)):
        status, counts = m4.call("imekf_ekf_step", STATE,
                                 (*voltage[k - 1], *current[k]), precision)
        statuses.append(status)
        states.append(m4.read_reals(STATE, 5, precision))
        per_step.append(counts)
        if status != 0:
            break
    return EmulatedSteps(f"{UNICORN} {m4.version}", image.compiler, precision,
                         tuple(per_step), np.array(states), tuple(statuses), samples)


DEFAULT_FREQUENCY = 50.0
"""Supply frequency of :func:`steady_state_samples` for a motor without a nameplate, Hz."""
DEFAULT_SLIP = 0.03
"""Slip of :func:`steady_state_samples` for a motor without a nameplate."""
DEFAULT_FLUX = 1.0
"""Stator voltage over supply angular frequency for a motor without a nameplate, Wb."""


def steady_state_samples(motor, sample_period: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Voltage and current of the motor in sinusoidal steady state, ``n`` samples.

    The stator voltage of rated amplitude (peak phase) at the rated frequency, the
    rotor turning at the rated slip (a motor without a nameplate: 50 Hz, slip 0.03,
    1 V s of voltage over angular frequency); the current is that voltage through the
    machine's steady-state impedance (stator and rotor voltage equations in the
    synchronous frame, d/dt = 0). Deterministic inputs for :func:`emulate_steps`.

    Parameters
    ----------
    motor : MotorParameters
        The motor.
    sample_period : float
        s.
    n : int
        Samples.

    Returns
    -------
    tuple of numpy.ndarray
        Voltage and current, alpha-beta, shape (n, 2) each.
    """
    if motor.has_nameplate:
        w = 2.0 * np.pi * motor.rated.frequency
        u = motor.rated.voltage * np.sqrt(2.0 / 3.0)
        slip = motor.rated_slip
    else:
        w = 2.0 * np.pi * DEFAULT_FREQUENCY
        u = w * DEFAULT_FLUX
        slip = DEFAULT_SLIP
    rs, rr = motor.stator_resistance, motor.rotor_resistance
    ls, lr, lm = motor.stator_inductance, motor.rotor_inductance, motor.magnetizing_inductance
    sw = slip * w
    impedance = rs + 1j * w * ls + (w * sw * lm * lm) / (rr + 1j * sw * lr)
    rotation = np.exp(1j * w * sample_period * np.arange(n))
    voltage = u * rotation
    current = u / impedance * rotation
    return (np.column_stack([voltage.real, voltage.imag]),
            np.column_stack([current.real, current.imag]))
