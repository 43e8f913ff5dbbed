"""Runs that lose nothing (skfem_reissner.runs and the command line).

Interrupts are real signals sent to a subprocess running ``skfem-reissner``;
resuming is compared with an uninterrupted run of the same input.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner import runs
from skfem_reissner.interface.laws import TanhDamage
from skfem_reissner.post.recorders import StepsRecorder
from skfem_reissner.scene import load_scene

#: A shear test that takes long enough (about 100 path points) to be interrupted.
SCENE = """
[solver]
method = "arc-length"
initial_increment = 0.01
max_arc_length = 2.0

[output]
folder = "out"
checkpoint_every = 5

[sections.plate]
kind = "rectangle"
width = 25.0
height = 2.0
E = 7.0e4
nu = 0.33

[[layers]]
name = "lower"
section = "plate"
line = { start = [0, 0, 0], end = [50, 0, 0], nelems = 24 }

[[layers]]
name = "upper"
section = "plate"
line = { start = [25, 0, 2], end = [75, 0, 2], nelems = 24 }

[[supports]]
layer = "lower"
at = "start"
type = "clamp"

[[supports]]
layer = "upper"
at = "end"
type = "prescribe"
displacement = [1.0, 0.0, 0.0]
rotation = [0.0, 0.0, 0.0]

[[interfaces]]
a = "lower"
b = "upper"
law = { kind = "tanh", k = 1.25e5, d0 = 0.05, w = 0.02 }
offset_a = [0, 0, 1.0]
offset_b = [0, 0, -1.0]
region = [[25.0, 50.0]]
cutoff = 0.2
"""


def _rows(path: Path) -> list[list[str]]:
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def _numbers(path: Path) -> np.ndarray:
    rows = _rows(path)
    return np.array([[float(v) for v in r] for r in rows[1:]])


def _series_ok(pvd: Path) -> list[Path]:
    """Every file a .pvd lists exists and opens with meshio; timesteps increase."""
    root = ET.parse(pvd).getroot()
    sets = root.find("Collection").findall("DataSet")
    files = [pvd.parent / d.get("file") for d in sets]
    times = sorted({float(d.get("timestep")) for d in sets})
    per_part: dict[str, list[float]] = {}
    for d in sets:
        per_part.setdefault(d.get("part"), []).append(float(d.get("timestep")))
    for ts in per_part.values():
        assert np.all(np.diff(ts) > 0)
    for f in files:
        mesh = meshio.read(f)
        assert mesh.points.shape[0] > 0
    assert times
    return files


def _cli(args, cwd, **kw):
    return subprocess.Popen([sys.executable, "-m", "skfem_reissner", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _wait_rows(path: Path, n: int, proc, timeout=240.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists() and len(_rows(path)) > n:
            return
        if proc.poll() is not None:
            raise AssertionError(f"the run ended before {n} steps: {proc.communicate()}")
        time.sleep(0.05)
    raise AssertionError("timeout")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run of SCENE (in process)."""
    tmp = tmp_path_factory.mktemp("reference")
    (tmp / "scene.toml").write_text(SCENE)
    cwd = os.getcwd()
    os.chdir(tmp)
    try:
        scene = load_scene(tmp / "scene.toml")
        out = runs.execute(runs.scene_spec(scene))
    finally:
        os.chdir(cwd)
    assert out.exit_code == 0, out.result.message
    return tmp / "out", out


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_after_the_step_and_resume_ends_as_uninterrupted(tmp_path, reference,
                                                                     sig, code):
    ref_folder, ref = reference
    (tmp_path / "scene.toml").write_text(SCENE)
    proc = _cli(["run", "scene.toml"], tmp_path)
    _wait_rows(tmp_path / "out" / "steps.csv", 12, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if "stopped by" in ln]
    assert len(lines) == 1 and signal.Signals(sig).name in lines[0]
    assert "resume with" in lines[0] and "out" in lines[0]
    # what is written is complete and readable
    steps = _numbers(tmp_path / "out" / "steps.csv")
    n = steps.shape[0]
    assert 12 <= n < ref.result.load_factors.size
    assert np.array_equal(steps[:, 0], np.arange(n))
    files = _series_ok(tmp_path / "out" / "vtk" / "scene_solid.pvd")
    assert len(files) == 2 * n  # two layers, every step
    assert (tmp_path / "out" / "checkpoint" / "checkpoint.pkl").is_file()
    if sig == signal.SIGTERM:
        return  # resuming is the same after either signal: checked once (SIGINT)
    # resume: the same result as the run that was never interrupted
    proc = _cli(["run", "scene.toml", "--resume"], tmp_path)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    a = _numbers(tmp_path / "out" / "steps.csv")
    b = _numbers(ref_folder / "steps.csv")
    assert a.shape == b.shape
    scale = np.abs(b).max(axis=0) + 1e-300
    assert np.abs(a - b).max(axis=0).max() / scale.max() < 1e-12
    assert np.allclose(_numbers(tmp_path / "out" / "curve.csv"),
                       _numbers(ref_folder / "curve.csv"), rtol=1e-12, atol=1e-12 * scale.max())
    assert len(_series_ok(tmp_path / "out" / "vtk" / "scene_solid.pvd")) == 2 * b.shape[0]
    assert not (tmp_path / "out" / "checkpoint").exists()  # the run ended: nothing to resume


