"""``imekf export-c`` as a function: generate, measure, write.

:func:`export_c` generates the C of :mod:`.c_code` for one motor and
configuration, measures it with the compilers that are installed (operations
per step with ``g++``, stack with ``gcc`` and ``arm-none-eabi-gcc``, code size
on the Cortex-M4F), prints those counts into the header comments and writes the
files. Every file is written whole or not at all (:mod:`imekf.io.atomic`) and
only after all the work is done.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from imekf.estimators.ekf import EkfConfig
from imekf.export import c_code, flops, toolchain
from imekf.io.atomic import FileSet
from imekf.io.output_paths import Outputs
from imekf.motor.parameters import MotorParameters

CXX = "g++"


@dataclass(frozen=True)
class ExportReport:
    """What :func:`export_c` wrote and measured.

    Attributes
    ----------
    files : tuple of Path
        The files written.
    precision, discretization : str
        Of the generated filter.
    state_bytes : int
        ``sizeof(imekf_ekf_state)``, bytes.
    flop_counts : dict or None
        Operations per step of the C by path (``series``, ``closed_form``) and
        kind (:data:`~.flops.KINDS`); None if no C++ compiler was found.
    host_stack, arm : StackUse, CrossBuild or None
        Host stack use and the Cortex-M4F build; None without the compiler.
    counts : MeasuredCounts
        The counts as printed in the headers.
    """

    files: tuple[Path, ...]
    precision: str
    discretization: str
    state_bytes: int
    flop_counts: dict | None
    host_stack: toolchain.StackUse | None
    arm: toolchain.CrossBuild | None
    counts: c_code.MeasuredCounts

    def summary_lines(self) -> list[str]:
        """Lines for the command's output: what was measured, and for each count that was
        not, the tool that was missing."""
        lines = [f"filter: {self.discretization} model, {self.precision}",
                 f"floating-point operations per step: {self.counts.flops}",
                 f"state: {self.state_bytes} bytes"]
        lines += [f"stack, {line}" for line in self.counts.stack.splitlines()]
        lines.append(f"Cortex-M4F object: {self.counts.cortex_m4f_object}")
        return lines


def check_output_folder(out_dir: str | Path, inputs=()) -> Path:
    """The output folder, checked before any work
    (:meth:`imekf.io.output_paths.Outputs.folder`: not a file, not under one, none of
    its files a folder or one of ``inputs``, the files the export reads; a folder that
    is not empty must be one an export wrote, known by its header, as the export
    replaces it whole)."""
    return Outputs(inputs).folder(out_dir, "--out", c_code.FILES, own=c_code.HEADER)


def _flops_text(counts: dict, discretization: str) -> str:
    series = counts["series"]
    parts = (f"{flops.flops_of(series)} ({series['add']} add/sub, {series['mul']} mul, "
             f"{series['div']} div")
    if discretization == "zoh":
        closed = counts["closed_form"]
        return (f"{parts}) on the power-series path of the ZOH model; "
                f"{flops.flops_of(closed)} and {closed['call']} math.h calls on its "
                f"closed-form path (large |omega_r T|); counted by running the step on a "
                f"counting number type")
    return f"{parts}); counted by running the step on a counting number type"


def measure(folder: Path, discretization: str, precision: str):
    """Operation counts, host stack and Cortex-M4F build of the C in ``folder``, each
    None if its compiler is missing."""
    counts = flops.count_c_step(folder, CXX) if toolchain.have(CXX) else None
    host = toolchain.host_stack(folder) if toolchain.have(toolchain.HOST_CC) else None
    missing_arm = next((t for t in (toolchain.ARM_CC, toolchain.ARM_SIZE, toolchain.ARM_NM)
                        if not toolchain.have(t)), None)
    arm = toolchain.cortex_m4f_build(folder) if missing_arm is None else None
    stack_lines = [f"Cortex-M4F: {arm.stack.text()}" if arm is not None
                   else f"Cortex-M4F: not measured ({missing_arm} not found)",
                   f"host: {host.text()}" if host is not None
                   else f"host: not measured ({toolchain.HOST_CC} not found)"]
    text = c_code.MeasuredCounts(
        flops=(_flops_text(counts, discretization) if counts is not None
               else f"not measured ({CXX} not found)"),
        stack="\n".join(stack_lines),
        cortex_m4f_object=(
            f"text {arm.text} B, data {arm.data} B, bss {arm.bss} B; double-precision "
            f"helpers called: {', '.join(arm.soft_double_calls) or 'none'}" if arm is not None
            else f"not measured ({missing_arm} not found)"),
    )
    return counts, host, arm, text


def export_c(motor: MotorParameters, config: EkfConfig, precision: str,
             out_dir: str | Path, inputs=()) -> ExportReport:
    """Generate the C filter into ``out_dir`` (created if missing) and measure it.

    Parameters
    ----------
    motor : MotorParameters
        The filter's model of the motor.
    config : EkfConfig
        Filter settings, discretization included.
    precision : str
        ``"float32"`` or ``"float64"``.
    out_dir : path
        Output folder; its four files (:data:`~.c_code.FILES`) are replaced, all or
        none.
    inputs : iterable of path
        Files the export was made from (a motor file, an EKF file): never replaced.

    Returns
    -------
    ExportReport
    """
    c_code.check_precision(precision)
    out = check_output_folder(out_dir, inputs)
    with tempfile.TemporaryDirectory(prefix="imekf-export-") as tmp:
        for name, text in c_code.generate_c(motor, config, precision).items():
            (Path(tmp) / name).write_text(text, encoding="utf-8")
        counts, host, arm, measured = measure(Path(tmp), config.discretization, precision)
    files = c_code.generate_c(motor, config, precision, measured)
    with FileSet() as fileset:  # the four files, or none; an earlier export replaced
        fileset.folder(out, replace=True)
        written = [fileset.write_text(out / name, text) for name, text in files.items()]
    return ExportReport(tuple(Path(p) for p in written), precision, config.discretization,
                        c_code.state_bytes(precision), counts, host, arm, measured)
