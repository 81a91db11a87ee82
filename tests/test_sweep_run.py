"""Running sweeps: the table, chunks and workers that do not change it, resume
after a kill, a real Dask cluster, the arm with a payload, figures."""

import dataclasses
import json
import math
import signal
import subprocess
import sys
import time

import pytest

from decoupled.cli import main
from decoupled.compiled.c_build import compiler_available
from decoupled.errors import InputError
from decoupled.sweep.runner import run_sweep
from decoupled.sweep.spec import SweepSpec, check_spec
from decoupled.sweep.table import read_results

# Cheap runs: the paper's LQR and MRAC gains on a heavier joint (slower
# loops: 256 steps are stable), a loose refinement tolerance (these tests
# are about the table, not the accuracy).
FAST = dict(steps=256, tolerance=0.5, max_steps=1024)


def _checked(**kwargs):
    spec = dict(controllers=["lqr", "mrac"],
                parameters={"plant_inertia": "uniform:2:4", "design_inertia": 3.0,
                            "friction_scale": "values:0,1"},
                samples=6, seed=1, **FAST)
    spec.update(kwargs)
    return check_spec(SweepSpec(**spec))


def _rows(folder):
    table = read_results(folder)
    return table.drop_columns(["wall_time"]).to_pylist()


def test_a_sweep_writes_one_row_per_run_with_every_parameter(tmp_path):
    outcome = run_sweep(_checked(), tmp_path / "a", workers=1, progress=False)
    assert outcome.runs == outcome.ran == 2 * 2 * 6
    assert outcome.statuses == {"ok": 24}
    table = read_results(tmp_path / "a")
    assert table.num_rows == 24 and table.column("run").to_pylist() == list(range(24))
    for name in ("plant_inertia", "design_inertia", "friction_scale", "tf", "theta_f",
                 "q_position", "gamma", "ise", "ise_paper", "paper_step", "joule",
                 "max_torque", "steps", "step_error", "wall_time", "status", "reason"):
        assert name in table.column_names, name
    row = table.slice(0, 1).to_pylist()[0]
    assert row["controller"] == "lqr" and row["gamma"] is None and row["q_position"] == 6e5
    assert row["ise_paper"] == pytest.approx(row["ise"] / 1e-5)
    assert (tmp_path / "a" / "spec.yaml").is_file()


def test_chunks_and_workers_do_not_change_the_table(tmp_path):
    checked = _checked()
    run_sweep(checked, tmp_path / "one", workers=1, chunk_size=24, progress=False)
    run_sweep(checked, tmp_path / "many", workers=2, chunk_size=5, progress=False)
    assert _rows(tmp_path / "one") == _rows(tmp_path / "many")


def test_a_folder_holding_a_sweep_is_not_overwritten_and_resume_reruns_nothing(tmp_path):
    checked = _checked()
    run_sweep(checked, tmp_path / "a", workers=1, chunk_size=8, progress=False)
    with pytest.raises(InputError, match="already holds a sweep; pass --resume"):
        run_sweep(checked, tmp_path / "a", workers=1, progress=False)
    again = run_sweep(checked, tmp_path / "a", workers=1, resume=True, progress=False)
    assert again.ran == 0 and again.statuses == {"ok": 24}
    with pytest.raises(InputError, match=r"holds a different sweep \(seed: 1 there, 2 here\); "
                       r"choose another --out$"):
        run_sweep(_checked(seed=2), tmp_path / "a", workers=1, resume=True, progress=False)
    with pytest.raises(InputError, match="chunks of 8 runs"):
        run_sweep(checked, tmp_path / "a", resume=True, chunk_size=3, progress=False)


