"""Wall time of the compiled closed-loop drive: real-time factors, parallel runs, the
paper's experiment at two speed process noises.

    python benchmarks/bench_drive.py [--repeat 5] [--json out.json]

1. one simulated second at 10 kHz (after compilation), sensorless, averaged and
   switched inverter, on the paper's motor and the motulator machine: best of
   ``--repeat``; as ms per simulated second and as simulated seconds per wall second;
2. a batch of 8 one-second runs through :func:`imekf.scenarios.batch.run_scenarios`
   with 1 and 2 worker threads (simulated seconds per wall second);
3. the metrics of the paper's start-up (scenario ``paper-startup``) with the speed
   process noise of the scenario, (0.71 rad/s)^2, and the EKF default (0.5 rad/s)^2.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from imekf.inverter.config import InverterConfig
from imekf.metrics.drive import drive_metrics
from imekf.motor.motor_file import load_motor
from imekf.scenarios.batch import run_scenarios
from imekf.scenarios.scenario import run_scenario
from imekf.scenarios.scenario_file import load_scenario
from imekf.simulation.drive import DriveConfig, simulate_drive
from imekf.simulation.profiles import Profile


def wall_time(motor, config, repeat: int) -> float:
    """Best wall time of one simulated second, s."""
    reference = Profile.ramp(0.4, 0.9, 0.0, 1000.0)
    simulate_drive(motor, config, reference, 0.0, 0.01)  # compile (or load the cache)
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        simulate_drive(motor, config, reference, 0.0, 1.0)
        best = min(best, time.perf_counter() - start)
    return best


def batch_rate(workers: int, runs: int = 8) -> float:
    """Simulated seconds per wall second for ``runs`` one-second runs."""
    base = load_scenario("load-step").shortened(1.0)
    scenarios = [base.with_drive(seed=k) for k in range(runs)]
    run_scenarios(scenarios[:2], workers=workers)
    start = time.perf_counter()
    run_scenarios(scenarios, workers=workers)
    return runs / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", help="write the figures as JSON")
    args = parser.parse_args()
    figures: dict = {"single_run": [], "batch": {}, "paper_experiment": {}}
    print("one simulated second at 10 kHz, sensorless")
    for name in ("paper-2.2kw", "motulator-2.2kw"):
        motor = load_motor(name)
        for inverter in ("averaged", "switched"):
            seconds = wall_time(motor, DriveConfig(inverter=InverterConfig(model=inverter)),
                                args.repeat)
            figures["single_run"].append({"motor": name, "inverter": inverter,
                                          "wall_ms_per_simulated_s": 1e3 * seconds,
                                          "real_time_factor": 1.0 / seconds})
            print(f"  {name:16s} {inverter:9s} {1e3 * seconds:7.1f} ms per simulated second "
                  f"({1.0 / seconds:5.0f} x real time)")
    for workers in (1, 2):
        rate = batch_rate(workers)
        figures["batch"][f"{workers}_workers_simulated_s_per_wall_s"] = rate
        print(f"batch of 8 runs, {workers} worker(s): {rate:6.1f} simulated s per wall s")
    scenario = load_scenario("paper-startup")
    for q in (scenario.drive.estimator.ekf.process_noise_speed_density, 2500.0):
        run = scenario.with_drive(estimator={"ekf": scenario.drive.estimator.ekf.with_changes(
            process_noise_speed_density=q)})
        metrics = drive_metrics(run_scenario(run), scenario.steady_window)
        figures["paper_experiment"][f"process_noise_speed_density={q}"] = metrics
        print(f"\npaper's experiment, speed process noise {q} (rad/s)^2 per step")
        for key in ("flux_magnitude_ripple_percent", "flux_estimation_error_percent",
                    "speed_error_rms_rpm_steady", "speed_error_max_rpm_startup",
                    "speed_tracking_error_rpm"):
            print(f"  {key:34s} {metrics[key]:9.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
