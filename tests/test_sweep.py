"""Parameter studies: evaluation rows, sweeps on a dask cluster, faults, resume, the CLI."""

from __future__ import annotations

import argparse
import csv
import functools
import math
import os
import pickle
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from skfem_reissner.apps.study import curve_summaries, evaluate
from skfem_reissner.apps.sweep import (
    WORKER_ENV,
    add_sweep_arguments,
    latin_hypercube,
    local_cluster,
    read_results,
    sweep,
    sweep_main,
)
from skfem_reissner.scene import SceneError, load_scene

try:
    import cloudpickle
    import distributed  # noqa: F401

    HAVE_DASK = True
    # the callables below travel to the workers by value (this module is not importable there)
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
except ImportError:
    HAVE_DASK = False

needs_dask = pytest.mark.skipif(not HAVE_DASK, reason="dask.distributed is not installed")

ROOT = Path(__file__).resolve().parent.parent

CANTILEVER = """
[solver]
steps = 2

[output]
vtk = false

[sections.s]
kind = "stiffness"
EA = 1e4
GA2 = 1e9
GA3 = 1e9
GJ = 1.0
EI2 = 1.0
EI3 = 1.0

[[layers]]
name = "rod"
section = "s"
line = { start = [0, 0, 0], end = [1, 0, 0], nelems = 4 }

[[supports]]
layer = "rod"
at = "start"
type = "clamp"

[[supports]]
layer = "rod"
at = "end"
type = "prescribe"
displacement = ["free", 0.001, "free"]
"""


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "cantilever.toml"
    path.write_text(CANTILEVER)
    return path


@pytest.fixture(scope="module")
def client():
    import dask
    from distributed import Client

    # dask does not reschedule the runs of a lost worker here (its default does, 3 times):
    # sweep's own retries take them up
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = local_cluster(2)
        c = Client(cluster)
    # one numba thread per worker, set before the worker imported numba; no profiler;
    # no compile helper (the workers use every core)
    assert {c.submit(numba_threads, pure=False, workers=[w]).result()
            for w in c.scheduler_info()["workers"]} == {(1, False, False)}
    yield c
    c.close()
    cluster.close()


def numba_threads():
    """numba's threads in a run on a worker, whether the worker profiles, and whether
    a first compilation there would start the compile helper."""
    import dask
    import numba

    from skfem_reissner import _precompile
    from skfem_reissner.apps.study import evaluate_on_one_thread

    row = evaluate_on_one_thread(lambda: {"n": numba.get_num_threads()}, {}).row
    return row["n"], dask.config.get("distributed.worker.profile.enabled"), _precompile.enabled()


def records(table):
    return table.to_dict("records") if hasattr(table, "to_dict") else table


def counting(log: str, **params):
    """A callable scene that notes every evaluation (its pid) in a file."""
    with open(log, "a") as fh:
        fh.write(f"{os.getpid()}\n")
    x = params["x"]
    return {"y": 2.0 * x, "pid": os.getpid()}


def slow(log: str, **params):
    with open(log, "a") as fh:
        fh.write(f"{os.getpid()}\n")
    time.sleep(0.5)
    return {"y": params["x"] + 1.0}


def dies(**params):
    if params["x"] < 0:
        os.kill(os.getpid(), signal.SIGKILL)
    return {"y": params["x"]}


# -- evaluation and parameter sets (no cluster) --------------------------------

def test_curve_summaries_integrate_a_snap_back_with_its_sign():
    # up to (2, 4), back to (1, 3): the returning branch takes its area off
    s = curve_summaries([0.0, 1.0, 2.0, 1.0], [0.0, 2.0, 4.0, 3.0])
    assert s["peak_force"] == 4.0 and s["displacement_at_peak"] == 2.0
    assert s["initial_stiffness"] == 2.0
    assert s["work"] == pytest.approx(1.0 + 3.0 - 3.5)
    # a first segment that does not move is passed over for the stiffness
    assert curve_summaries([0.0, 0.0, 0.5], [0.0, 1.0, 2.0])["initial_stiffness"] == 2.0


