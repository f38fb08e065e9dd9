"""Discrete element model: calibration, patch test, energy, critical step, lattice diffusion,
fixed charge, free swelling against the statistical theory, same mesh as the FE model."""
import json
import math

import numpy as np
import pytest

from conftest import ROOT, run_cli
from de_checks import diffusion_rate, energy_and_blowup, patch_expansion
from gelfem import scene as scn
from gelfem.de import kernels
from gelfem.de import model as dem
from gelfem.de.calibrate import block_moduli, calibrate, regular_block
from gelfem.de.chemistry import conductance
from gelfem.de.lattice import from_msh
from gelfem.geometry.build import write_msh
from gelfem.theory.swelling import Material, swelling_ratio

FIBER = ROOT / "demos" / "fiber.toml"


@pytest.fixture(scope="module")
def fiber(tmp_path_factory):
    s = scn.load(FIBER).with_(geometry={"bulk_size": 2.5e-4, "interface_size": 2.5e-4})
    f = tmp_path_factory.mktemp("de") / "fiber.msh"
    write_msh(s, f)
    lat = from_msh(f)
    return s, f, lat, dem.build(s, lat)


@pytest.mark.parametrize("nu", [0.1, 0.3, 0.4])
def test_calibrated_lattice_has_target_E_and_nu(nu):
    E = 2.4e4
    alpha, gamma = calibrate(E, nu)
    E_l, nu_l = block_moduli(alpha * E, gamma, n=24)   # a larger block than calibrated on
    assert E_l == pytest.approx(E, rel=0.05)
    assert nu_l == pytest.approx(nu, rel=0.05)


def test_unreachable_poisson_ratio_is_a_clear_error():
    with pytest.raises(ValueError, match="gel.poisson_ratio"):
        calibrate(1.0, -0.5)


def test_patch_uniform_eigenstrain_uniform_expansion(fiber):
    s, _, lat, m = fiber
    patch_expansion(m, lat)


def test_energy_conserved_without_damping_and_blowup_above_critical(fiber):
    s, _, lat, m = fiber
    energy_and_blowup(m, lat)


def test_lattice_diffusion_converges_at_second_order():
    """Slab 0 < x < 1 against the Fourier series on refined bars of squares."""
    rate = diffusion_rate(lambda n: regular_block(n, 1)[:2], (8, 16, 32, 64))
    assert rate == pytest.approx(2.0, abs=0.25)


def test_conductance_conserves():
    x, cells, _, _ = regular_block(5, 4)
    G = conductance(x, cells, 2.0)
    assert np.allclose(np.asarray(G.sum(axis=0)).ravel(), 0.0, atol=1e-12)
    assert (G - G.T).nnz == 0 or abs(G - G.T).max() < 1e-12


def test_fiber_demo_swells_to_statistical_ratio(tmp_path):
    p = run_cli(["run", FIBER, "--out", tmp_path])
    assert p.returncode == 0, p.stderr[-3000:]
    s = json.loads((tmp_path / "summary.json").read_text())
    scene = scn.load(FIBER)
    Q = swelling_ratio(Material.from_scene(scene), 2.0, 2.0, 1.0, dim=2)
    assert s["swelling_ratio"] == pytest.approx(Q, rel=0.02)
    assert s["fixed_charge_moles_change"] < 1e-12
    assert s["gel_center"]["Cl"] == pytest.approx(
        2 * 1.0 / (math.sqrt(s["fixed_charge_center"]**2 + 4) + s["fixed_charge_center"]), rel=0.05)
    assert s["mechanical_step"] < s["critical_step"]
    assert s["force_kernel"] == kernels.choose()
    for f in ("particles.xdmf", "particles.h5", "particles.png", "outline.png", "swelling.png",
              "history.csv"):
        assert (tmp_path / f).stat().st_size > 0
    import meshio
    with meshio.xdmf.TimeSeriesReader(str(tmp_path / "particles.xdmf")) as r:
        pts, _ = r.read_points_cells()
        assert r.num_steps == 3
        _, pd, _ = r.read_data(2)
        assert pd["displacement [m]"].shape == (len(pts), 3)
        assert np.abs(pd["displacement [m]"]).max() > 1e-5


def test_particles_are_the_fe_gel_vertices(fiber):
    from mpi4py import MPI
    from gelfem.fem.mesh import load_mesh
    from gelfem.geometry.box import GROUPS
    s, f, lat, _ = fiber
    sm = load_mesh(s.with_(model="chemo-electric", geometry={"mesh": str(f)}), MPI.COMM_WORLD)
    mesh = sm.mesh
    from gelfem import compat
    dofs = compat.cell_geometry_dofs(mesh)
    gel_cells = sm.cell_tags.find(GROUPS["gel"])
    gel_cells = gel_cells[gel_cells < len(dofs)]
    nodes = np.unique(dofs[gel_cells])
    assert len(nodes) == lat.n
    assert np.allclose(np.sort(mesh.geometry.x[nodes, 0]), np.sort(lat.x0[:, 0]))
