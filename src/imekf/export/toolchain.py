"""Compiling the generated C: host builds, the Cortex-M4F cross build, stack and size.

The compilers are external tools found on ``PATH``: ``gcc`` (host) and
``arm-none-eabi-gcc`` with ``arm-none-eabi-size`` and ``arm-none-eabi-nm``
(Debian package ``gcc-arm-none-eabi``). Functions that need a missing tool
raise :class:`ToolMissing`.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from imekf.errors import ImekfError

HOST_CC = "gcc"
ARM_CC = "arm-none-eabi-gcc"
ARM_SIZE = "arm-none-eabi-size"
ARM_NM = "arm-none-eabi-nm"

STRICT_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")
"""Host flags the generated C must compile with, warning-free."""
CORTEX_M4F_FLAGS = ("-std=c99", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard",
                    "-mfpu=fpv4-sp-d16", "-O2", "-Wall", "-Wextra", "-pedantic",
                    "-Wdouble-promotion", "-Werror")
"""Cortex-M4F flags (single-precision FPU, hard-float calling convention)."""

SOFT_DOUBLE_PREFIX = "__aeabi_d"
"""ARM run-time helpers of double-precision arithmetic (software emulation on an M4F)."""

_STEP = "imekf_ekf_step"
_CLOSED_FORM = "closed_form_functions"


class ToolMissing(ImekfError):
    """An external compiler or binary tool is not installed."""


def have(tool: str) -> bool:
    """Is ``tool`` on PATH?"""
    return shutil.which(tool) is not None


def _need(tool: str) -> str:
    path = shutil.which(tool)
    if path is None:
        raise ToolMissing(f"{tool} not found (install it to build or measure the C)")
    return path


def _run(cmd: list[str], what: str) -> str:
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if done.returncode != 0:
        raise ImekfError(f"{what} failed: {' '.join(cmd)}\n{done.stderr.strip()[:3000]}")
    return done.stdout


def compiler_version(tool: str) -> str:
    """First line of ``tool --version``, shortened (e.g. ``gcc 12.2.0``)."""
    line = _run([_need(tool), "--version"], f"{tool} --version").splitlines()[0]
    match = re.search(r"(\d+\.\d+\.\d+)", line)
    return f"{tool} {match.group(1)}" if match else line


def build_shared_library(folder: str | Path, output: str | Path,
                         flags: tuple[str, ...] = STRICT_FLAGS) -> Path:
    """Compile ``folder/imekf_ekf.c`` into a host shared library (for ctypes)."""
    output = Path(output)
    _run([_need(HOST_CC), *flags, "-shared", "-fPIC", "-o", str(output),
          str(Path(folder) / "imekf_ekf.c"), "-lm"], "host build")
    return output


def build_example(folder: str | Path, output: str | Path,
                  flags: tuple[str, ...] = STRICT_FLAGS) -> Path:
    """Compile the example (``main.c`` and ``imekf_ekf.c``) into an executable."""
    folder = Path(folder)
    output = Path(output)
    _run([_need(HOST_CC), *flags, "-o", str(output), str(folder / "main.c"),
          str(folder / "imekf_ekf.c"), "-lm"], "example build")
    return output


def _stack_usage(su_file: Path) -> dict[str, int]:
    """Function -> bytes from a gcc ``.su`` file (``file:line:col:name<TAB>bytes<TAB>kind``)."""
    usage = {}
    for line in su_file.read_text().splitlines():
        location, size, _ = line.split("\t")
        usage[location.rsplit(":", 1)[-1]] = int(size)
    return usage


@dataclass(frozen=True)
class StackUse:
    """Stack of a step from ``-fstack-usage``, bytes.

    Attributes
    ----------
    compiler : str
        Compiler and version.
    step : int
        Frame of ``imekf_ekf_step`` (the model, prediction and correction inlined into it).
    closed_form : int
        Frame of the ZOH model's closed-form branch (a separate function, called
        only at large |omega_r T|; 0 for Euler).
    """

    compiler: str
    step: int
    closed_form: int

    @property
    def worst(self) -> int:
        """Step plus the closed-form branch (library calls of math.h not included)."""
        return self.step + self.closed_form

    def text(self) -> str:
        extra = (f", {self.worst} with the closed-form branch" if self.closed_form else "")
        return f"{self.step} bytes{extra} ({self.compiler} -O2; math.h calls not included)"


def _object(folder: Path, cc: str, flags: tuple[str, ...], tmp: Path) -> tuple[Path, dict]:
    obj = tmp / "imekf_ekf.o"
    _run([_need(cc), *flags, "-fstack-usage", "-c", str(folder / "imekf_ekf.c"), "-o", str(obj)],
         f"{cc} build")
    return obj, _stack_usage(obj.with_suffix(".su"))


def host_stack(folder: str | Path) -> StackUse:
    """Stack use of the step, host gcc with :data:`STRICT_FLAGS`."""
    with tempfile.TemporaryDirectory(prefix="imekf-su-") as tmp:
        _, usage = _object(Path(folder), HOST_CC, STRICT_FLAGS, Path(tmp))
    return StackUse(compiler_version(HOST_CC), usage[_STEP], usage.get(_CLOSED_FORM, 0))


@dataclass(frozen=True)
class CrossBuild:
    """The Cortex-M4F object of the filter.

    Attributes
    ----------
    text, data, bss : int
        Section sizes from ``arm-none-eabi-size``, bytes (code and constants in text).
    stack : StackUse
        From ``-fstack-usage``.
    soft_double_calls : tuple of str
        ``__aeabi_d*`` helpers the object calls (software double precision); empty
        when all arithmetic is single precision on the FPU.
    undefined : tuple of str
        Every symbol the object needs from elsewhere (math.h functions, helpers).
    """

    text: int
    data: int
    bss: int
    stack: StackUse
    soft_double_calls: tuple[str, ...]
    undefined: tuple[str, ...]


def cortex_m4f_build(folder: str | Path) -> CrossBuild:
    """Cross-compile ``folder/imekf_ekf.c`` with :data:`CORTEX_M4F_FLAGS` and inspect it."""
    with tempfile.TemporaryDirectory(prefix="imekf-m4f-") as tmp:
        obj, usage = _object(Path(folder), ARM_CC, CORTEX_M4F_FLAGS, Path(tmp))
        size_lines = _run([_need(ARM_SIZE), str(obj)], "arm-none-eabi-size").splitlines()
        text, data, bss = (int(v) for v in size_lines[1].split()[:3])
        undefined = tuple(sorted(
            line.split()[-1] for line in
            _run([_need(ARM_NM), "-u", str(obj)], "arm-none-eabi-nm").splitlines()
            if line.strip()))
    stack = StackUse(compiler_version(ARM_CC) + " cortex-m4 hard-float", usage[_STEP],
                     usage.get(_CLOSED_FORM, 0))
    return CrossBuild(text, data, bss, stack,
                      tuple(s for s in undefined if s.startswith(SOFT_DOUBLE_PREFIX)), undefined)