def test_evaluate_a_file_gives_the_beam_stiffness_and_the_reactions(scene_file):
    ev = evaluate(scene_file, {"sections.s.EI3": 2.0})
    row = ev.row
    assert list(row)[:6] == ["sections.s.EI3", "status", "message", "load_steps",
                             "newton_iterations", "wall_time"]
    assert row["status"] == "converged" and row["message"] == "" and row["load_steps"] == 2
    # 3 EI / L^3 = 6 (four elements, within 2 %)
    assert row["initial_stiffness"] == pytest.approx(6.0, rel=0.02)
    assert row["peak_force"] == pytest.approx(row["initial_stiffness"] * 1e-3, rel=1e-3)
    assert row["work"] == pytest.approx(0.5 * row["peak_force"] * 1e-3, rel=1e-3)
    assert row["largest_displacement"] == pytest.approx(1e-3, rel=1e-6)
    # the clamp holds the prescribed force and the moment F L
    assert row["reaction_rod@0_F2"] == pytest.approx(-row["peak_force"], rel=1e-9)
    assert abs(row["reaction_rod@0_M3"]) == pytest.approx(row["peak_force"], rel=1e-3)
    assert row["reaction_rod@4_F2"] == pytest.approx(row["peak_force"], rel=1e-9)
    u, f = ev.curve
    assert u.tolist() == pytest.approx([0.0, 5e-4, 1e-3])
    assert f[-1] == row["peak_force"]
    again = pickle.loads(pickle.dumps(ev))
    assert again.row == row and np.array_equal(again.curve[1], f)


def test_evaluate_bad_values_and_failed_runs_are_rows(scene_file):
    bad = evaluate(scene_file, {"sections.s.EI3": "stiff"})
    with pytest.raises(SceneError) as err:
        load_scene(scene_file, ['sections.s.EI3="stiff"'])
    assert bad.row["status"] == "failed" and bad.row["message"] == str(err.value)
    assert bad.curve is None and "peak_force" not in bad.row
    # a run that stops: one Newton iteration cannot follow the beam
    stop = evaluate(scene_file, {"solver.max_iterations": 1, "solver.max_steps": 2,
                                 "supports.1.displacement": ["free", 0.5, "free"]})
    assert stop.row["status"] == "failed" and stop.row["message"]


