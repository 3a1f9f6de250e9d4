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
CORTEX_M4F_MACHINE = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")
"""The Cortex-M4F target: Thumb, single-precision FPU, hard-float calling convention."""
CORTEX_M4F_FLAGS = ("-std=c99", *CORTEX_M4F_MACHINE, "-O2", "-Wall", "-Wextra", "-pedantic",
                    "-Wdouble-promotion", "-Werror")
"""Cortex-M4F flags of the generated C: the target and the warnings it must pass."""

SOFT_DOUBLE_PREFIX = "__aeabi_d"
"""ARM run-time helpers of double-precision arithmetic (software emulation on an M4F)."""

_STEP = "imekf_ekf_step"
_CLOSED_FORM = "closed_form_functions"


class ToolMissing(ImekfError):
    """An external compiler or binary tool is not installed."""


def have(tool: str) -> bool:
    """Is ``tool`` on PATH?"""
    return shutil.which(tool) is not None


def need(tool: str) -> str:
    """The path of ``tool``; :class:`ToolMissing` when it is not on PATH."""
    path = shutil.which(tool)
    if path is None:
        raise ToolMissing(f"{tool} not found (install it to build or measure the C)")
    return path


def run_tool(cmd: list[str], what: str) -> str:
    """Run ``cmd`` (at most 300 s) and return its standard output; an :class:`ImekfError`
    naming ``what``, the command and its standard error when it fails."""
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if done.returncode != 0:
        raise ImekfError(f"{what} failed: {' '.join(cmd)}\n{done.stderr.strip()[:3000]}")
    return done.stdout


def compiler_version(tool: str) -> str:
    """First line of ``tool --version``, shortened (e.g. ``gcc 12.2.0``)."""
    line = run_tool([need(tool), "--version"], f"{tool} --version").splitlines()[0]
    match = re.search(r"(\d+\.\d+\.\d+)", line)
    return f"{tool} {match.group(1)}" if match else line


def build_shared_library(folder: str | Path, output: str | Path,
                         flags: tuple[str, ...] = STRICT_FLAGS, extra_sources=(),
                         cc: str = HOST_CC) -> Path:
    """Compile ``folder/imekf_ekf.c`` (and ``extra_sources``, paths) with ``cc`` into a
    host shared library (for ctypes)."""
    output = Path(output)
    run_tool([need(cc), *flags, "-shared", "-fPIC", "-o", str(output),
              str(Path(folder) / "imekf_ekf.c"), *map(str, extra_sources), "-lm"],
             f"{cc} shared-library build")
    return output