def test_second_signal_abandons_the_step_and_leaves_complete_files(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    proc = _cli(["run", "scene.toml"], tmp_path)
    _wait_rows(tmp_path / "out" / "steps.csv", 8, proc)
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert ("abandoned" in err) or ("stopped by" in err)
    folder = tmp_path / "out"
    n = _numbers(folder / "steps.csv").shape[0]
    assert n >= 8
    for kind in ("centerline", "solid", "interface0"):
        _series_ok(folder / "vtk" / f"scene_{kind}.pvd")
    leftovers = [p.name for p in (folder / "vtk").iterdir() if ".tmp" in p.name]
    assert leftovers == []


def _damaged_bed():
    """A cantilever on a damage foundation: loaded past the break near the tip,
    unloaded to 0.2 and reloaded (load_factors), so the law's memory matters."""
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 16), sr.Section(1e3, 1e3, 1e3, 1, 1, 1),
                   name="b")
    model = sr.Model([beam])
    model.foundation(beam, TanhDamage(200.0, 0.02, 0.01), name="bed")
    model.clamp(beam, "start")
    model.force(beam, "end", [0, 1.0, 0])
    return model


@pytest.mark.parametrize("stop_at", [2, 6])
def test_resume_keeps_the_history_of_an_irreversible_law(tmp_path, stop_at):
    """Stopped while loading (2) or unloading (6), resumed: the same steps as
    the uninterrupted run, bit for bit, histories included."""
    options = {"steps": 8, "load_factors": [1.0, 0.2, 1.0]}
    model = _damaged_bed()
    full = runs.execute(runs.RunSpec("bed", model, "newton", options, tmp_path / "full",
                                     [StepsRecorder(model)], vtk=False))
    fa = full.result
    assert full.exit_code == 0 and len(fa.states) == 9

    class StopAt(runs.StopRequest):
        def __bool__(self):
            return seen[-1] >= stop_at

    seen = [0]
    progress = type("P", (), {"step": lambda self, s, lam, its: seen.append(s),
                              "note": lambda self, t: None})()
    model = _damaged_bed()
    spec = runs.RunSpec("bed", model, "newton", options, tmp_path / "part",
                        [StepsRecorder(model)], vtk=False, checkpoint_every=4)
    part = runs.execute(spec, stop=StopAt(), progress=progress)
    assert part.stopped and part.exit_code == 1 and len(part.result.states) == stop_at + 1
    model = _damaged_bed()
    spec = runs.RunSpec("bed", model, "newton", options, tmp_path / "part",
                        [StepsRecorder(model)], vtk=False)
    again = runs.execute(spec, resume=True)
    fb = again.result
    assert again.resumed_from == stop_at and again.exit_code == 0
    assert np.array_equal(fa.load_factors, fb.load_factors)
    for a, b in zip(fa.states, fb.states):
        assert np.abs(a.positions - b.positions).max() <= 1e-12
    peak = int(np.argmax(fa.load_factors[:6]))
    unloaded = fa.interface(0, 7)
    memory = unloaded["history"] - np.linalg.norm(unloaded["gap"], axis=0)
    assert fa.interface(0, peak)["history"].max() > 0.02 and memory.max() > 0.1  # broken
    for s in range(len(fa.states)):
        assert np.array_equal(fa.interface(0, s)["history"], fb.interface(0, s)["history"])
    assert np.array_equal(_numbers(tmp_path / "full" / "steps.csv"),
                          _numbers(tmp_path / "part" / "steps.csv"))


def _cantilever(nelems=4):
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], nelems), sr.Section(1, 1, 1, 1, 1, 1),
                   name="beam")
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0, 0.5, 0])
    return model


def test_a_second_run_leaves_no_stale_files(tmp_path):
    model = _cantilever()
    spec = runs.RunSpec("c", model, "newton", {"steps": 8}, tmp_path, [StepsRecorder(model)])
    runs.execute(spec)
    first = {p.name for p in (tmp_path / "vtk").iterdir()}
    spec = runs.RunSpec("c", model, "newton", {"steps": 2}, tmp_path, [StepsRecorder(model)])
    runs.execute(spec)
    second = {p.name for p in (tmp_path / "vtk").iterdir()}
    assert len(second) < len(first)
    assert second == {"c_beam_0000.vtu", "c_beam_0001.vtu", "c_beam_0002.vtu",
                      "c_beam_solid_0000.vtu", "c_beam_solid_0001.vtu",
                      "c_beam_solid_0002.vtu", "c_centerline.pvd", "c_solid.pvd"}
    (tmp_path / "mine.txt").write_text("a file of the user")
    runs.execute(spec)
    assert (tmp_path / "mine.txt").read_text() == "a file of the user"


