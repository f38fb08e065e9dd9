"""gelfem view: off-screen pyvista pictures of runs (FE swelling gel from fields.pvd, a 1D run
from fields.xdmf, DE particles from particles.xdmf): not one flat colour, and the drawn gel
has the extent its swelling ratio says."""

import importlib.util
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, run_cli

pytest.importorskip("pyvista")

DE_SCENE = """model = "discrete-element"
[geometry]
dim = 2
bath = [0.015, 0.015]
gel = [0.005, 0.005]
symmetry = "quarter"
interface_size = 5.0e-4
bulk_size = 5.0e-4
cells = "quad"
[time]
end = 3000.0
[discrete]
chem_steps = 10
"""


def _run(tmp_path, text, name):
    scene = tmp_path / f"{name}.toml"
    scene.write_text(text)
    out = tmp_path / name
    p = run_cli(["run", scene, "--out", out])
    assert p.returncode == 0, p.stderr[-3000:]
    return out, json.loads((out / "summary.json").read_text())


def _view(run, png, *extra):
    p = run_cli(["view", run, "--out", png, *extra])
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(png.with_suffix(".json").read_text())


def _not_flat(png):
    import matplotlib.image as mpimg

    img = mpimg.imread(str(png))[..., :3]
    grey = img.mean(axis=2)
    assert grey.var() > 1e-3  # not one flat colour
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50  # a colour map, not a few blocks


DE_3D = {
    "dim = 2": "dim = 3",
    "[0.015, 0.015]": "[0.015, 0.015, 0.015]",
    "[0.005, 0.005]": "[0.005, 0.005, 0.005]",
    '"quarter"': '"eighth"',
}


@pytest.mark.parametrize("dim", [2, 3])
def test_de_particles_swollen_extent(tmp_path, dim):
    text = DE_SCENE
    if dim == 3:
        for a, b in DE_3D.items():
            text = text.replace(a, b)
    out, summary = _run(tmp_path, text, "de")
    end = _view(out, tmp_path / "end.png", "--field", "c_Na [mol/m^3]")
    start = _view(out, tmp_path / "start.png", "--time", "0")
    for v in (start, end):
        _not_flat(tmp_path / f"{'end' if v is end else 'start'}.png")
        assert v["source"] == "particles.xdmf" and v["warped"] and v["dim"] == dim
    assert start["time"] == 0.0 and end["time"] == pytest.approx(3000.0)
    # free swelling of the quarter/eighth lattice: every side stretched by Q^(1/dim)
    # (measured to 4e-5 in 2D, 1e-5 in 3D)
    side = 0.0025
    assert start["gel_bounds"][1] == pytest.approx(side, rel=1e-12)
    stretch = summary["swelling_ratio"] ** (1.0 / dim)
    for axis in range(dim):
        assert end["gel_bounds"][2 * axis + 1] == pytest.approx(side * stretch, rel=1e-3)
    if dim == 3:  # the run's own 3D picture
        _not_flat(out / "particles3d.png")
        assert json.loads((out / "particles3d.json").read_text())["warped"]


def test_fe_swelling_gel_warped_extent(tmp_path):
    text = (ROOT / "demos" / "swelling.toml").read_text()
    text = text.replace("growth = 1.3", "growth = 1.6").replace("bulk_size = 2.5e-4", "bulk_size = 5e-4")
    out, summary = _run(tmp_path, text.replace("end = 3000.0", "end = 0.01"), "swell")
    v = _view(out, tmp_path / "swell.png")
    _not_flat(tmp_path / "swell.png")
    assert v["source"] == "fields.pvd" and v["warped"] and v["field"] == "c_Na [mol/m^3]"
    # measured 1.336 at t = 0.01 s (trapped ions swell the gel at once), uniformly
    Q = summary["swelling_ratio"]
    assert Q > 1.3
    assert v["gel_bounds"][1] == pytest.approx(0.0025 * math.sqrt(Q), rel=2e-3)  # measured 4e-4
    assert v["gel_bounds"][3] == pytest.approx(0.0025 * math.sqrt(Q), rel=2e-3)
    assert 0.8 < v["range"][0] < 1.0 and 2.3 < v["range"][1] < 2.6  # bath .. gel Na+
    # the short name; a typo gets the nearest, and the list holds gelfem's fields only (the
    # .pvd reader adds vtkOriginalPointIds and vtkGhostType)
    assert _view(out, tmp_path / "cl.png", "--field", "c_Cl")["field"] == "c_Cl [mol/m^3]"
    p = run_cli(["view", out, "--out", tmp_path / "x.png", "--field", "c_Cll"])
    assert p.returncode == 2 and "did you mean 'c_Cl'?" in p.stderr and "vtk" not in p.stderr
    allowed = p.stderr.split("allowed: ")[1].strip().split(", ")
    assert {"c_Na", "c_Cl", "psi"} <= set(allowed) and all(" [" not in a for a in allowed)