def test_a_killed_sweep_resumes_to_the_uninterrupted_table(tmp_path):
    argv = [sys.executable, "-m", "decoupled", "sweep", "--controller", "lqr,mrac",
            "--vary", "plant_inertia=uniform:2:4", "--vary", "friction_scale=values:0,1",
            "--design-inertia", "3", "--samples", "6", "--seed", "1", "--steps", "256",
            "--tolerance", "0.5", "--max-steps", "1024", "--workers", "1", "--chunk-size",
            "2", "--no-progress", "--no-figures", "--out", str(tmp_path / "killed")]
    process = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    chunks = tmp_path / "killed" / "chunks"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        if chunks.is_dir() and len(list(chunks.glob("chunk-*.parquet"))) >= 4:
            break
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait()
    done = len(list(chunks.glob("chunk-*.parquet")))
    assert 4 <= done < 12, f"{done} chunks on disk when killed"
    assert not (tmp_path / "killed" / "results.parquet").exists()
    finished = subprocess.run([*argv, "--resume"], capture_output=True, text=True)
    assert finished.returncode == 0, finished.stderr
    assert f"24 runs (24 ok): {24 - 2 * done} ran now in " in finished.stdout
    assert f"{2 * done} were on disk already" in finished.stdout
    run_sweep(_checked(), tmp_path / "whole", workers=1, progress=False)
    assert _rows(tmp_path / "killed") == _rows(tmp_path / "whole")


def test_resume_reruns_a_chunk_file_that_holds_other_runs(tmp_path):
    # A chunk of another layout (e.g. a folder of an earlier version, cut
    # otherwise) can have the right number of rows: its runs must be the chunk's.
    checked = _checked()
    run_sweep(checked, tmp_path / "whole", workers=1, progress=False)
    run_sweep(checked, tmp_path / "cut", workers=1, chunk_size=4, progress=False)
    chunks = tmp_path / "cut" / "chunks"
    (chunks / "chunk-000001.parquet").write_bytes((chunks / "chunk-000004.parquet").read_bytes())
    (tmp_path / "cut" / "results.parquet").unlink()
    outcome = run_sweep(checked, tmp_path / "cut", workers=1, resume=True, progress=False)
    assert outcome.ran == 4
    assert _rows(tmp_path / "cut") == _rows(tmp_path / "whole")


def test_sigterm_stops_a_sweep_with_143_and_resume_finishes_it(tmp_path):
    import pyarrow.parquet as pq

    out = tmp_path / "t"
    argv = [sys.executable, "-m", "decoupled", "sweep", "--controller", "lqr",
            "--vary", "plant_inertia=grid:2:4:40", "--design-inertia", "3", "--steps", "256",
            "--tolerance", "0.5", "--max-steps", "1024", "--workers", "2", "--chunk-size", "2",
            "--no-progress", "--no-figures", "--out", str(out)]
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    chunks = out / "chunks"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        if chunks.is_dir() and any(chunks.glob("chunk-*.parquet")):
            break
        time.sleep(0.02)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 143, err
    assert err == (f"decoupled sweep: terminated; the finished chunks are in {out}: rerun "
                   "with --resume to finish the sweep\n")
    done = sorted(chunks.glob("chunk-*.parquet"))
    assert 1 <= len(done) < 20 and not (out / "results.parquet").exists()
    assert all(pq.read_metadata(path).num_rows == 2 for path in done)  # whole chunks only
    assert not [p for p in out.rglob(".*") if p.is_file()]  # no half-written file
    finished = subprocess.run([*argv, "--resume"], capture_output=True, text=True)
    assert finished.returncode == 0, finished.stderr
    assert finished.stdout.startswith(f"40 runs (40 ok): {40 - 2 * len(done)} ran now in ")


