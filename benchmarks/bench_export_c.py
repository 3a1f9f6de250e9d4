"""The exported C filter: host time per step against the Numba kernel, operation counts,
Cortex-M4F size and stack, and the cycles estimate.

    python benchmarks/bench_export_c.py [--samples 200000] [--repeats 5] [--json out.json]

Same record for all (the loaded 2.2 kW motor from the project's plant, 12-bit ADC,
0.02 A noise, 10 kHz; tests/sim_data.py), same run, best of ``repeats``:

- the Numba kernel: ``ekf_kernel.run_sequence`` over the record into arrays allocated
  once (as benchmarks/bench_ekf.py);
- the C of ``imekf export-c`` (float32 and float64), built with ``gcc -O2`` (the
  strict flags of the tests) and with ``-O2 -march=native``, looping over the same
  record held in memory, timed with ``clock_gettime`` inside the C (no Python per
  step). Its estimates are compared with the kernel's.

Operation counts: the Python kernel's step on counting numbers and the C's compiled
as C++ with a counting type (imekf.export.flops). Cortex-M4F: arm-none-eabi-gcc
object size and ``-fstack-usage``; cycles per step estimated at 1 flop per cycle
(an estimate); instructions per step counted on an emulated Cortex-M4 (unicorn,
imekf.export.emulate) over the record's first ``--emulated-steps`` steps, float32
and float64 (software double precision).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from sim_data import loaded_steady_state_log  # noqa: E402

from imekf.estimators import ekf_kernel as kernel  # noqa: E402
from imekf.estimators.ekf import EkfConfig  # noqa: E402
from imekf.export import c_code, emulate, flops, toolchain  # noqa: E402
from imekf.motor.motor_file import load_motor  # noqa: E402

CLOCK_HZ = 168e6
"""Cortex-M4F clock of the estimate, Hz (an STM32F4-class part)."""
ISR_HZ = 10e3
"""Control interrupt rate of the estimate, Hz (the filter's 100 us sample period)."""

BENCH_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "imekf_ekf.h"

int main(int argc, char **argv)
{
    long n, k;
    int repeat, repeats = atoi(argv[2]), status = 0;
    double best = 1e300;
    double *raw;
    imekf_real *rec;
    FILE *f = fopen(argv[1], "rb");
    FILE *out = fopen(argv[3], "wb");
    imekf_ekf_state s;
    fseek(f, 0, SEEK_END);
    n = ftell(f) / (4 * (long)sizeof(double));
    fseek(f, 0, SEEK_SET);
    raw = malloc(n * 4 * sizeof(double));
    rec = malloc(n * 4 * sizeof(imekf_real));
    if (fread(raw, sizeof(double), 4 * n, f) != (size_t)(4 * n)) return 3;
    for (k = 0; k < 4 * n; ++k) rec[k] = (imekf_real)raw[k];
    for (repeat = 0; repeat < repeats; ++repeat) {
        struct timespec t0, t1;
        double seconds;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        imekf_ekf_init(&s);
        status |= imekf_ekf_correct(&s, rec[2], rec[3]);
        for (k = 1; k < n; ++k) {
            const imekf_real *u = rec + 4 * (k - 1), *i = rec + 4 * k;
            status |= imekf_ekf_step(&s, u[0], u[1], i[2], i[3]);
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        seconds = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        if (seconds < best) best = seconds;
    }
    /* the last state, to check against the kernel */
    for (k = 0; k < 5; ++k) { double v = (double)s.x[k]; fwrite(&v, sizeof v, 1, out); }
    printf("%.6g %d\n", best / (double)(n - 1), status);
    return 0;
}
"""


def best_of(repeats: int, fn) -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def numba_ns_per_step(motor, voltage, current, config, repeats):
    n = len(current)
    outputs = (np.empty((n, 5)), np.empty((n, 5)), np.empty((n, 2)))
    x = np.empty(5)

    def run():
        x[:] = config.initial_state
        kernel.run_sequence(x, config.initial_covariance_matrix, voltage, current,
                            config.process_noise, config.measurement_covariance, motor.pack(),
                            config.resolved_sample_period, config.discretization_code, 0, n,
                            *outputs, config.zoh_reuse_tolerance)

    run()  # compile
    seconds = best_of(repeats, run)
    return seconds / n * 1e9, x.copy()


def c_ns_per_step(folder: Path, record: Path, repeats: int, flags: list[str]):
    exe = folder / ("bench" + "".join(f.replace("=", "_") for f in flags))
    (folder / "bench.c").write_text(BENCH_C)
    subprocess.run(["gcc", "-std=c99", *flags, "-o", str(exe), str(folder / "bench.c"),
                    str(folder / "imekf_ekf.c"), "-lm"], check=True)
    last = folder / "last.bin"
    out = subprocess.run([str(exe), str(record), str(repeats), str(last)], check=True,
                         capture_output=True, text=True).stdout.split()
    return float(out[0]) * 1e9, int(out[1]), np.fromfile(last, dtype=np.float64)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--emulated-steps", type=int, default=200,
                        help="steps run on the emulated Cortex-M4")
    parser.add_argument("--json", help="write the figures as JSON to this path")
    args = parser.parse_args()

    motor = load_motor("motulator-2.2kw")
    T = EkfConfig().resolved_sample_period
    voltage, current, _ = loaded_steady_state_log(motor, motor.rated_torque,
                                                  duration=args.samples * T, settle=0.5)
    voltage = np.ascontiguousarray(voltage)
    current = np.ascontiguousarray(current)
    report = {"samples": len(current), "gcc": toolchain.compiler_version("gcc"),
              "step_ns": {}, "flops": {}, "cortex_m4f": {}, "estimate": {}, "emulated": {}}
    missing_emulator = emulate.missing_tool()
    print(f"data: {len(current)} samples of the loaded 2.2 kW motor at 10 kHz; "
          f"{report['gcc']}")
    with tempfile.TemporaryDirectory(prefix="imekf-bench-c-") as tmp:
        record = Path(tmp) / "record.bin"
        np.column_stack([voltage, current]).astype(np.float64).tofile(record)
        for discretization in ("euler", "zoh"):
            config = EkfConfig(discretization=discretization)
            numba_ns, x_numba = numba_ns_per_step(motor, voltage, current, config,
                                                  args.repeats)
            row = {"numba_kernel": numba_ns}
            python_counts = flops.count_python_step(discretization)
            report["flops"][discretization] = {"python_kernel": python_counts}
            for precision in c_code.PRECISIONS:
                folder = Path(tmp) / f"{precision}-{discretization}"
                folder.mkdir()
                for name, text in c_code.generate_c(motor, config, precision).items():
                    (folder / name).write_text(text)
                for label, flags in (("O2", ["-O2"]), ("O2_native", ["-O2", "-march=native"])):
                    ns, status, x_c = c_ns_per_step(folder, record, args.repeats, flags)
                    row[f"c_{precision}_{label}"] = ns
                    rel = float(np.max(np.abs(x_c - x_numba) / np.maximum(np.abs(x_numba),
                                                                           1e-300)))
                    row[f"c_{precision}_{label}_status"] = status
                    row[f"c_{precision}_last_state_max_relative_difference"] = rel
                counts = flops.count_c_step(folder)
                report["flops"][discretization][f"c_{precision}"] = counts
                if missing_emulator is None:
                    rows = slice(0, args.emulated_steps + 1)
                    steps = emulate.emulate_steps(folder, voltage[rows], current[rows],
                                                  precision, samples="the record")
                    report["emulated"][f"{precision}_{discretization}"] = {
                        "emulator": steps.emulator, "compiler": steps.compiler,
                        "steps": len(steps.per_step), "totals": list(steps.totals),
                        "floating_point": list(steps.floating_point),
                        "median_by_kind": steps.median_by_kind(), "text": steps.text()}
                if precision == "float32" and toolchain.have(toolchain.ARM_CC):
                    build = toolchain.cortex_m4f_build(folder)
                    report["cortex_m4f"][discretization] = {
                        "text": build.text, "data": build.data, "bss": build.bss,
                        "stack_usual": build.stack.usual, "stack_worst": build.stack.worst,
                        "stack_frames": build.stack.frames,
                        "soft_double_calls": list(build.soft_double_calls),
                        "undefined": list(build.undefined), "compiler": build.stack.compiler}
                    series = flops.flops_of(counts["series"])
                    report["estimate"][discretization] = {
                        "flops_per_step": series,
                        "cycles_at_1_flop_per_cycle": series,
                        "us_at_168_MHz": series / CLOCK_HZ * 1e6,
                        "share_of_10kHz_period": series / CLOCK_HZ * ISR_HZ}
            report["step_ns"][discretization] = row

    print()
    print(f"{'ns per step':34} {'euler':>10} {'zoh':>10}")
    keys = ["numba_kernel"] + [f"c_{p}_{o}" for p in c_code.PRECISIONS
                               for o in ("O2", "O2_native")]
    for key in keys:
        print(f"{key:34} " + " ".join(f"{report['step_ns'][d][key]:10.1f}"
                                      for d in ("euler", "zoh")))
    for key in keys[1:]:
        print(f"{'ratio ' + key + ' / numba':34} " + " ".join(
            f"{report['step_ns'][d][key] / report['step_ns'][d]['numba_kernel']:10.2f}"
            for d in ("euler", "zoh")))
    for d in ("euler", "zoh"):
        row = report["step_ns"][d]
        print(f"{d}: last state, C vs kernel, max relative difference: "
              f"float64 {row['c_float64_last_state_max_relative_difference']:.2g}, "
              f"float32 {row['c_float32_last_state_max_relative_difference']:.2g}")
    print()
    for d in ("euler", "zoh"):
        f = report["flops"][d]
        print(f"flops per step, {d}: Python kernel {flops.flops_of(f['python_kernel'])} "
              f"{f['python_kernel']}, C {flops.flops_of(f['c_float32']['series'])} "
              f"{f['c_float32']['series']}")
        if d == "zoh":
            print(f"  closed-form path: C {flops.flops_of(f['c_float32']['closed_form'])} "
                  f"{f['c_float32']['closed_form']}")
    for d, m in report["cortex_m4f"].items():
        e = report["estimate"][d]
        print(f"Cortex-M4F float32 {d}: text {m['text']} B, data {m['data']}, bss {m['bss']}, "
              f"stack {m['stack_usual']} B ({m['stack_worst']} closed form; {m['stack_frames']}), "
              f"soft-double "
              f"helpers {m['soft_double_calls'] or 'none'}; estimate {e['flops_per_step']} "
              f"cycles = {e['us_at_168_MHz']:.2f} us at 168 MHz = "
              f"{100 * e['share_of_10kHz_period']:.1f} % of a 10 kHz period")
    for key, e in report["emulated"].items():
        print(f"instructions on an emulated Cortex-M4 ({e['emulator']}), {key}, first "
              f"{e['steps']} steps of the record: {e['text']}")
    if missing_emulator is not None:
        print(f"instructions on an emulated Cortex-M4: not measured ({missing_emulator} "
              f"not found)")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