def test_1d_run_from_xdmf_and_bad_field(tmp_path):
    text = (ROOT / "demos" / "fixed_domain_1d.toml").read_text().replace("end = 3000.0", "end = 1.0")
    out, _ = _run(tmp_path, text, "fd1")
    v = _view(out, tmp_path / "fd1.png", "--field", "psi")
    _not_flat(tmp_path / "fd1.png")
    assert v["field"] == "psi [V]"
    p = run_cli(["view", out, "--out", tmp_path / "t.png", "--time", "0.3"])  # saved: 0 .. 1 s
    assert p.returncode == 0 and "(the saved time nearest --time 0.3)" in p.stdout
    assert f"t = {json.loads((tmp_path / 't.json').read_text())['time']:.6g} s" in p.stdout
    assert v["source"] == "fields.xdmf" and v["dim"] == 1 and not v["warped"]
    assert v["range"][0] < -0.01 < v["range"][1] < 1e-6  # Donnan potential in the gel; bath 0
    p = run_cli(["view", out, "--out", tmp_path / "x.png", "--field", "nonsense"])
    assert p.returncode == 2 and "--field" in p.stderr and "Traceback" not in p.stderr
    # several times: a GIF name for --animate, not with --time, and a 1D run has no shape
    for args, key in (
        (["--animate", "--out", tmp_path / "a.png"], "--out"),
        (["--animate", "--time", "1", "--out", tmp_path / "a.gif"], "--time"),
        (["--animate", "--out", tmp_path / "a.gif"], "1D run"),
    ):
        p = run_cli(["view", out, *args])
        assert p.returncode == 2 and key in p.stderr.strip().splitlines()[-1], p.stderr[-500:]
        assert "Traceback" not in p.stderr


DISK_SCENE = """model = "porous-media"
[geometry]
dim = 2
shape = "sphere"
gel = [0.005]
bath = [0.015, 0.015]
symmetry = "quarter"
bulk_size = 1.0e-3
[gel]
permeability = 1.0e-12
[time]
end = 1.0e3
scheme = "dG1"
dt_initial = 1.0e-1
tolerance = 5.0e-2
[output]
every = 2
"""

PANEL_CHECK = """import json, sys
from pathlib import Path
import pyvista  # before dolfinx (PLATFORM.md)
from matplotlib.figure import Figure
import picture_checks
from gelfem import animate

found = {}
original = Figure.savefig
def savefig(fig, fname, *a, **kw):
    found["problems"] = picture_checks.problems(fig)
    found["axes"] = len(fig.axes)
    return original(fig, fname, *a, **kw)
Figure.savefig = savefig
info = animate.panels(Path(sys.argv[1]), Path(sys.argv[2]), [0.0, 30.0, 1e3], "c_Cl")
print(json.dumps({**found, **info}))
"""


def _pvd_times(pvd):
    import xml.etree.ElementTree as ET

    return sorted(float(d.get("timestep")) for d in ET.parse(pvd).getroot().iter("DataSet"))


def test_animation_has_a_frame_per_saved_time_and_panels_read(tmp_path):
    """A quarter disk swelling on the porous-media level: ``view --animate`` writes one GIF
    frame per time step listed in fields.pvd (read here with ElementTree), each frame
    different from the one before (the body grows, its colours change, its time label
    moves); the MP4 beside it only with imageio-ffmpeg. ``--times`` draws one panel per
    asked time (the saved times nearest them), not blank, with no overlapping or cut-off
    text (picture_checks on the matplotlib figure)."""
    from PIL import Image

    out, summary = _run(tmp_path, DISK_SCENE, "disk")
    saved = _pvd_times(out / "fields.pvd")
    assert len(saved) >= 5 and summary["swelling_ratio"] > 1.01
    p = run_cli(["view", out, "--animate", "--out", tmp_path / "disk.gif"])
    assert p.returncode == 0, p.stderr[-3000:]
    info = json.loads((tmp_path / "disk.json").read_text())
    gif = Image.open(tmp_path / "disk.gif")
    assert gif.n_frames == len(saved) == info["frames"]
    assert info["times"] == pytest.approx(saved) and info["warped"]
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB"), float))
    for a, b in zip(frames, frames[1:]):
        assert np.abs(a - b).max() > 0
    first, last = (np.any(f < 250, axis=2).sum() for f in (frames[0], frames[-1]))
    assert last > first  # more drawn pixels: the body swelled (and nothing else changed size)
    has_ffmpeg = all(importlib.util.find_spec(m) for m in ("imageio", "imageio_ffmpeg"))
    assert (tmp_path / "disk.mp4").is_file() == has_ffmpeg == (info["mp4"] is not None)
    if not has_ffmpeg:
        assert "no MP4" in p.stdout
    script = tmp_path / "panel_check.py"
    script.write_text(PANEL_CHECK)
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{ROOT / 'tests'}")
    r = subprocess.run(
        [sys.executable, script, out, tmp_path / "panels.png"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 0, r.stderr[-3000:]
    panel = json.loads(r.stdout.strip().splitlines()[-1])
    assert panel["problems"] == [] and panel["field"] == "c_Cl [mol/m^3]"
    assert len(panel["times"]) == 3 and panel["times"][0] == 0.0 and panel["times"][-1] == 1e3
    assert panel["times"][1] == min(saved, key=lambda t: abs(t - 30.0))
    _not_flat(tmp_path / "panels.png")
    p = run_cli(["view", out, "--times", "0,soon", "--out", tmp_path / "x.png"])
    assert p.returncode == 2 and "--times" in p.stderr and "Traceback" not in p.stderr