def _call_graph(ci_file: Path) -> tuple[dict[str, int | None], dict[str, set[str]]]:
    """Frames (bytes; None for functions defined elsewhere) and callees from gcc's
    ``-fcallgraph-info=su`` file, keyed by function name."""
    frames: dict[str, int | None] = {}
    callees: dict[str, set[str]] = {}
    for line in ci_file.read_text().splitlines():
        node = re.match(r'node: \{ title: "([^"]+)" label: "([^"]*)"', line)
        if node:
            size = re.search(r"\\n(\d+) bytes", node.group(2))
            frames[node.group(1).rsplit(":", 1)[-1]] = int(size.group(1)) if size else None
        edge = re.match(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', line)
        if edge:
            source, target = (name.rsplit(":", 1)[-1] for name in edge.groups())
            callees.setdefault(source, set()).add(target)
    return frames, callees


def _deepest(name: str, frames, callees, skip: frozenset = frozenset()
             ) -> tuple[int, tuple[str, ...]]:
    """Largest sum of frames on a call path from ``name`` (the file's functions only),
    bytes, and that path."""
    below = [_deepest(c, frames, callees, skip) for c in callees.get(name, ())
             if c not in skip and c != name]
    size, path = max(below, default=(0, ()))
    return (frames.get(name) or 0) + size, (name, *path)


@dataclass(frozen=True)
class StackUse:
    """Stack of a step from ``-fstack-usage`` frames along gcc's call graph, bytes.

    Attributes
    ----------
    compiler : str
        Compiler, version and target.
    frames : dict
        Frame of each function of the file that is on a path from ``imekf_ekf_step``
        (the functions gcc did not inline).
    worst : int
        Deepest path from ``imekf_ekf_step``, the closed-form branch of the ZOH model
        included (called only at large |omega_r T|), bytes.
    usual : int
        Deepest path without that branch, bytes.
    worst_path, usual_path : tuple of str
        The functions on those paths, from ``imekf_ekf_step``.
    external : tuple of str
        Functions called from elsewhere (math.h), whose stack is not included.
    """

    compiler: str
    frames: dict
    worst: int
    usual: int
    external: tuple[str, ...]
    worst_path: tuple[str, ...] = ()
    usual_path: tuple[str, ...] = ()

    def _path(self, path: tuple[str, ...]) -> str:
        return " + ".join(f"{n} {self.frames[n]}" for n in path if n in self.frames)

    @property
    def all_frames(self) -> int:
        """Sum of the frames of every function on a path from ``imekf_ekf_step``, bytes:
        more than the stack ever holds when no one path goes through them all."""
        return sum(self.frames.values())

    def text(self) -> str:
        """``deepest call path N bytes (its frames)``, the closed-form branch's deeper
        path if any, the sum of all the functions' frames when it is more than the
        deepest path, the compiler and what is not counted."""
        parts = [f"deepest call path {self.usual} bytes ({self._path(self.usual_path)})"]
        if self.worst != self.usual:
            parts.append(f"with the closed-form branch {self.worst} bytes "
                         f"({self._path(self.worst_path)})")
        if self.all_frames > self.worst:
            frames = ", ".join(f"{n} {b}" for n, b in self.frames.items())
            parts.append(f"frames of all {len(self.frames)} functions {self.all_frames} bytes "
                         f"({frames}), never all on the stack at once")
        calls = (f"; not counted, defined elsewhere: {', '.join(self.external)}"
                 if self.external else "")
        return "; ".join(parts) + f" ({self.compiler} -O2{calls})"


def _reachable(name: str, callees) -> list[str]:
    seen: list[str] = []
    stack = [name]
    while stack:
        current = stack.pop()
        if current not in seen:
            seen.append(current)
            stack.extend(sorted(callees.get(current, ()), reverse=True))
    return seen


def _object(folder: Path, cc: str, flags: tuple[str, ...], tmp: Path):
    obj = tmp / "imekf_ekf.o"
    run_tool([need(cc), *flags, "-fstack-usage", "-fcallgraph-info=su", "-c",
              str(folder / "imekf_ekf.c"), "-o", str(obj)], f"{cc} build")
    return obj, _call_graph(obj.with_suffix(".ci"))


def _stack(compiler: str, graph) -> StackUse:
    frames, callees = graph
    reachable = _reachable(_STEP, callees)
    worst, worst_path = _deepest(_STEP, frames, callees)
    usual, usual_path = _deepest(_STEP, frames, callees, frozenset({_CLOSED_FORM}))
    return StackUse(
        compiler=compiler,
        frames={n: frames[n] for n in reachable if frames.get(n) is not None},
        worst=worst, usual=usual, worst_path=worst_path, usual_path=usual_path,
        external=tuple(sorted(n for n in reachable if frames.get(n) is None)),
    )


def host_stack(folder: str | Path) -> StackUse:
    """Stack use of the step, host gcc with :data:`STRICT_FLAGS`."""
    with tempfile.TemporaryDirectory(prefix="imekf-su-") as tmp:
        _, graph = _object(Path(folder), HOST_CC, STRICT_FLAGS, Path(tmp))
    return _stack(compiler_version(HOST_CC), graph)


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
        obj, graph = _object(Path(folder), ARM_CC, CORTEX_M4F_FLAGS, Path(tmp))
        size_lines = run_tool([need(ARM_SIZE), str(obj)], "arm-none-eabi-size").splitlines()
        text, data, bss = (int(v) for v in size_lines[1].split()[:3])
        undefined = tuple(sorted(
            line.split()[-1] for line in
            run_tool([need(ARM_NM), "-u", str(obj)], "arm-none-eabi-nm").splitlines()
            if line.strip()))
    stack = _stack(compiler_version(ARM_CC) + " cortex-m4 hard-float", graph)
    return CrossBuild(text, data, bss, stack,
                      tuple(s for s in undefined if s.startswith(SOFT_DOUBLE_PREFIX)), undefined)
