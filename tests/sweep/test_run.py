"""Running studies: the table, resume after an interruption, output checks, the CLI."""

import json
import math
from collections import Counter

import numpy as np
import pyarrow.parquet as pq
import pytest
from study_data import STUDY, write_study

from imekf.cli.main import main
from imekf.cli.progress import RunProgress
from imekf.errors import ImekfError, InputDataError
from imekf.simulation.drive import simulate_drive
from imekf.sweep import load_study, run_study, sweep
from imekf.sweep.execute import chunk_runs


class Interrupt(Exception):
    pass


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny study run in one go, in memory, on one thread."""
    path = write_study(tmp_path_factory.mktemp("ref"))
    return load_study(path), run_study(load_study(path), workers=1).table


def test_table_has_every_input_and_metric(reference):
    study, table = reference
    assert table.num_rows == study.size
    assert table.column_names == ["run", "draw", "estimator.Rr", "estimator.Lm", "seed",
                                  "status", "message", "speed_error_rms_rpm_steady",
                                  "flux_estimation_error_percent"]
    assert table.column("run").to_pylist() == list(range(study.size))
    assert set(table.column("status").to_pylist()) <= {"ok", "failed", "diverged", "error"}
    rows = table.to_pylist()
    assert all(r["status"] != "ok" or r["speed_error_rms_rpm_steady"] >= 0 for r in rows)
    # an honest metric: Rr errors of +-20 % give a larger steady speed error than none
    by_rr = {}
    for r in rows:
        by_rr.setdefault(r["estimator.Rr"], []).append(abs(r["speed_error_rms_rpm_steady"]))
    assert max(by_rr[-20.0]) > min(by_rr[0.0]) and max(by_rr[20.0]) > min(by_rr[0.0])


def direct_row(study, values):
    """One run of the tiny study made by hand: the drive's model detuned against the plant
    as the study documents it (R_r, L_m by their percent, the leakages kept), the run's
    seed, and the two metrics computed here from the run's traces."""
    scenario = study.scenario
    plant = scenario.plant_motor
    lm = plant.magnetizing_inductance * (1 + values["estimator.Lm"] / 100)
    model = scenario.motor.with_changes(
        rotor_resistance=plant.rotor_resistance * (1 + values["estimator.Rr"] / 100),
        magnetizing_inductance=lm,
        stator_inductance=plant.stator_inductance - plant.magnetizing_inductance + lm,
        rotor_inductance=plant.rotor_inductance - plant.magnetizing_inductance + lm)
    drive = scenario.drive.with_changes(seed=values["seed"]).resolve(model)
    r = simulate_drive(plant, drive, scenario.speed_reference, scenario.load_torque,
                       scenario.duration, model_motor=model, raise_on_divergence=False)
    steady = slice(len(r.time) - round(scenario.steady_window / drive.sample_period), None)
    error = r.estimated_speed_rpm[steady] - r.speed_rpm[steady]
    flux_error = r.estimated_flux[steady] - r.rotor_flux[steady]
    true_flux = np.hypot(r.rotor_flux[steady, 0], r.rotor_flux[steady, 1])
    tracking = np.mean(r.speed_rpm[steady] - r.speed_reference_rpm[steady])
    tol = 0.05 * plant.rated.speed
    return {
        "speed_error_rms_rpm_steady": math.sqrt(np.mean(error**2)),
        "flux_estimation_error_percent": 100 * math.sqrt(np.mean(np.sum(flux_error**2, 1)))
        / np.mean(true_flux),
        "status": "ok" if abs(tracking) <= tol and abs(np.mean(error)) <= tol else "failed",
    }


def test_rows_hold_the_values_of_the_runs_made_by_hand(tiny_study):
    """Runs 0 (failed), 7 and 11 (ok) of the tiny study, run here as one chunk, against
    the same runs made by hand."""
    from imekf.sweep.runs import chunk_task, run_chunk

    study = load_study(tiny_study)
    values = [study.runs()[k] for k in (0, 7, 11)]
    rows, _ = run_chunk(chunk_task(study, values))
    for row, v in zip(rows, values, strict=True):
        assert {k: row[k] for k in v} == v
        expected = direct_row(study, v)
        assert row["status"] == expected["status"]
        assert (row["message"] == "") == (row["status"] == "ok")
        assert row["status"] == "ok" or row["message"].startswith("lost control")
        for metric in study.metrics:
            assert row[metric] == pytest.approx(expected[metric], rel=1e-9), metric
    assert [r["status"] for r in rows] == ["failed", "ok", "ok"]


