"""Discrete element model: calibration, patch test, energy, critical step, lattice diffusion,
fixed charge, free swelling against the statistical theory, same mesh as the FE model."""

import json

import numpy as np
import pytest

import closed_forms as ref
from conftest import ROOT, run_cli
from de_checks import diffusion_errors, diffusion_rate, energy_and_blowup, patch_expansion
from gelfem import scene as scn
from gelfem.de import kernels
from gelfem.de import model as dem
from gelfem.de.calibrate import block_moduli, calibrate, regular_block
from gelfem.de.chemistry import conductance
from gelfem.de.lattice import from_msh
from gelfem.geometry.build import write_msh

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
    E_l, nu_l = block_moduli(alpha * E, gamma, n=24)  # a larger block than calibrated on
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
    assert rate == pytest.approx(2.0, abs=0.1)  # measured 1.97


@pytest.mark.parametrize("z,D", [((1, -1), (1.33, 2.03)), ((2, -1), (0.79, 2.03)), ((1, -2), (1.33, 1.07))])
def test_salt_diffuses_with_the_ambipolar_coefficient(z, D):
    """Both ions move (Nernst-Planck with the electroneutral diffusion potential): a salt of
    unequal diffusivities follows the slab series at D+ D- (z+ - z-)/(z+ D+ - z- D-), at
    second order, and every particle stays electroneutral."""
    hs, errs, charge = diffusion_errors(lambda n: regular_block(n, 1)[:2], (8, 16, 32), z, D)
    assert np.polyfit(np.log(hs), np.log(errs), 1)[0] == pytest.approx(2.0, abs=0.1)
    assert errs[-1] < 6e-4  # measured 4.0e-4 .. 4.8e-4
    assert charge < 1e-12


def test_lattice_is_the_hrennikoff_framework(fiber):
    """The beams are every cell edge once plus both diagonals of every quadrilateral (the
    neighbour list): on the fibre's quad mesh of the quarter gel (a disc: Euler's V - E + F =
    1) the edges number particles + cells - 1 and the diagonals 2 per cell; on a regular
    n x m block 2nm + n + m edges of length 1 and 2nm diagonals of length sqrt 2; in 3D
    (n^3 cubes) 3n(n+1)^2 edges and 6n^2(n+1) face diagonals."""
    _, _, lat, _ = fiber
    nc = len(lat.cells)
    assert int((~lat.diagonal).sum()) == lat.n + nc - 1
    assert int(lat.diagonal.sum()) == 2 * nc
    assert len(np.unique(np.sort(lat.beams, axis=1), axis=0)) == len(lat.beams)  # each once
    for n, m in ((3, 5), (8, 8)):
        x, _, beams, diag = regular_block(n, m)
        L = np.linalg.norm(x[beams[:, 1]] - x[beams[:, 0]], axis=1)
        assert (~diag).sum() == 2 * n * m + n + m and np.allclose(L[~diag], 1.0)
        assert diag.sum() == 2 * n * m and np.allclose(L[diag], np.sqrt(2))
    n = 3
    x, _, beams, diag = regular_block(n, n, n)
    L = np.linalg.norm(x[beams[:, 1]] - x[beams[:, 0]], axis=1)
    assert (~diag).sum() == 3 * n * (n + 1) ** 2 and np.allclose(L[~diag], 1.0)
    assert diag.sum() == 6 * n**2 * (n + 1) and np.allclose(L[diag], np.sqrt(2))


def test_conductance_conserves():
    x, cells, _, _ = regular_block(5, 4)
    G = conductance(x, cells, 2.0)
    assert np.allclose(np.asarray(G.sum(axis=0)).ravel(), 0.0, atol=1e-12)
    assert (G - G.T).nnz == 0 or abs(G - G.T).max() < 1e-12


def test_fiber_demo_swells_to_statistical_ratio(tmp_path):
    p = run_cli(["run", FIBER, "--out", tmp_path])
    assert p.returncode == 0, p.stderr[-3000:]
    assert "bath ions before t = 0: Na 2 mM, Cl 2 mM; after: Na 1 mM, Cl 1 mM" in p.stdout
    s = json.loads((tmp_path / "summary.json").read_text())
    Q, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=2)
    assert s["swelling_ratio"] == pytest.approx(Q, rel=5e-6)  # measured 5.7e-7
    assert s["fixed_charge_moles_change"] < 1e-12
    assert s["electroneutrality"] < 1e-12
    # the statistical state: the fixed charge diluted to c_A0 / Q, its Donnan ions (not the
    # run's own fixed_charge_center as the reference's input)
    assert s["fixed_charge_center"] == pytest.approx(2.0 / Q, rel=1e-5)  # reached 1.5e-6
    c_gel, _ = ref.salt_donnan("NaCl", 1.0, 2.0 / Q)
    assert [s["gel_center"]["Na"], s["gel_center"]["Cl"]] == pytest.approx(c_gel, rel=1e-5)  # 1.4e-6
    assert s["mechanical_step"] < s["critical_step"]
    assert s["force_kernel"] == kernels.choose()
    for f in (
        "particles.xdmf",
        "particles.h5",
        "particles.png",
        "outline.png",
        "swelling.png",
        "history.csv",
    ):
        assert (tmp_path / f).stat().st_size > 0
    import meshio

    with meshio.xdmf.TimeSeriesReader(str(tmp_path / "particles.xdmf")) as r:
        pts, _ = r.read_points_cells()
        assert r.num_steps == 3
        _, pd, _ = r.read_data(2)
        assert pd["displacement [m]"].shape == (len(pts), 3)
        assert np.abs(pd["displacement [m]"]).max() > 1e-5


