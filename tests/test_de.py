"""Discrete element model: calibration, patch test, energy, critical step, lattice diffusion,
fixed charge, free swelling against the statistical theory, same mesh as the FE model."""
import json
import math

import numpy as np
import pytest

from conftest import ROOT, run_cli
from gelfem import scene as scn
from gelfem.de import model as dem
from gelfem.de.beams import beam_forces
from gelfem.de.calibrate import block_moduli, calibrate, regular_block
from gelfem.de.chemistry import conductance, diffuse
from gelfem.de.dynamics import Integrator, UnstableStep
from gelfem.de.lattice import dual_volumes, from_msh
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
    rest = lat.L0 * 1.03
    st = m.integrator.start(dem.start_state(m), rest)
    st, _ = m.integrator.relax(st, rest, 1e-14, 100000)
    # every position scales by 1.03 about the symmetry corner, no rotations
    assert np.allclose(st.x, 1.03 * lat.x0, rtol=0, atol=1e-9 * lat.x0.max())
    assert np.abs(st.theta).max() < 1e-9
    V = dual_volumes(st.x, lat.cells, lat.n)
    assert V.sum() / lat.volume0.sum() == pytest.approx(1.03**2, rel=1e-9)


def test_energy_conserved_without_damping_and_blowup_above_critical(fiber):
    s, _, lat, m = fiber
    rng = np.random.default_rng(3)
    integ = Integrator(m.beams, m.integrator.mass, m.integrator.inertia,
                       0.05 * m.integrator.dt_crit, m.integrator.dt_crit, 0.0,
                       m.integrator.fix_x, m.integrator.fix_y, m.integrator.fix_theta)
    st = dem.start_state(m)
    st.x += 1e-7 * rng.standard_normal(st.x.shape)
    st.x[integ.fix_x, 0] = lat.x0[integ.fix_x, 0]
    st.x[integ.fix_y, 1] = lat.x0[integ.fix_y, 1]
    rest = lat.L0.copy()
    st = integ.start(st, rest)
    total = []
    for k in range(10000):
        st = integ.step(st, rest)
        total.append(st.energy + integ.kinetic(st))
    total = np.array(total)
    drift = abs(total[-1000:].mean() - total[:1000].mean()) / total[:1000].mean()
    assert drift < 1e-6
    # the guard refuses a step above the critical one, with a clear message
    with pytest.raises(UnstableStep, match="critical step"):
        Integrator(m.beams, integ.mass, integ.inertia, 1.05 * integ.dt_crit, integ.dt_crit)
    # and above it the motion does blow up (guard bypassed on purpose)
    bad = Integrator(m.beams, integ.mass, integ.inertia, 1.3 * integ.dt_crit, 10 * integ.dt_crit, 0.0,
                     integ.fix_x, integ.fix_y, integ.fix_theta)
    st2 = dem.start_state(m)
    st2.x += 1e-9 * rng.standard_normal(st2.x.shape)
    st2 = bad.start(st2, rest)
    e0 = st2.energy
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(400):
            st2 = bad.step(st2, rest)
    assert not np.isfinite(st2.energy) or st2.energy > 1e6 * e0


def _series(x, t, terms=400):
    k = np.arange(terms)[:, None]
    lam = (2 * k + 1) * math.pi / 2
    return np.sum(4 * (-1) ** k / ((2 * k + 1) * math.pi) * np.cos(lam * x) * np.exp(-lam**2 * t), axis=0)


def test_lattice_diffusion_converges_at_second_order():
    """Slab 0 < x < 1, c = 1 initially, c = 0 at x = 1, no flux at x = 0: the particle
    graph's finite volumes against the Fourier series, dt ~ h^2."""
    errs, hs = [], []
    for n in (8, 16, 32, 64):
        x, cells, _, _ = regular_block(n, 1)
        x = x / n
        cells = np.array(cells)
        G = conductance(x, cells, 1.0)
        V = dual_volumes(x, cells, len(x))
        bnd = np.where(np.isclose(x[:, 0], 1.0))[0]
        c = np.ones(len(x))
        c[bnd] = 0.0
        T, steps = 0.1, int(round(0.1 / (0.2 / n**2)))
        for _ in range(steps):
            c = diffuse(c * V, V, G, T / steps, bnd, np.zeros(len(bnd)))
        errs.append(np.abs(c - _series(x[:, 0], T)).max())
        hs.append(1 / n)
    rate = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    print(f"lattice diffusion: max errors {errs}, rate {rate:.3f}")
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
