"""Discrete elements in 3D (hexahedral Hrennikoff lattice, 3D corotational beams) and the
Timoshenko option: calibration, exact beam theory, patch test, energy, critical step, lattice
diffusion, free swelling against the statistical theory, same mesh as the FE model."""

import json

import numpy as np
import pytest

import closed_forms as ref
from conftest import run_cli
from de_checks import diffusion_rate, energy_and_blowup, patch_expansion
from gelfem import scene as scn
from gelfem.de import model as dem
from gelfem.de.beams import BeamSet, stiffness_matrix
from gelfem.de.beams3d import beam_forces3, stiffness_fd
from gelfem.de.calibrate import bending_pair, block_moduli, calibrate, regular_block
from gelfem.de.chemistry import conductance
from gelfem.de.lattice import from_msh
from gelfem.geometry.build import write_msh

CUBE = {
    "model": "discrete-element",
    "geometry": {
        "dim": 3,
        "bath": [0.015] * 3,
        "gel": [0.005] * 3,
        "symmetry": "eighth",
        "interface_size": 5e-4,
        "bulk_size": 5e-4,
        "cells": "quad",
    },
    "time": {"end": 1000.0},
    "discrete": {"chem_steps": 20},
    "output": {"png": False},
}


@pytest.fixture(scope="module")
def cube(tmp_path_factory):
    s = scn.parse(CUBE)
    f = tmp_path_factory.mktemp("de3") / "cube.msh"
    write_msh(s, f)
    lat = from_msh(f)
    return s, f, lat, dem.build(s, lat)


@pytest.mark.parametrize("timoshenko", [False, True])
def test_calibrated_3d_lattice_has_target_E_and_nu(timoshenko):
    E, nu = 2.4e4, 0.3
    alpha, gamma = calibrate(E, nu, 3, timoshenko)
    E_l, nu_l = block_moduli(alpha * E, gamma, n=8, dim=3, nu=nu, timoshenko=timoshenko)
    assert E_l == pytest.approx(E, rel=0.05)  # a larger block than calibrated on
    assert nu_l == pytest.approx(nu, rel=0.05)


def test_timoshenko_cantilever_is_the_exact_beam_theory():
    """One beam clamped at i, transverse force at j: Euler-Bernoulli tip deflection
    P L^3 / 3EI, Timoshenko times (1 + Phi/4), Phi = 12 EI/(kappa G A L^2)."""
    L, ka, kb, nu = 2.0, 50.0, 3.0, 0.3
    x = np.array([[0.0, 0.0], [L, 0.0]])
    tips = {}
    for timo in (False, True):
        k1, k2 = bending_pair(np.array([kb]), np.array([ka]), np.array([L]), nu, timo)
        b = BeamSet(np.array([0]), np.array([1]), x[1:] - x[:1], np.array([ka]), k1, 2, kc=k2)
        K = stiffness_matrix(b, x).toarray()[3:, 3:]
        tips[timo] = np.linalg.solve(K, [0.0, 1.0, 0.0])[1]
    EI = kb * L / 2
    GA = ka * L / (2 * (1 + nu))  # EA = k_a L, G = E / (2 (1 + nu))
    Phi = 12 * EI / ((5 / 6) * GA * L**2)
    assert tips[False] == pytest.approx(L**3 / (3 * EI), rel=1e-12)
    assert tips[True] / tips[False] == pytest.approx(1 + Phi / 4, rel=1e-12)


def test_3d_stiffness_is_the_derivative_of_the_forces(cube):
    s, _, lat, m = cube
    K = stiffness_fd(m.beams, lat.x0)
    assert abs(K - K.T).max() < 1e-6 * abs(K).max()
    rng = np.random.default_rng(1)
    du = 1e-6 * lat.L0.min() * rng.standard_normal((lat.n, 3))
    dth = 1e-6 * rng.standard_normal((lat.n, 3))
    F, M, _ = beam_forces3(m.beams, lat.x0 + du, dth, lat.L0)
    lin = -(K @ np.hstack([du, dth]).ravel()).reshape(-1, 6)
    assert np.abs(np.hstack([F, M]) - lin).max() < 1e-4 * np.abs(lin).max()