def _fiber_scene(salt, **over):
    d = {
        "model": "discrete-element",
        "geometry": {"dim": 2, "mesh": str(ROOT / "meshes" / "fiber_quarter.msh"), "symmetry": "quarter"},
        "species": ref.species(salt),
        "time": {"end": 1000.0},
        "discrete": {"chem_steps": 40},
        "output": {"png": False},
    }
    for k, v in over.items():
        d.setdefault(k, {}).update(v)
    return scn.parse(d)


# salt, network, tolerance on Q, on the centre's ions (measured: Q 9.3e-6, 5.7e-6, 7.2e-7;
# ions 1.2e-5, 2.0e-5, 9e-7: the staggered coupling's lag, gone with discrete.coupling_passes)
FREE_2D = [
    ("CaCl2", "neo-hookean", 9e-5, 1.2e-4),
    ("Na2SO4", "neo-hookean", 5e-5, 2e-4),
    ("CaCl2", "flory-rehner", 7e-6, 9e-6),
]


@pytest.mark.parametrize("salt,network,tol_q,tol_c", FREE_2D)
def test_free_swelling_any_salt_against_the_hand_balance(tmp_path, salt, network, tol_q, tol_c):
    """2D DE free swelling in CaCl2 / Na2SO4 against the stress balance written in the test,
    outputs named by species."""
    from gelfem.de.runner import run

    r = run(_fiber_scene(salt, gel={"network": network}), tmp_path, log=lambda *a: None)
    Q, _ = ref.swelling(salt, 2.0, 1.0, 2.0, dim=2, network=network)
    assert r["swelling_ratio"] == pytest.approx(Q, rel=tol_q)
    names = [n for n, _ in ref.SALTS[salt][0]]
    c_gel, _ = ref.salt_donnan(salt, 1.0, 2.0 / Q)  # the statistical state
    assert [r["gel_center"][n] for n in names] == pytest.approx(c_gel, rel=tol_c)
    assert r["electroneutrality"] < 1e-12
    head = (tmp_path / "history.csv").read_text().splitlines()[0]
    assert all(f"gel_centre_{n} [mol/m^3]" in head for n in names)
    import meshio

    with meshio.xdmf.TimeSeriesReader(str(tmp_path / "particles.xdmf")) as rd:
        rd.read_points_cells()
        _, pd, _ = rd.read_data(0)
        assert {f"c_{n} [mol/m^3]" for n in names} <= set(pd)


@pytest.mark.parametrize("salt", ["CaCl2", "Na2SO4"])
def test_nothing_moves_without_a_salt_change(tmp_path, salt):
    from gelfem.de.runner import run

    r = run(
        _fiber_scene(salt, bath={"salt": 2.0}, discrete={"chem_steps": 10}), tmp_path, log=lambda *a: None
    )
    assert r["swelling_ratio"] == pytest.approx(1.0, abs=1e-11)  # measured 3.4e-13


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


@pytest.mark.parametrize("salt", ["NaCl", "CaCl2"])
def test_steady_state_with_a_fixed_charge_gradient_is_the_local_donnan_state(salt):
    """c_A(x) = 2 + 1.5 cos(pi x) on a bar, Donnan values at x = 1, unequal D: the steady state
    of the lattice Nernst-Planck step is each particle's own Donnan state (the polynomial root
    of closed_forms), so the diffusion potential carries the gradient of c_A. For a 1:1
    salt the edge flux vanishes exactly on Donnan states (round-off, measured 2e-12); for 2:1
    at second order (measured 3.4e-4, 8.5e-5, 2.1e-5)."""
    from gelfem.de.chemistry import nernst_planck_step
    from gelfem.de.lattice import dual_volumes
    from gelfem.de.model import boundary_values

    ions, stoich, _ = ref.SALTS[salt]
    z = [v for _, v in ions]
    errs = []
    for n in (8, 16, 32):
        x, cells, _, _ = regular_block(n, 1)
        x = x / n
        G, V = conductance(x, cells, 1.0), dual_volumes(x, cells, len(x))
        cA = 2.0 + 1.5 * np.cos(np.pi * x[:, 0])
        bnd = np.where(np.isclose(x[:, 0], 1.0))[0]
        c, _ = boundary_values(z, stoich, np.full(len(x), 2.0))
        c[0] = (cA - z[1] * c[1]) / z[0]  # electroneutral start
        c_b, y_b = boundary_values(z, stoich, cA[bnd])
        for _ in range(200):
            new, _ = nernst_planck_step(c * V, c, V, cA, G, z, (1.33, 2.03), 1e3, bnd, c_b, y_b)
            done = np.abs(new - c).max() < 1e-14
            c = new
            if done:
                break
        exact = np.array([ref.salt_donnan(salt, 1.0, a)[0] for a in cA]).T
        errs.append(np.abs(c - exact).max())
    if salt == "NaCl":
        assert max(errs) < 2e-11
    else:
        assert np.polyfit(np.log([1 / 8, 1 / 16, 1 / 32]), np.log(errs), 1)[0] == pytest.approx(2.0, abs=0.1)
        assert errs[-1] < 4e-5