def test_evaluate_a_callable_and_keep_outputs(scene_file, tmp_path):
    ok = evaluate(lambda x: {"y": x * x}, {"x": 3.0})
    assert ok.row["x"] == 3.0 and ok.row["status"] == "converged" and ok.row["y"] == 9.0
    err = evaluate(lambda x: {"y": 1.0 / x}, {"x": 0.0})
    assert err.row["status"] == "failed" and err.row["message"].startswith("ZeroDivisionError")
    folder = tmp_path / "kept"
    ev = evaluate(scene_file, {}, keep_outputs=folder)
    _header, *rows = (folder / "curve.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[-1]) == pytest.approx(ev.row["peak_force"], rel=1e-9)


def test_latin_hypercube_is_seeded_within_ranges_one_per_stratum():
    ranges = {"a": (2.0, 3.0), "b": (1e2, 1e6, "log")}
    sets = latin_hypercube(ranges, 8, seed=7)
    assert sets == latin_hypercube(ranges, 8, seed=7)
    assert sets != latin_hypercube(ranges, 8, seed=8)
    a = np.array([s["a"] for s in sets])
    b = np.array([s["b"] for s in sets])
    assert np.all((a >= 2.0) & (a < 3.0)) and np.all((b >= 1e2) & (b < 1e6))
    assert sorted(np.floor((a - 2.0) * 8).astype(int)) == list(range(8))
    assert sorted(np.floor(np.log10(b / 1e2) * 2).astype(int)) == list(range(8))
    with pytest.raises(ValueError, match="lo < hi"):
        latin_hypercube({"a": (1.0, 1.0)}, 3)
    with pytest.raises(ValueError, match="0 < lo"):
        latin_hypercube({"a": (0.0, 1.0, "log")}, 3)


# -- the command line's arguments ------------------------------------------------

def run_main(argv, capsys):
    parser = argparse.ArgumentParser()
    add_sweep_arguments(parser)
    code = sweep_main(parser.parse_args(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("argv, words", [
    (["--vary", "solver.steps"], "write PATH=v1,v2"),
    (["--vary", "x=1:2:cubic:3"], "lo:hi:log:count"),
    (["--vary", "x=0:2:log:3"], "log range"),
    (["--vary", "x=1:2:lin:0"], "count must be"),
    (["--vary", "x=a:2:lin:3"], "'a' is not a number"),
    (["--vary", "x=1,2", "--lhs", "4"], "with --lhs give a range"),
    (["--vary", "x=2:1", "--lhs", "4"], "lo < hi"),
    (["--vary", "x=1,2", "--vary", "x=3"], "varied twice"),
    (["--vary", "x=3", "--lhs", "2"], "at least one range"),
    ([], "at least one --vary"),
])
def test_sweep_main_bad_arguments_exit_2_with_one_line(scene_file, capsys, argv, words):
    code, out, err = run_main([str(scene_file), *argv], capsys)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and words in err
    assert err.startswith("skfem-reissner sweep: ")


def test_sweep_main_refuses_a_scene_that_cannot_be_read(tmp_path, capsys):
    code, _, err = run_main([str(tmp_path / "none.toml"), "--vary", "x=1"], capsys)
    assert code == 2 and len(err.splitlines()) == 1 and "scene file not found" in err


# -- sweeps on the cluster -----------------------------------------------------------

@needs_dask
def test_grid_rows_equal_direct_evaluations(client, scene_file, tmp_path):
    vary = {"sections.s.EI3": [1.0, 2.0], "solver.steps": [1, 2]}
    rows = records(sweep(scene_file, vary, client=client, output=tmp_path / "grid",
                         keep_outputs=True))
    assert [r["id"] for r in rows] == [0, 1, 2, 3]
    assert [(r["sections.s.EI3"], r["solver.steps"]) for r in rows] == [
        (1.0, 1), (1.0, 2), (2.0, 1), (2.0, 2)]
    assert all(r["status"] == "converged" for r in rows)
    assert [r["load_steps"] for r in rows] == [1, 2, 1, 2]
    for r in rows:
        direct = evaluate(scene_file, {"sections.s.EI3": r["sections.s.EI3"],
                                       "solver.steps": r["solver.steps"]}).row
        for key in ("peak_force", "displacement_at_peak", "initial_stiffness", "work",
                    "largest_displacement", "reaction_rod@0_M3", "newton_iterations"):
            assert r[key] == pytest.approx(direct[key], rel=1e-10), key
    # twice the bending stiffness, twice the force
    assert rows[3]["peak_force"] / rows[1]["peak_force"] == pytest.approx(2.0, rel=1e-3)
    # the file holds the same rows; each run kept its own outputs
    stored = read_results(tmp_path / "grid" / "results.csv")
    assert [r["id"] for r in stored] == [0, 1, 2, 3]
    assert [r["peak_force"] for r in stored] == [r["peak_force"] for r in rows]
    for i in range(4):
        assert (tmp_path / "grid" / "runs" / str(i) / "curve.csv").is_file()
    assert (tmp_path / "grid" / "summary.png").stat().st_size > 1000


@needs_dask
def test_a_bad_value_is_a_failed_row_among_converged_ones(client, scene_file):
    sets = [{"sections.s.EI3": 1.0}, {"sections.s.EI3": -1.0}, {"sections.s.EI3": 3.0}]
    rows = records(sweep(scene_file, sets, client=client))
    assert [r["status"] for r in rows] == ["converged", "failed", "converged"]
    with pytest.raises(SceneError) as err:
        load_scene(scene_file.absolute(), ["sections.s.EI3=-1.0"])
    assert rows[1]["message"] == str(err.value)
    assert "sections.s.EI3: must be a positive finite number" in rows[1]["message"]
    assert rows[1]["peak_force"] is None or math.isnan(rows[1]["peak_force"])
    assert rows[2]["peak_force"] == pytest.approx(3 * rows[0]["peak_force"], rel=1e-3)


@needs_dask
def test_latin_hypercube_sets_run_as_given(client, scene_file):
    sets = latin_hypercube({"sections.s.EI3": (1.0, 4.0)}, 3, seed=3)
    rows = records(sweep(scene_file, sets, client=client))
    assert [r["sections.s.EI3"] for r in rows] == [s["sections.s.EI3"] for s in sets]
    for r in rows:
        assert r["initial_stiffness"] / r["sections.s.EI3"] == pytest.approx(3.0, rel=0.02)


@needs_dask
def test_results_csv_streams_rows_and_a_rerun_skips_them(client, tmp_path):
    log = tmp_path / "evaluations.txt"
    fn = functools.partial(counting, str(log))
    out = tmp_path / "study"
    vary = {"x": [1.0, 2.0, 3.0, 4.0]}
    rows = records(sweep(fn, vary, client=client, output=out))
    assert [r["y"] for r in rows] == [2.0, 4.0, 6.0, 8.0]
    assert len(log.read_text().split()) == 4
    with open(out / "results.csv", newline="") as fh:
        header, *lines = list(csv.reader(fh))
    assert header[:3] == ["id", "x", "status"] and len(lines) == 4
    # the same study again: nothing to run
    again = records(sweep(fn, vary, client=client, output=out))
    assert len(log.read_text().split()) == 4
    assert [r["y"] for r in again] == [2.0, 4.0, 6.0, 8.0]
    # rows 1 and 3 lost (an interrupted study): only they run again
    with open(out / "results.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows([line for line in lines if line[0] in ("0", "2")])
    resumed = records(sweep(fn, vary, client=client, output=out))
    assert len(log.read_text().split()) == 6
    assert [r["y"] for r in resumed] == [2.0, 4.0, 6.0, 8.0]
    assert [r["id"] for r in read_results(out / "results.csv")] == [0, 1, 2, 3]
    # other values under the same ids are not taken for done
    changed = records(sweep(fn, {"x": [1.0, 2.0, 3.0, 5.0]}, client=client, output=out))
    assert len(log.read_text().split()) == 7 and changed[3]["y"] == 10.0


@needs_dask
def test_a_killed_worker_loses_no_row(client, tmp_path):
    log = tmp_path / "started.txt"
    log.write_text("")
    fn = functools.partial(slow, str(log))
    result = {}

    def run():
        result["rows"] = records(sweep(fn, {"x": [float(i) for i in range(8)]}, client=client))

    thread = threading.Thread(target=run)
    thread.start()
    deadline = time.monotonic() + 60
    while not log.read_text().split() and time.monotonic() < deadline:
        time.sleep(0.02)
    victim = int(log.read_text().split()[0])  # in the middle of its run
    assert victim in client.run(os.getpid).values()
    os.kill(victim, signal.SIGKILL)
    thread.join(120)
    assert not thread.is_alive()
    rows = result["rows"]
    assert [r["status"] for r in rows] == ["converged"] * 8
    assert [r["y"] for r in rows] == [i + 1.0 for i in range(8)]
    assert len(log.read_text().split()) >= 9  # the interrupted run ran again
    client.wait_for_workers(2, timeout=60)
    assert victim not in client.run(os.getpid).values()


@needs_dask
def test_a_run_that_always_kills_its_worker_becomes_a_failed_row(client):
    rows = records(sweep(dies, [{"x": 1.0}, {"x": -1.0}], client=client, retries=1))
    assert rows[0]["status"] == "converged" and rows[0]["y"] == 1.0
    assert rows[1]["status"] == "failed"
    assert "after 2 attempt(s)" in rows[1]["message"] and "KilledWorker" in rows[1]["message"]
    client.wait_for_workers(2, timeout=60)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@needs_dask
def test_scheduler_address_with_dask_scheduler_and_workers(scene_file, tmp_path, capsys):
    from distributed import Client

    dask = str(Path(sys.executable).with_name("dask"))
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, **WORKER_ENV}
    logs = open(tmp_path / "cluster.log", "w")  # noqa: SIM115 - closed at the end
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], cwd=ROOT, env=env, stdout=logs,
                              stderr=logs)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1",
                                           "--no-dashboard"], cwd=ROOT, env=env,
                                          stdout=logs, stderr=logs))
        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout=5) as c:
                    c.wait_for_workers(2, timeout=60)
                    assert len(set(c.run(os.getpid).values())) == 2
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        rows = records(sweep(scene_file, {"sections.s.EI3": [1.0, 2.0]}, scheduler=address))
        assert [r["status"] for r in rows] == ["converged"] * 2
        direct = evaluate(scene_file, {"sections.s.EI3": 2.0}).row
        assert rows[1]["peak_force"] == pytest.approx(direct["peak_force"], rel=1e-10)
        # the command line on the same cluster
        out = tmp_path / "cli"
        code, text, err = run_main([str(scene_file), "--vary", "sections.s.EI3=1:4:log:3",
                                    "--scheduler", address, "-o", str(out)], capsys)
        assert code == 0, err
        assert len(text.splitlines()) == 1 and "3 converged, 0 failed" in text
        stored = read_results(out / "results.csv")
        assert [r["sections.s.EI3"] for r in stored] == pytest.approx([1.0, 2.0, 4.0])
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        logs.close()