def test_dask_gives_the_local_table(tmp_path):
    from dask.distributed import Client, LocalCluster

    checked = _checked(samples=3)
    run_sweep(checked, tmp_path / "local", workers=1, progress=False)
    with LocalCluster(n_workers=3, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        outcome = run_sweep(checked, tmp_path / "dask", scheduler=cluster.scheduler_address,
                            chunk_size=3, progress=False)
        assert outcome.workers == 3 and client.status == "running"
        # Default chunks are cut for the cluster's workers, not this machine's CPUs.
        many = _checked(samples=30)   # 60 runs a controller
        run_sweep(many, tmp_path / "cut", scheduler=client, progress=False)
        manifest = json.loads((tmp_path / "cut" / "sweep.json").read_text())
        assert manifest["chunk_sizes"] == {"lqr": 20, "mrac": 20}
    assert _rows(tmp_path / "dask") == _rows(tmp_path / "local")


def test_an_unreachable_scheduler_is_an_input_error_before_any_folder(tmp_path):
    with pytest.raises(InputError, match="cannot reach a Dask scheduler"):
        run_sweep(_checked(samples=1), tmp_path / "x" / "y", scheduler="tcp://127.0.0.1:9",
                  progress=False, connect_timeout=0.5)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("existing", [False, True])
def test_a_sweep_stopped_before_its_first_chunk_leaves_the_folder_as_it_was(
        tmp_path, monkeypatch, existing):
    from decoupled.sweep import runner

    out = tmp_path / "a" / "b"
    if existing:
        out.mkdir(parents=True)
        (out / "notes.txt").write_text("mine")

    def interrupted(task):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "execute_chunk", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(_checked(samples=1), out, workers=1, progress=False)
    if existing:
        assert [p.name for p in (tmp_path / "a").rglob("*")] == ["b", "notes.txt"]
    else:
        assert not (tmp_path / "a").exists()


def test_a_failure_after_the_first_chunk_keeps_the_chunks(tmp_path, monkeypatch):
    from decoupled.sweep import runner

    calls = []

    def second_fails(task):
        calls.append(task)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return runner_execute(task)

    runner_execute = runner.execute_chunk
    monkeypatch.setattr(runner, "execute_chunk", second_fails)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(_checked(samples=1), tmp_path / "a", workers=1, chunk_size=2,
                  progress=False)
    assert [p.name for p in (tmp_path / "a" / "chunks").iterdir()] == ["chunk-000000.parquet"]
    assert (tmp_path / "a" / "sweep.json").is_file()


@pytest.mark.parametrize("runs, ran, workers, expected", [
    (20, 20, 2, "20 runs (20 ok) in 2.0 s on 2 workers (10 runs/s) -> DIR/results.parquet"),
    (1, 1, 1, "1 run (1 ok) in 2.0 s on 1 worker (0.5 runs/s) -> DIR/results.parquet"),
    (20, 2, 1, "20 runs (20 ok): 2 ran now in 2.0 s on 1 worker (1 run/s), 18 were on disk "
     "already -> DIR/results.parquet"),
    (20, 19, 1, "20 runs (20 ok): 19 ran now in 2.0 s on 1 worker (9.5 runs/s), 1 was on "
     "disk already -> DIR/results.parquet"),
    (20, 0, 0, "nothing left to run: 20 runs (20 ok) already in DIR -> DIR/results.parquet"),
])
def test_the_summary_line(runs, ran, workers, expected):
    from pathlib import Path

    from decoupled.commands.sweep import summary
    from decoupled.sweep.runner import SweepOutcome

    outcome = SweepOutcome(folder=Path("DIR"), runs=runs, ran=ran, statuses={"ok": runs},
                           wall_time=2.0, workers=workers)
    assert summary(outcome, scheduler=False) == expected


def test_engine_simulate_keeps_to_the_wall_time_budget(tmp_path):
    checked = check_spec(SweepSpec(controllers=["lqr"], engine="simulate",
                                   max_wall_time=1e-6, parameters={"plant_inertia": 3.0}))
    run_sweep(checked, tmp_path / "w", workers=1, progress=False)
    (row,) = read_results(tmp_path / "w").to_pylist()
    assert row["status"] == "failed" and "--max-wall-time" in row["reason"]


def test_invalid_runs_are_rows_with_their_reason(tmp_path):
    # ν must exceed μ: the draws below ν = 1500 are refused by the controller.
    checked = check_spec(SweepSpec(controllers=["twisting"],
                                   parameters={"mu": "values:1000,2000", "plant_inertia": 3.0},
                                   steps=1024, tolerance=0.5, max_steps=2048))
    run_sweep(checked, tmp_path / "t", workers=1, progress=False)
    rows = read_results(tmp_path / "t").to_pylist()
    assert [r["status"] for r in rows] == ["ok", "invalid"]
    assert "nu > mu" in rows[1]["reason"] and rows[1]["ise"] is None
    assert rows[1]["mu"] == 2000.0


def test_the_arm_with_a_payload(tmp_path):
    checked = check_spec(SweepSpec(loop="arm", controllers=["lqr"],
                                   parameters={"model": "2r_decoupled",
                                               "payload_mass": "values:0,0.5",
                                               "payload_x": 0.3}))
    run_sweep(checked, tmp_path / "arm", workers=1, progress=False)
    rows = read_results(tmp_path / "arm").to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok"]
    unloaded, loaded = rows
    assert unloaded["ise"] == pytest.approx(unloaded["ise_1"] + unloaded["ise_2"])
    assert loaded["max_torque_2"] > unloaded["max_torque_2"]  # the payload weighs on joint 2
    assert loaded["ise_2"] > 2 * unloaded["ise_2"]
    assert unloaded["engine"] == "arm" and unloaded["payload_mass"] == 0.0
    assert unloaded["warnings"] is None


def test_a_coupled_arm_run_says_so(tmp_path):
    checked = check_spec(SweepSpec(loop="arm", controllers=["lqr"], allow_coupled=True,
                                   robot="kr16", parameters={"model": "2r_coupled"}))
    run_sweep(checked, tmp_path / "arm", workers=1, progress=False)
    (row,) = read_results(tmp_path / "arm").to_pylist()
    assert row["status"] == "ok"
    assert row["warnings"].startswith("the model is not dynamically decoupled")


def test_figures_from_the_command(tmp_path, capsys):
    status = main(["sweep", "--controller", "lqr,mrac", "--vary", "plant_inertia=grid:2:4:3",
                   "--vary", "tf=values:0.8,1", "--design-inertia", "3", "--steps", "256",
                   "--tolerance", "0.5", "--max-steps", "1024", "--workers", "1",
                   "--no-progress", "--out", str(tmp_path / "f")])
    out = capsys.readouterr().out
    assert status == 0 and "12 runs (12 ok)" in out
    figures = sorted(p.name for p in (tmp_path / "f" / "figures").iterdir())
    assert figures == ["heatmap_plant_inertia_tf.png", "robustness_plant_inertia.png",
                       "robustness_tf.png"]


def test_a_figure_that_fails_is_closed():
    import matplotlib.pyplot as plt
    import pyarrow as pa

    from decoupled.sweep import figures

    table = pa.table({"controller": ["lqr", "lqr"], "status": ["ok", "ok"],
                      "x": [1.0, 2.0]})  # no metric columns: fails after the figure is made
    with pytest.raises(KeyError, match="ise"):
        figures.robustness_curves(table, "x", "unused.png")
    assert plt.get_fignums() == []


def test_a_controller_that_refuses_every_run_is_refused_up_front(tmp_path, capsys):
    """A fixed value the controller cannot take makes every run invalid: said
    at once, nothing written; among valid runs a refused one stays a row."""
    from decoupled.cli import main

    out = tmp_path / "all"
    assert main(["sweep", "--controller", "twisting", "--set", "nu=500", "--vary",
                 "plant_inertia=grid:0.3:0.5:3", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and not out.exists()
    assert "twisting: all 3 of its runs are refused: twisting needs nu > mu" in err
    mixed = tmp_path / "mixed"
    assert main(["sweep", "--controller", "twisting", "--vary", "nu=values:500,2000",
                 "--out", str(mixed), "--no-progress"]) == 0
    from decoupled.sweep import read_results

    statuses = sorted(read_results(mixed).column("status").to_pylist())
    assert statuses == ["invalid", "ok"]


def test_the_payload_study_draws_a_line_per_value_of_another_varied_parameter(monkeypatch):
    import matplotlib.pyplot as plt
    import numpy as np
    import pyarrow as pa

    from decoupled.sweep import figures

    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, path: drawn.append(fig))
    payloads, frictions = [0.0, 8.0, 16.0], [0.0, 1.0]
    rows = [(m, f) for f in frictions for m in payloads]
    table = pa.table({"model": ["arm"] * 6, "controller": ["lqr"] * 6, "status": ["ok"] * 6,
                      "payload_mass": [m for m, _ in rows],
                      "friction_scale": [f for _, f in rows],
                      "ise_1": [1.0 + m + 100 * f for m, f in rows],
                      "max_torque_1": [2.0 + m + 100 * f for m, f in rows]})
    figures.payload_study(table, "unused.png", others=["friction_scale"])
    _, ax_torque = drawn[0].axes
    lines = ax_torque.get_lines()
    assert sorted(line.get_label() for line in lines) == [
        "arm, lqr, friction × the paper's 2R = 0", "arm, lqr, friction × the paper's 2R = 1"]
    for line in lines:   # each its own friction value, in payload order: no zigzag
        assert list(line.get_xdata()) == payloads
        assert np.ptp(np.asarray(line.get_ydata()) - np.asarray(payloads)) == 0
    plt.close("all")


@pytest.mark.parametrize("native", [
    pytest.param(True, marks=pytest.mark.skipif(not compiler_available(),
                                                reason="no C compiler for the native engine")),
    False])
def test_the_default_engine_is_native_simulate_where_a_compiler_is_found(
        tmp_path, capsys, monkeypatch, native):
    from decoupled.cli import main
    from decoupled.compiled import c_build

    monkeypatch.setattr(c_build, "compiler_available", lambda: native)
    status = main(["sweep", "--controller", "twisting", "--vary",
                   "plant_inertia=grid:0.3:0.5:2", "--out", str(tmp_path / "s"),
                   "--no-progress", "--no-figures", "--workers", "1"])
    out = capsys.readouterr().out
    engine = "simulate" if native else "batched"
    assert status == 0 and "2 runs (2 ok) in " in out and f", engine {engine}) -> " in out
    rows = _rows(tmp_path / "s")
    assert {r["engine"] for r in rows} == {engine}
    if native:
        assert {r["simulation_engine"] for r in rows} == {"native"}


@pytest.mark.skipif(not compiler_available(), reason="no C compiler for the native engine")
def test_engine_auto_runs_each_controller_on_its_own_engine_and_resumes(tmp_path, capsys):
    from decoupled.cli import main
    from decoupled.sweep.spec import BATCHED_FROM

    n = 2 * BATCHED_FROM["lqr"]   # two batches of lqr runs on 2 workers
    assert BATCHED_FROM["lqr"] <= n < BATCHED_FROM["twisting"]
    argv = ["sweep", "--controller", "lqr,twisting", "--vary", "plant_inertia=uniform:0.3:0.7",
            "--samples", str(n), "--out", str(tmp_path / "s"), "--no-progress",
            "--no-figures", "--workers", "2"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert f"{2 * n} runs ({2 * n} ok) in " in out and ", lqr batched, twisting simulate) -> " \
        in out, out
    rows = _rows(tmp_path / "s")
    assert {(r["controller"], r["engine"]) for r in rows} == {("lqr", "batched"),
                                                             ("twisting", "simulate")}
    assert all(r["step_error"] < 2e-4 for r in rows if r["controller"] == "lqr")
    # Each controller's own chunks: the batches, then small chunks of simulate() runs.
    manifest = json.loads((tmp_path / "s" / "sweep.json").read_text())
    small = math.ceil(n / 8)   # about four chunks per worker
    assert manifest["chunk_size"] is None
    assert manifest["chunk_sizes"] == {"lqr": n // 2, "twisting": small}
    chunks = sorted((tmp_path / "s" / "chunks").glob("chunk-*.parquet"))
    assert len(chunks) == 2 + math.ceil(n / small)
    chunks[0].unlink()    # an lqr batch
    chunks[-1].unlink()   # the last twisting runs
    assert main([*argv, "--resume"]) == 0
    assert f"{n // 2 + n - (len(chunks) - 3) * small} ran now" in capsys.readouterr().out
    assert repr(_rows(tmp_path / "s")) == repr(rows)   # simulate()'s step_error is NaN


@pytest.mark.skipif(not compiler_available(), reason="no C compiler for the native engine")
@pytest.mark.parametrize("chunk_size, engine", [(49, "simulate"), (50, "batched")])
def test_engine_auto_weighs_the_runs_a_chunk_holds(tmp_path, chunk_size, engine):
    from decoupled.sweep.spec import BATCHED_FROM

    assert BATCHED_FROM["lqr"] == 50
    checked = check_spec(SweepSpec(controllers=["lqr"], samples=100,
                                   parameters={"plant_inertia": "uniform:0.3:0.7"}))
    assert checked.engines == (("lqr", "batched"),)   # chunks of up to 1024
    outcome = run_sweep(checked, tmp_path / "s", workers=1, chunk_size=chunk_size,
                        progress=False)
    assert outcome.engines == (("lqr", engine),)
    assert {r["engine"] for r in _rows(tmp_path / "s")} == {engine}


def test_a_joint_sweeps_chunks_hold_one_controller_each_sized_for_its_engine():
    from decoupled.sweep.design import SweepDesign
    from decoupled.sweep.runner import chunk_bounds, chunk_sizes

    checked = check_spec(SweepSpec(controllers=["lqr", "twisting", "mrac"], samples=40,
                                   parameters={"plant_inertia": "uniform:0.3:0.7"}))
    checked = dataclasses.replace(checked, engines=(("lqr", "batched"), ("twisting", "simulate"),
                                                    ("mrac", "batched")))
    design = SweepDesign(checked)
    # Batched: one chunk a worker (at least 16 runs); simulate(): about four a worker.
    assert chunk_sizes(checked, design, 2) == {"lqr": 20, "twisting": 5, "mrac": 20}
    assert chunk_sizes(checked, design, 2, chunk_size=7) == dict.fromkeys(
        ("lqr", "twisting", "mrac"), 7)
    assert chunk_bounds(design, 50) == [(0, 0, 50), (1, 50, 100), (2, 100, 120)]  # the arm's
    assert chunk_bounds(design, sizes={"lqr": 30, "twisting": 15, "mrac": 40}) == [
        (0, 0, 30), (1, 30, 40), (2, 40, 55), (3, 55, 70), (4, 70, 80), (5, 80, 120)]


def test_a_resume_with_another_controller_is_refused_naming_it(tmp_path):
    spec = SweepSpec(controllers=["lqr"], parameters={"plant_inertia": "values:0.3,0.5"})
    run_sweep(check_spec(spec), tmp_path / "a", workers=1, progress=False)
    more = dataclasses.replace(spec, controllers=["lqr", "mrac"])
    with pytest.raises(InputError, match=r"holds a different sweep \(controllers: "
                       r'\["lqr"\] there, \["lqr", "mrac"\] here'):
        run_sweep(check_spec(more), tmp_path / "a", workers=1, resume=True, progress=False)


@pytest.mark.parametrize("sizes", [
    {"chunk_size": 0}, {"chunk_size": None, "chunk_sizes": {"lqr": 0}},
    {"chunk_size": None, "chunk_sizes": "x"}, {"chunk_size": None}])
def test_a_manifest_without_valid_chunk_sizes_is_refused(tmp_path, sizes):
    spec = check_spec(SweepSpec(controllers=["lqr"],
                                parameters={"plant_inertia": "values:0.3,0.5"}))
    run_sweep(spec, tmp_path / "a", workers=1, progress=False)
    path = tmp_path / "a" / "sweep.json"
    manifest = json.loads(path.read_text())
    manifest.pop("chunk_sizes")
    path.write_text(json.dumps({**manifest, **sizes}))
    with pytest.raises(InputError, match=r"sweep.json: no valid chunk_size"):
        run_sweep(spec, tmp_path / "a", workers=1, resume=True, progress=False)
