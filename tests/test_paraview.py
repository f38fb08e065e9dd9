"""What a user sees in ParaView (pvpython under xvfb; skipped where ParaView is not installed:
apt-get install paraview python3-paraview xvfb)."""

import json
import shutil

import pytest

from conftest import ROOT, run_cli, run_pvpython

pytestmark = pytest.mark.skipif(
    not (shutil.which("pvpython") and shutil.which("xvfb-run")),
    reason="ParaView (pvpython) and xvfb-run not installed",
)


def paraview_view(path, field, png):
    p = run_pvpython([ROOT / "demos" / "paraview_view.py", path, field, png])
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    assert p.returncode == 0 and lines, p.stdout[-2000:] + p.stderr[-2000:]
    return json.loads(lines[-1])


def test_swelling_gel_warps_in_paraview(tmp_path):
    scene = tmp_path / "s.toml"
    text = (ROOT / "demos" / "swelling.toml").read_text()
    text = text.replace("growth = 1.3", "growth = 1.6").replace("bulk_size = 2.5e-4", "bulk_size = 5e-4")
    scene.write_text(text.replace("end = 3000.0", "end = 0.01"))
    p = run_cli(["run", scene, "--out", tmp_path / "out"])
    assert p.returncode == 0, p.stderr[-3000:]
    nodes = int(
        (tmp_path / "out" / "fields_p0_000000.vtu").read_text().split('NumberOfPoints="')[1].split('"')[0]
    )
    v = paraview_view(tmp_path / "out" / "fields.pvd", "c_Na [mol/m^3]", tmp_path / "pv.png")
    assert v["warped"] and v["points"] == nodes  # one grid, every point once
    assert {"c_A [mol/m^3]", "c_Cl [mol/m^3]", "psi [V]"} <= set(v["point_arrays"])
    assert 0.5 < v["range"][0] < 1.0 < 2.0 < v["range"][1] < 3.3  # bath .. gel Na+
    assert (tmp_path / "pv.png").stat().st_size > 10000


def test_fibre_particles_warp_in_paraview(tmp_path):
    p = run_cli(["run", ROOT / "demos" / "fiber.toml", "--out", tmp_path / "out"])
    assert p.returncode == 0, p.stderr[-3000:]
    v = paraview_view(tmp_path / "out" / "particles.xdmf", "c_Cl [mol/m^3]", tmp_path / "pv.png")
    assert v["warped"] and v["times"] >= 3
    q = json.loads((tmp_path / "out" / "summary.json").read_text())["swelling_ratio"]
    # the warped quarter fibre reaches out to its swollen half-width, about sqrt(Q) 2.5 mm
    assert v["bounds"][1] == pytest.approx(0.0025 * q**0.5, rel=0.02)


def test_cube_particles_warp_in_paraview(tmp_path):
    p = run_cli(["run", ROOT / "demos" / "cube_de.toml", "--out", tmp_path / "out"])
    assert p.returncode == 0, p.stderr[-3000:]
    v = paraview_view(tmp_path / "out" / "particles.xdmf", "c_Na [mol/m^3]", tmp_path / "pv.png")
    q = json.loads((tmp_path / "out" / "summary.json").read_text())["swelling_ratio"]
    assert v["warped"] and v["points"] == 11**3
    for axis in range(3):  # the eighth cube reaches out to Q^(1/3) 2.5 mm on every axis
        assert v["bounds"][2 * axis + 1] == pytest.approx(0.0025 * q ** (1 / 3), rel=0.02)