def test_refused_and_flying_runs_give_their_rows(reference):
    """A run whose inputs the drive refuses is an error row with the reason and NaN
    metrics; a run from a turning plant (flying start) runs and keeps its metrics."""
    import dataclasses

    from imekf.scenarios.scenario_file import load_scenario
    from imekf.sweep.runs import ChunkTask, run_chunk

    study, _ = reference
    metrics = ("speed_error_rms_rpm_steady", "steady_speed_rpm")
    bad = {"run": 0, "draw": 0, "drive.sensing.current_noise": -1.0}
    (row,), _ = run_chunk(ChunkTask(study.scenario, None, metrics, 72.0, (bad,)))
    assert row["status"] == "error" and "current_noise" in row["message"]
    assert all(math.isnan(row[m]) for m in metrics)
    flying = load_scenario("flying-start")
    flying = dataclasses.replace(flying.shortened(0.6), steady_window=0.1)
    assert flying.plant_initial_speed_rpm
    (row,), _ = run_chunk(ChunkTask(flying, None, metrics, 1e6, ({"run": 0, "draw": 0},)))
    assert row["status"] == "ok" and all(math.isfinite(row[m]) for m in metrics)


def test_threads_and_processes_give_the_same_rows(reference, tmp_path):
    study, table = reference
    assert sweep(study, workers=2, mode="threads").equals(table)
    assert sweep(study, workers=2, mode="processes", chunk=6).equals(table)


def test_resume_after_an_interruption_loses_and_repeats_nothing(reference, tmp_path):
    study, table = reference
    out = tmp_path / "out"
    calls = []

    def stop_after_three_chunks(done, total, failures):
        calls.append(done)
        if len(calls) == 4:
            raise Interrupt

    with pytest.raises(Interrupt):
        run_study(study, out, workers=2, chunk=2, progress=stop_after_three_chunks)
    parts = sorted((out / "parts").glob("runs-*.parquet"))
    assert 0 < len(parts) < 6
    kept = pq.read_table(out / "results.parquet")
    assert 0 < kept.num_rows < study.size
    with pytest.raises(InputDataError, match="use --resume"):
        run_study(study, out, workers=2)
    seen = []
    outcome = run_study(study, out, resume=True, workers=2,
                        progress=lambda d, t, f: seen.append((d, t)))
    assert outcome.ran == study.size - kept.num_rows
    assert seen[0] == (kept.num_rows, study.size) and seen[-1] == (study.size, study.size)
    final = pq.read_table(out / "results.parquet")
    assert final.column("run").to_pylist() == list(range(study.size))
    assert final.equals(table.replace_schema_metadata(final.schema.metadata))
    assert outcome.table.equals(final)


def test_limit_then_resume_completes_the_study(reference, tmp_path):
    study, table = reference
    out = tmp_path / "out"
    first = run_study(study, out, limit=5, workers=1)
    assert first.table.column("run").to_pylist() == [0, 1, 2, 3, 4]
    rest = run_study(study, out, resume=True, workers=2)
    assert rest.ran == study.size - 5
    assert rest.table.equals(table.replace_schema_metadata(rest.table.schema.metadata))


def test_another_study_is_never_mixed_in(reference, tmp_path):
    study, _ = reference
    out = tmp_path / "out"
    run_study(study, out, limit=2, workers=1)
    other = load_study(write_study(tmp_path, STUDY.replace("seed = 7", "seed = 9")))
    with pytest.raises(InputDataError, match="another study"):
        run_study(other, out, resume=True)
    assert sorted(p.name for p in (out / "parts").iterdir()) == ["runs-0000000-0000000.parquet",
                                                                  "runs-0000001-0000001.parquet"]


def test_chunks_are_sized_by_work_and_balance(reference):
    study, _ = reference
    assert chunk_runs(study, 12, 2) == 2  # balance: 4 chunks per worker at least
    detuning = load_study("detuning-rr-lm")  # 3-s runs: about 13 per chunk
    assert chunk_runs(detuning, 10_000, 2) == round(400_000 / 30_000)