def test_vtk_every_and_last(tmp_path):
    model = _cantilever()
    spec = runs.RunSpec("c", model, "newton", {"steps": 7, "grow": 1.0}, tmp_path / "a",
                        vtk_every=3,
                        vtk_options={"solid": False})
    runs.execute(spec)
    names = sorted(p.name for p in (tmp_path / "a" / "vtk").glob("*.vtu"))
    assert names == [f"c_beam_{s:04d}.vtu" for s in (0, 3, 6, 7)]
    spec = runs.RunSpec("c", model, "newton", {"steps": 7, "grow": 1.0}, tmp_path / "b",
                        vtk_steps="last",
                        vtk_options={"solid": False})
    runs.execute(spec)
    assert [p.name for p in (tmp_path / "b" / "vtk").glob("*.vtu")] == ["c_beam_0007.vtu"]


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_disk_full_on_a_csv_names_the_file(tmp_path):
    """/dev/full answers every write with ENOSPC, as a full disk does."""
    model = _cantilever()
    spec = runs.RunSpec("c", model, "newton", {"steps": 3}, tmp_path, [StepsRecorder(model)],
                        vtk=False)
    target = tmp_path / "steps.csv"
    target.symlink_to("/dev/full")
    with pytest.raises(runs.OutputError, match="steps.csv") as err:
        runs.execute(spec)
    assert "space" in str(err.value).lower()


def _mount_tmpfs(path: Path, size: str) -> bool:
    if os.geteuid() != 0 or sys.platform != "linux":
        return False
    path.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                       check=False, capture_output=True)
    return r.returncode == 0


def test_disk_full_during_a_run_keeps_what_was_written(tmp_path):
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "160k"):
        pytest.skip("cannot mount a small tmpfs here")
    try:
        (disk / "scene.toml").write_text(SCENE.replace('folder = "out"', 'folder = "out"\n'
                                                       'steps = "all"'))
        proc = _cli(["run", "scene.toml"], disk)
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 1, err
        assert "Traceback" not in err
        line = [ln for ln in err.splitlines() if ln.startswith("error: cannot write")]
        assert len(line) == 1 and "No space left" in line[0]
        folder = disk / "out"
        n = _numbers(folder / "steps.csv").shape[0]
        assert n >= 1
        for pvd in (folder / "vtk").glob("*.pvd"):
            _series_ok(pvd)
        assert not [p for p in (folder / "vtk").iterdir() if ".tmp" in p.name]
    finally:
        subprocess.run(["umount", str(disk)], check=False, capture_output=True)


def test_output_folder_under_a_regular_file_is_refused_before_solving(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE.replace('folder = "out"', 'folder = "f/out"'))
    (tmp_path / "f").write_text("a regular file")
    t0 = time.perf_counter()
    proc = _cli(["run", "scene.toml"], tmp_path)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert err.count("\n") == 1 and "output.folder" in err and "regular file" in err
    assert time.perf_counter() - t0 < 60  # nothing solved: no path of 100 steps


def test_resume_without_a_checkpoint_or_of_another_scene(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    proc = _cli(["run", "scene.toml", "--resume"], tmp_path)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "no checkpoint" in err and "Traceback" not in err
    scene = load_scene(tmp_path / "scene.toml", [f"output.folder={str(tmp_path / 'o')!r}"])
    spec = runs.scene_spec(scene)

    class Now(runs.StopRequest):
        def __bool__(self):
            return True

    runs.execute(spec, stop=Now())
    other = load_scene(tmp_path / "scene.toml", [f"output.folder={str(tmp_path / 'o')!r}",
                                                 "interfaces.0.law.k=1e5"])
    with pytest.raises(ValueError, match="another input"):
        runs.execute(runs.scene_spec(other), resume=True)
    again = runs.execute(spec, resume=True, stop=Now())
    assert again.stopped and again.resumed_from == 1


def test_stop_on_signals_restores_the_handlers():
    before = signal.getsignal(signal.SIGINT)
    with runs.stop_on_signals() as stop:
        os.kill(os.getpid(), signal.SIGINT)
        assert stop and stop.exit_code == 130
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before


def test_the_curve_peak_of_a_path_scene_is_located(reference):
    """A scene's curve is monitored: its peak is located between the path points
    (above every sampled point, by less than the sampling error of the path)."""
    _, out = reference
    rows = _numbers(out.files["curve"])
    sampled = rows[:, 3].max()  # step, load_factor, displacement, force
    located = [x.value for x in out.result.located_extrema if x.kind == "maximum"]
    assert located and max(located) >= sampled
    assert max(located) <= sampled * (1 + 1e-3)