def test_sweep_main_cannot_reach_a_scheduler_exit_1(scene_file, tmp_path, capsys):
    if not HAVE_DASK:
        pytest.skip("dask.distributed is not installed")
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        code, _, err = run_main([str(scene_file), "--vary", "sections.s.EI3=1,2",
                                 "--scheduler", f"tcp://127.0.0.1:{free_port()}",
                                 "-o", str(tmp_path / "none")], capsys)
    assert code == 1 and len(err.splitlines()) == 1 and "could not run the study" in err


def test_the_peak_of_a_path_scene_is_located_not_sampled(tmp_path):
    """An arc-length scene's curve is monitored: the row's peak is the located
    maximum, above every path point and smooth in the values (it does not jump
    with the path's step sizes)."""
    from strip_scene import scene_text

    from skfem_reissner.apps.study import evaluate

    text = scene_text(1300.0, 0.065)
    scene = tmp_path / "strip.toml"
    scene.write_text(text)
    rows = [evaluate(scene, {"interfaces.0.law.d0": d0}) for d0 in (0.065, 0.065 * 1.0001)]
    for ev in rows:
        assert ev.row["status"] == "converged"
        assert ev.row["peak_force"] >= ev.curve[1].max()
    # a peak force proportional to d0 changes by the relative step, not by a jump
    ratio = rows[1].row["peak_force"] / rows[0].row["peak_force"] - 1.0
    assert 0.5e-4 < ratio < 1.5e-4


def test_the_process_that_starts_a_cluster_keeps_its_numba_threads(client, tmp_path):
    """A study leaves this process's environment and numba's configuration
    alone (a NUMBA_NUM_THREADS changed here would make every later parallel
    kernel of this process fail)."""
    import numba

    import skfem_reissner as sr

    before = (os.environ.get("NUMBA_NUM_THREADS"), numba.config.NUMBA_NUM_THREADS)
    with local_cluster(1):
        assert os.environ.get("NUMBA_NUM_THREADS") == before[0]
    numba.config.reload_config()
    assert (os.environ.get("NUMBA_NUM_THREADS"), numba.config.NUMBA_NUM_THREADS) == before
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 8), sr.Section(1, 1, 1, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0, 0.1, 0])
    assert sr.solve(model, kernel="numba").converged  # the compiled, parallel kernels run