def test_progress_shows_runs_failures_and_time_left(monkeypatch):
    from imekf.cli import progress

    now = [100.0]
    monkeypatch.setattr(progress.time, "perf_counter", lambda: now[0])

    class Sink:
        text = ""

        def write(self, s):
            self.text += s

        def flush(self):
            pass

    sink = Sink()
    bar = RunProgress("sweep", stream=sink)
    now[0] += 2.5  # a log gets lines once the quiet time (2 s) has passed
    bar(0, 10, 0)
    now[0] += 2.5
    bar(5, 10, 1)
    bar(10, 10, 1)
    lines = sink.text.splitlines()
    assert "0/10 runs, 0 failed" in lines[0] and "time left unknown" in lines[0]
    assert "5/10 runs, 1 failed" in lines[1] and "left" in lines[1]
    assert lines[2].endswith("done")


def test_cli_writes_table_figures_and_summary(tiny_study, tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["sweep", str(tiny_study), "--out", str(out), "--limit", "6",
                 "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "finished 6/12 runs" in text and "--resume" in text
    assert pq.read_table(out / "results.parquet").num_rows == 6
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs_finished"] == 6 and summary["session"]["runs"] == 6
    # the summary's numbers are NumPy's over the table's rows
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert summary["status_counts"] == dict(Counter(r["status"] for r in rows))
    for metric in ("speed_error_rms_rpm_steady", "flux_estimation_error_percent"):
        v = np.array([r[metric] for r in rows])
        assert summary["metrics"][metric] == {
            "runs": 6, "median": pytest.approx(float(np.median(v)), rel=1e-12),
            "p05": pytest.approx(float(np.percentile(v, 5)), rel=1e-12),
            "p95": pytest.approx(float(np.percentile(v, 95)), rel=1e-12)}
        assert summary["metrics"][metric]["p05"] < summary["metrics"][metric]["p95"]
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == ["flux_estimation_error_percent.png", "speed_error_rms_rpm_steady.png",
                       "stability.png"]
    assert main(["sweep", str(tiny_study), "--out", str(out), "--resume", "--no-progress",
                 "--no-figures"]) == 0
    assert pq.read_table(out / "results.parquet").num_rows == 12


def test_cli_lists_the_shipped_studies(capsys):
    assert main(["sweep", "--list"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("detuning-rr-lm ") and "noise-monte-carlo " in text


@pytest.mark.parametrize("bad", [
    ('"estimator.Lm" = [-10.0, 10.0]', '"estimator.Foo" = [1.0]'),
    ("count = 2", "count = -1"),
    ('"estimator.Lm" = [-10.0, 10.0]', '"estimator.Lm" = []'),
    ('metrics = ["speed_error_rms_rpm_steady", "flux_estimation_error_percent"]',
     'metrics = ["nope"]'),
    ('"estimator.Lm" = [-10.0, 10.0]', '"estimator.Ls" = [-20.0]'),
])
def test_cli_bad_study_exit_2_and_nothing_written(tmp_path, capsys, bad):
    path = write_study(tmp_path, STUDY.replace(*bad))
    out = tmp_path / "never"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and str(path) in err
    assert not out.exists()


def test_cli_refuses_a_foreign_folder(tiny_study, tmp_path, capsys):
    out = tmp_path / "busy"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    assert main(["sweep", str(tiny_study), "--out", str(out)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["mine.txt"]


def test_a_run_off_its_speed_is_reported_as_failed(tmp_path):
    text = STUDY.replace('name = "tiny"', 'name = "tiny"\nfailure_speed_error_rpm = 1e-6')
    study = load_study(write_study(tmp_path, text))
    rows = sweep(study, limit=3, workers=1).to_pylist()
    assert [r["status"] for r in rows] == ["failed"] * 3
    assert all(r["message"].startswith("lost control: steady speed") for r in rows)
    assert all(r["speed_error_rms_rpm_steady"] > 0 for r in rows)  # metrics are kept


def test_an_unreachable_scheduler_is_named_and_nothing_written(tiny_study, tmp_path, capsys,
                                                               monkeypatch):
    import socket

    from imekf.sweep import execute

    monkeypatch.setattr(execute, "CONNECT_TIMEOUT", 2.0)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "never"
    code = main(["sweep", str(tiny_study), "--out", str(out), "--no-progress",
                 "--scheduler", f"tcp://127.0.0.1:{port}"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: scheduler tcp://127.0.0.1:{port}: cannot connect")
    assert not out.exists()


OPERATING = """
[study]
name = "operating"
description = "estimator x load x noise"
scenario = "base.toml"
metrics = ["speed_error_rms_rpm_steady", "steady_speed_rpm"]
main_axes = ["load", "noise"]

[axes]
estimator = ["ekf", "mras"]
load = [0.0, 0.5]
noise = [0.0, 0.05]
"""


def test_estimator_load_and_noise_axes_reach_the_drive(tmp_path):
    study = load_study(write_study(tmp_path, OPERATING))
    rows = sweep(study, workers=2).to_pylist()
    assert len(rows) == 8 and {r["estimator"] for r in rows} == {"ekf", "mras"}
    by = {(r["estimator"], r["load"], r["noise"]): r for r in rows}
    # the EKF: more sensor noise, larger speed-estimate error
    for load in (0.0, 0.5):
        assert by[("ekf", load, 0.05)]["speed_error_rms_rpm_steady"] > \
            by[("ekf", load, 0.0)]["speed_error_rms_rpm_steady"]
    # every axis changed the run
    assert len({r["speed_error_rms_rpm_steady"] for r in rows}) == 8
    # the load step at 0.45 s pulls the speed down in the final window
    assert by[("ekf", 0.5, 0.0)]["steady_speed_rpm"] < \
        by[("ekf", 0.0, 0.0)]["steady_speed_rpm"] - 10.0
    text = OPERATING.replace('estimator = ["ekf", "mras"]', 'estimator = ["ekf", "kalman"]')
    with pytest.raises(ImekfError, match="kalman"):
        load_study(write_study(tmp_path, text))


def test_ctrl_c_keeps_the_finished_chunks_and_says_how_to_resume(tiny_study, tmp_path, capsys,
                                                                  monkeypatch):
    from imekf.sweep import execute

    calls = []
    real = execute.run_chunk

    def interrupted(task):
        calls.append(task)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(task)

    monkeypatch.setattr(execute, "run_chunk", interrupted)
    out = tmp_path / "out"
    code = main(["sweep", str(tiny_study), "--out", str(out), "--workers", "1", "--chunk", "2",
                 "--no-progress"])
    assert code == 130
    captured = capsys.readouterr()
    assert captured.err == ("error: interrupted; temporary files removed, earlier outputs "
                            "unchanged\n")  # the one line; how to go on is on stdout
    assert "interrupted: 2 finished runs kept" in captured.out and "--resume" in captured.out
    assert pq.read_table(out / "results.parquet").column("run").to_pylist() == [0, 1]
    monkeypatch.setattr(execute, "run_chunk", real)
    assert main(["sweep", str(tiny_study), "--out", str(out), "--resume", "--no-progress",
                 "--no-figures"]) == 0
    assert pq.read_table(out / "results.parquet").column("run").to_pylist() == list(range(12))


def test_chunk_sizes_at_their_floors():
    """One run a chunk at least, whatever the balance or the length of a run."""
    from types import SimpleNamespace

    long_runs = SimpleNamespace(steps_per_run=10**6)  # more than a chunk's 400,000 steps
    assert chunk_runs(long_runs, 100, 1) == 1
    short = SimpleNamespace(steps_per_run=1000)  # 400 runs of work a chunk
    assert chunk_runs(short, 3, 2) == 1  # 3 runs over 2 workers x 4 chunks
    assert chunk_runs(short, 12, 1) == 3  # one worker: 4 chunks of 3
    assert chunk_runs(short, 12, 0) == 3  # no worker counted: as one
    assert chunk_runs(short, 10_000, 2) == 400


def test_a_diverging_drive_is_a_diverged_row(reference):
    """The drive's filter blown up (a speed process noise of 1e300): the run stops, the row
    says diverged with the drive's message and has no metrics."""
    from imekf.sweep.runs import ChunkTask, run_chunk

    study, _ = reference
    metrics = ("speed_error_rms_rpm_steady", "steady_speed_rpm")
    values = {"run": 0, "draw": 0, "ekf.process_noise_speed_density": 1e300}
    (row,), _ = run_chunk(ChunkTask(study.scenario, None, metrics, 72.0, (values,)))
    assert row["status"] == "diverged" and row["message"]
    assert all(math.isnan(row[m]) for m in metrics)