def test_3d_patch_uniform_eigenstrain_uniform_expansion(cube):
    s, _, lat, m = cube
    patch_expansion(m, lat)


def test_3d_energy_conserved_and_blowup_above_critical(cube):
    s, _, lat, m = cube
    energy_and_blowup(m, lat, theta_noise=1e-5)


def test_3d_lattice_diffusion_conserves_and_converges_at_second_order():
    x, cells, _, _ = regular_block(3, 2, 2)
    G = conductance(x, cells, 2.0)
    assert np.allclose(np.asarray(G.sum(axis=0)).ravel(), 0.0, atol=1e-12)
    rate = diffusion_rate(lambda n: regular_block(n, 1, 1)[:2], (8, 16, 32))
    assert rate == pytest.approx(2.0, abs=0.1)


# beam, salt, tolerances on Q and on the centre's ions; measured with 40 chemical steps
# (the staggered coupling's lag): Q 3.6e-6, 5.1e-8, 1.9e-6; ions 5.7e-6, 3.2e-7, 7.5e-6
FREE_3D = [
    ("euler-bernoulli", "CaCl2", 3.6e-5, 5.7e-5),
    ("timoshenko", "NaCl", 5e-7, 3.2e-6),
    ("euler-bernoulli", "Na2SO4", 1.9e-5, 7.5e-5),
]


@pytest.mark.parametrize("beam,salt,tol_q,tol_c", FREE_3D)
def test_3d_free_swelling_is_the_statistical_ratio(tmp_path, cube, beam, salt, tol_q, tol_c):
    """Against the stress balance written in the test (closed_forms)."""
    s, f, _, _ = cube
    sp = [f'[[species]]\nname = "{d["name"]}"\nz = {d["z"]}\nD = 1e-7' for d in ref.species(salt)]
    text = "\n".join(
        [
            'model = "discrete-element"',
            "[geometry]",
            "dim = 3",
            f'mesh = "{f}"',
            'symmetry = "eighth"',
            "bath = [0.015, 0.015, 0.015]",
            "gel = [0.005, 0.005, 0.005]",
            "[time]",
            "end = 1000.0",
            "[discrete]",
            "chem_steps = 40",
            f'beam = "{beam}"',
        ]
        + sp
    )
    (tmp_path / "s.toml").write_text(text + "\n")
    p = run_cli(["run", tmp_path / "s.toml", "--out", tmp_path / "out"])
    assert p.returncode == 0, p.stderr[-3000:]
    r = json.loads((tmp_path / "out" / "summary.json").read_text())
    Q, _ = ref.swelling(salt, 2.0, 1.0, 2.0, dim=3)
    assert r["swelling_ratio"] == pytest.approx(Q, rel=tol_q)
    names = [n for n, _ in ref.SALTS[salt][0]]
    c_gel, _ = ref.salt_donnan(salt, 1.0, 2.0 / Q)  # the statistical state
    assert [r["gel_center"][n] for n in names] == pytest.approx(c_gel, rel=tol_c)
    assert r["fixed_charge_moles_change"] < 1e-12
    assert r["mesh"]["particles"] == 216
    import meshio

    with meshio.xdmf.TimeSeriesReader(str(tmp_path / "out" / "particles.xdmf")) as rd:
        pts, cells = rd.read_points_cells()
        assert cells[0].type == "hexahedron"
        _, pd, _ = rd.read_data(rd.num_steps - 1)
        assert np.abs(pd["displacement [m]"][:, 2]).max() > 1e-5


def test_3d_particles_are_the_fe_gel_vertices(cube):
    from mpi4py import MPI

    from gelfem import compat
    from gelfem.fem.mesh import load_mesh
    from gelfem.geometry.box import GROUPS

    s, f, lat, _ = cube
    sm = load_mesh(s.with_(model="chemo-electric", geometry={"mesh": str(f)}), MPI.COMM_WORLD)
    gel_cells = sm.cell_tags.find(GROUPS["gel"])
    nodes = np.unique(compat.cell_geometry_dofs(sm.mesh)[gel_cells])
    assert MPI.COMM_WORLD.size > 1 or len(nodes) == lat.n
