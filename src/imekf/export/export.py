"""``imekf export-c`` as a function: generate, measure, write.

:func:`export_c` generates the C of :mod:`.c_code` for one motor and
configuration, measures it with the compilers that are installed (operations
per step with ``g++``, stack with ``gcc`` and ``arm-none-eabi-gcc``, code size
on the Cortex-M4F, instructions of a step on an emulated Cortex-M4 with
``unicorn``), prints those counts into the header comments and writes the
files. Every file is written whole or not at all (:mod:`imekf.io.atomic`) and
only after all the work is done.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from imekf.estimators.ekf import EkfConfig
from imekf.export import c_code, emulate, flops, toolchain
from imekf.io.atomic import FileSet
from imekf.io.output_paths import Outputs
from imekf.motor.parameters import MotorParameters

CXX = "g++"
EMULATED_STEPS = 100
"""Steps of the filter run on the emulated Cortex-M4 to count their instructions."""
CLOCK_HZ = 168e6
"""Cortex-M4F clock of the cycle estimate, Hz (an STM32F4-class part)."""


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
    emulated : EmulatedSteps or None
        Instructions of the steps run on an emulated Cortex-M4 (float32 builds); None
        when not measured (the reason is in ``counts.instructions``).
    """

    files: tuple[Path, ...]
    precision: str
    discretization: str
    state_bytes: int
    flop_counts: dict | None
    host_stack: toolchain.StackUse | None
    arm: toolchain.CrossBuild | None
    counts: c_code.MeasuredCounts
    emulated: emulate.EmulatedSteps | None = None

    def summary_lines(self) -> list[str]:
        """Lines for the command's output: what was measured, and for each count that was
        not, the tool that was missing."""
        lines = [f"filter: {self.discretization} model, {self.precision}",
                 f"floating-point operations per step: {self.counts.flops}",
                 f"state: {self.state_bytes} bytes"]
        lines += [f"stack, {line}" for line in self.counts.stack.splitlines()]
        lines.append(f"Cortex-M4F object: {self.counts.cortex_m4f_object}")
        lines.append(f"cycles per step, Cortex-M4F: {self.counts.cycles}")
        lines.append(self.counts.instructions)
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


def _cycles_text(counts: dict | None, precision: str) -> str:
    if precision != "float32":
        return "not estimated (float64: software double precision on a Cortex-M4F)"
    if counts is None:
        return f"not estimated ({CXX} not found)"
    series = flops.flops_of(counts["series"])
    return (f"about {series}, an estimate (1 cycle per floating-point operation of the "
            f"series path, {series / CLOCK_HZ * 1e6:.1f} us at {CLOCK_HZ / 1e6:.0f} MHz; "
            f"loads, stores and the 14-cycle divisions not counted), not a measurement")


def _emulated(folder: Path, precision: str, samples):
    """The emulated steps and their line, or None and why not."""
    label = c_code.INSTRUCTIONS_LABEL
    if precision != "float32":
        return None, (f"{label}: not measured (float64: software double precision on a "
                      f"Cortex-M4F; counted for float32 builds)")
    if samples is None:
        return None, f"{label}: not measured (no samples)"
    missing = emulate.missing_tool()
    if missing is not None:
        return None, f"{label}: not measured ({missing} not found)"
    steps = emulate.emulate_steps(folder, *samples, precision)
    return steps, f"{label} ({steps.emulator}): {steps.text()}"


def measure(folder: Path, discretization: str, precision: str, samples=None):
    """Operation counts, host stack, Cortex-M4F build and emulated steps of the C in
    ``folder``, each None if its tool is missing.

    Parameters
    ----------
    folder : Path
        Holds the generated files.
    discretization, precision : str
        Of the generated filter.
    samples : tuple of numpy.ndarray, optional
        Voltage and current, (N, 2) each, the emulated Cortex-M4 runs the step on
        (:func:`~.emulate.emulate_steps`); without them the instructions are not
        counted.

    Returns
    -------
    tuple
        (operation counts, host stack, Cortex-M4F build, the texts as
        :class:`~.c_code.MeasuredCounts`, emulated steps).
    """
    counts = flops.count_c_step(folder, CXX) if toolchain.have(CXX) else None
    host = toolchain.host_stack(folder) if toolchain.have(toolchain.HOST_CC) else None
    missing_arm = next((t for t in (toolchain.ARM_CC, toolchain.ARM_SIZE, toolchain.ARM_NM)
                        if not toolchain.have(t)), None)
    arm = toolchain.cortex_m4f_build(folder) if missing_arm is None else None
    stack_lines = [f"Cortex-M4F: {arm.stack.text()}" if arm is not None
                   else f"Cortex-M4F: not measured ({missing_arm} not found)",
                   f"host: {host.text()}" if host is not None
                   else f"host: not measured ({toolchain.HOST_CC} not found)"]
    emulated, instructions = _emulated(folder, precision, samples)
    text = c_code.MeasuredCounts(
        flops=(_flops_text(counts, discretization) if counts is not None
               else f"not measured ({CXX} not found)"),
        stack="\n".join(stack_lines),
        cortex_m4f_object=(
            f"text {arm.text} B, data {arm.data} B, bss {arm.bss} B; double-precision "
            f"helpers called: {', '.join(arm.soft_double_calls) or 'none'}" if arm is not None
            else f"not measured ({missing_arm} not found)"),
        cycles=_cycles_text(counts, precision),
        instructions=instructions,
    )
    return counts, host, arm, text, emulated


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
        samples = emulate.steady_state_samples(motor, config.resolved_sample_period,
                                               EMULATED_STEPS + 1)
        counts, host, arm, measured, emulated = measure(
            Path(tmp), config.discretization, precision, samples)
    files = c_code.generate_c(motor, config, precision, measured)
    with FileSet() as fileset:  # the four files, or none; an earlier export replaced
        fileset.folder(out, replace=True)
        written = [fileset.write_text(out / name, text) for name, text in files.items()]
    return ExportReport(tuple(Path(p) for p in written), precision, config.discretization,
                        c_code.state_bytes(precision), counts, host, arm, measured, emulated)
