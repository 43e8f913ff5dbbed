"""Pictures of results (skfem_reissner.post.plot)."""

from __future__ import annotations

import struct

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.post import plot


def _png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])  # width, height


@pytest.fixture(scope="module")
def roll():
    sec = sr.Section.rectangle(0.1, 0.02, E=1e5, nu=0.3)
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 8), sec)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0, 0, np.pi * sec.EI3])
    return sr.solve(model, steps=2)


def test_plot_curve(tmp_path):
    lam = np.linspace(0, 1, 5)
    out = plot.plot_curve(lam, {"u_x": lam**2, "u_y": -lam}, tmp_path / "curve.png",
                          "load factor", "tip displacement", title="roll-up")
    assert out == tmp_path / "curve.png"
    assert out.stat().st_size > 1000
    assert _png_size(out) == (640, 480)
    with pytest.raises(ValueError, match="has 2 values"):
        plot.plot_curve(lam, {"bad": [0, 1]}, tmp_path / "bad.png", "x", "y")


def test_plot_step_adds_layers(roll):
    pv = pytest.importorskip("pyvista", reason="pyvista is not installed (pip install pyvista)")
    plotter = pv.Plotter(off_screen=True)
    try:
        assert plot.plot_step(roll, plotter=plotter) is plotter
        assert len(plotter.renderer.actors) >= 1
        plot.plot_step(roll, step=0, plotter=plotter, solid=False)
        assert len(plotter.meshes) == 2
    finally:
        plotter.close()


def test_plot_step_shows_the_deformed_shape(roll):
    """The rolled-up strip (a half circle of diameter 2/pi) is drawn as it is."""
    pv = pytest.importorskip("pyvista", reason="pyvista is not installed (pip install pyvista)")
    plotter = pv.Plotter(off_screen=True)
    try:
        plot.plot_step(roll, plotter=plotter, solid=False)
        beam = roll.model.beams[0]
        assert np.allclose(plotter.meshes[0].points, roll.positions(beam).T, atol=1e-12)
        assert plotter.meshes[0].points[:, 1].max() == pytest.approx(2 / np.pi, rel=1e-6)
    finally:
        plotter.close()


def test_screenshot(roll, tmp_path):
    pytest.importorskip("pyvista", reason="pyvista is not installed (pip install pyvista)")
    ok, reason = plot.rendering_available()
    if not ok:
        pytest.skip(f"no off-screen rendering backend works here: {reason}")
    out = plot.screenshot(roll, tmp_path / "roll.png", window_size=(320, 240))
    assert _png_size(out) == (320, 240)
    import matplotlib.image

    img = matplotlib.image.imread(out)
    assert img.shape[:2] == (240, 320)
    colours = np.unique(img.reshape(-1, img.shape[-1]), axis=0)
    assert len(colours) > 10  # not blank: background, shaded solid, colour bar


def test_screenshot_without_backend(roll, tmp_path, monkeypatch):
    monkeypatch.setattr(plot, "_probe_result", (False, "no OpenGL"))
    with pytest.raises(RuntimeError, match="not possible here: no OpenGL"):
        plot.screenshot(roll, tmp_path / "x.png")
