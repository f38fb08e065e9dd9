"""Chemo-electro-mechanical model against exact results: statistical swelling equilibrium and
Donnan values of the diluted charge, fixed-charge conservation, an eigen-pressure's
homogeneous expansion, the mechanics block's convergence rate, nothing moves without a salt
change, clamping, serial = parallel."""

import json
import math

import numpy as np
import pytest

import closed_forms as ref
from conftest import run_cli, run_mpi, scene_toml
from gelfem import scene as scn
from gelfem.theory.swelling import BathIons, Material, prestretch

GEO = {
    1: {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "growth": 1.3, "bulk_size": 2.5e-4},
    2: {
        "dim": 2,
        "bath": [0.015, 0.015],
        "gel": [0.005, 0.005],
        "symmetry": "quarter",
        "growth": 1.6,
        "bulk_size": 5e-4,
    },
}


def scene(dim, **over):
    base = {
        "model": "chemo-electro-mechanical",
        "geometry": dict(GEO[dim]),
        "time": {"end": 3000.0, "scheme": "dG1", "tolerance": 1e-2},
        "output": {"xdmf": False, "png": False},
    }
    for k, v in over.items():
        base.setdefault(k, {}).update(v) if isinstance(v, dict) else base.__setitem__(k, v)
    return scn.parse(base)


def equilibrium(s, salt, stretch=1.0):
    from gelfem.fem import problem as ce
    from gelfem.fem.solvers.build import equilibrium_solver
    from gelfem.fem.mesh import load_mesh

    p = ce.build(s, load_mesh(s))
    ce.set_bath(p, salt)
    ce.donnan_guess(p, salt, stretch)
    sol = equilibrium_solver(p)
    res = sol.solve()
    sol.destroy()
    assert res.converged, res
    return p


def gel_integrals(p):
    from mpi4py import MPI

    from gelfem.fem.blocks import network as mechanics
    from gelfem.fem.forms import npp as npp_forms
    from gelfem.fem.output import probes

    dx, _, _ = npp_forms.measures(p.smesh.mesh, p.smesh.cell_tags, p.data, True, 1)
    f = mechanics.gel_forms(p, dx)
    return {k: probes.integrate(v, MPI.COMM_WORLD) for k, v in f.items()}


def centre(p):
    from gelfem.fem.output.probes import NodeProbe

    v = NodeProbe(p.W1, np.zeros(p.nd)).values(p.w1, p.nf)
    return np.exp(v[: p.ns]) * p.scales.concentration


# (dim, salt, network, tolerance on Q): each tolerance ~10x the measured agreement
FREE = [
    (1, "NaCl", "neo-hookean", 3e-6),  # measured 2.8e-7
    (1, "CaCl2", "neo-hookean", 6e-7),  # 5.5e-8
    (1, "Na2SO4", "neo-hookean", 1e-6),  # 1.0e-7
    (1, "CaCl2", "flory-rehner", 4e-7),  # 3.6e-8
    (2, "CaCl2", "neo-hookean", 3e-6),  # 2.4e-7
    (2, "Na2SO4", "neo-hookean", 4e-6),
]  # 4.3e-7


@pytest.mark.parametrize("dim,salt,network,tol", FREE)
def test_free_swelling_against_the_hand_stress_balance(dim, salt, network, tol):
    """The FE gel's equilibrium in the final bath against the stress balance and Donnan roots
    written in the test (closed_forms), not gelfem's free_stress or donnan_state."""
    s = scene(dim, species=ref.species(salt), gel={"network": network})
    Q_ref, _ = ref.swelling(salt, 2.0, 1.0, 2.0, dim, network=network)
    p = equilibrium(s, 1.0, Q_ref ** (1 / dim))
    g = gel_integrals(p)
    Q = g["volume"] / g["volume0"]
    assert Q_ref > 1.009
    assert Q == pytest.approx(Q_ref, rel=tol)
    c_gel, _ = ref.salt_donnan(salt, 1.0, 2.0 / Q_ref)  # Donnan of the diluted charge
    assert centre(p) == pytest.approx(c_gel, rel=5e-7)  # measured <= 5e-8
    assert g["fixed_charge"] == pytest.approx(g["fixed_charge0"], rel=1e-12)


def test_reference_state_holds_for_any_salt_but_the_double_layer():
    """No salt change: the gel stays in its reference state (the prestretch of the general
    Donnan pressure) up to the Debye layer's own strain, which is O(Debye length / gel size):
    |V/V0 - 1| = 2.3e-8 in CaCl2 and it doubles when the Debye length doubles (permittivity
    x 4), so it is the double layer, not the reference state (0.9736 before issue 11)."""
    dev = []
    for k in (1.0, 4.0):
        s = scene(1, species=ref.species("CaCl2"), physics={"permittivity_scaling": k})
        g = gel_integrals(equilibrium(s, 2.0))
        dev.append(g["volume"] / g["volume0"] - 1.0)
    assert abs(dev[0]) < 5e-8  # measured 2.34e-8
    assert dev[1] / dev[0] == pytest.approx(2.0, rel=2e-3)  # measured 2.0000


def test_eigen_pressure_gives_the_homogeneous_expansion():
    """Ions decoupled, a prescribed pressure: the gel expands homogeneously by the stretch that
    the hand-written stress balance gives (plane strain, NaCl reference state)."""
    p_e = 3000.0
    s = scene(2, mechanics={"couple_ions": False, "eigen_pressure": p_e})
    lam, l0 = ref.eigen_stretch_plane_strain(p_e)
    p = equilibrium(s, 2.0)
    g = gel_integrals(p)
    assert g["volume"] / g["volume0"] == pytest.approx(lam**2, rel=1e-5)
    # homogeneous: every gel node is displaced by (lam - 1) X
    x = p.W1.tabulate_dof_coordinates()[:, :2]
    d = p.w1.x.array.reshape(-1, p.nf)[:, p.ns + 1 :] * p.data.length
    inside = np.all(np.abs(x) <= 0.0025 * (1 + 1e-12), axis=1)
    err = np.abs(d[inside] - (lam - 1) * x[inside]).max()
    assert err < 1e-4 * (lam - 1) * 0.0025  # measured 1.6e-5


def exact_displacement(x, y, sin):
    """Manufactured displacement, written once for UFL (sin = ufl.sin) and numpy."""
    return 0.08 * sin(math.pi * x) * y, 0.05 * x * x * sin(math.pi * y)


def test_mechanics_block_converges_at_rate_two():
    """Manufactured displacement on a unit square with the gel energy and a pressure: the
    residual of ``mech_forms`` with the body force -Div P(d_exact); P1 L2 error rate 2."""
    import ufl
    from dolfinx import fem, mesh as dmesh
    from mpi4py import MPI

    from gelfem import compat
    from gelfem.fem.forms import mech as mech_forms
    from gelfem.fem.solvers.newton import NewtonSolver

    mat = Material(1e4, 0.5, 0.02, 1.8e-5, 293.0)
    l0 = prestretch(mat, 2.0, BathIons((1, -1), (2.0, 2.0), (2.0, 2.0)))
    p_ref = 8.314462618 * 293.0 * 2.0
    errors, hs = [], []
    for n in (8, 16, 32, 64):
        m = dmesh.create_unit_square(MPI.COMM_WORLD, n, n, dmesh.CellType.quadrilateral)
        V = compat.function_space(m, compat.element("Lagrange", "quadrilateral", 1, (2,)))
        d, v = fem.Function(V), ufl.TestFunction(V)
        X = ufl.SpatialCoordinate(m)
        d_ex = ufl.as_vector(exact_displacement(X[0], X[1], ufl.sin))
        pressure = fem.Constant(m, 0.4)

        def P(u):
            F = mech_forms.deformation_gradient(u, 1.0, 2)
            return mech_forms.network_stress(F, mat, l0, p_ref, 2) - pressure * ufl.det(F) * ufl.inv(F).T

        body = -ufl.div(P(d_ex))
        dx = ufl.dx(metadata={"quadrature_degree": 4})
        F_d = mech_forms.deformation_gradient(d, 1.0, 2)
        r = (
            mech_forms.gel_balance(
                F_d, mech_forms.network_stress(F_d, mat, l0, p_ref, 2), pressure, v, 1.0, dx
            )
            - ufl.inner(body, v) * dx
        )
        g = fem.Function(V)
        g.interpolate(lambda x: np.vstack(exact_displacement(x[0], x[1], np.sin)))
        m.topology.create_connectivity(1, 2)
        facets = dmesh.exterior_facet_indices(m.topology)
        bc = fem.dirichletbc(g, compat.locate_dofs_topological(V, 1, facets))
        sol = NewtonSolver(r, d, [bc])
        res = sol.solve()
        sol.destroy()
        assert res.converged
        e = compat.form(ufl.inner(d - d_ex, d - d_ex) * ufl.dx(metadata={"quadrature_degree": 6}))
        errors.append(math.sqrt(m.comm.allreduce(fem.assemble_scalar(e), op=MPI.SUM)))
        hs.append(1.0 / n)
    rate = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    assert rate == pytest.approx(2.0, abs=0.1), (rate, errors)


def _write(tmp_path, s_dict, name="s.toml"):
    f = tmp_path / name
    f.write_text(scene_toml(s_dict))
    return f


def _scene_dict(dim, **over):
    base = {
        "model": "chemo-electro-mechanical",
        "geometry": dict(GEO[dim]),
        "bath": {"salt_initial": 2.0, "salt": 1.0},
        "time": {"end": 3000.0, "scheme": "dG1", "tolerance": 1e-2, "dt_max": 400.0},
        "output": {"xdmf": False, "png": False},
    }
    for k, v in over.items():
        base.setdefault(k, {}).update(v) if isinstance(v, dict) else base.__setitem__(k, v)
    return base


def _run(tmp_path, d, name):
    f = _write(tmp_path, d, name + ".toml")
    p = run_cli(["run", f, "--out", tmp_path / name])
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    return json.loads((tmp_path / name / "summary.json").read_text())


@pytest.mark.parametrize("salt", ["NaCl", "CaCl2"])
def test_instant_model_1d_jumps_then_settles_at_equilibrium_and_conserves_fixed_charge(tmp_path, salt):
    """mechanics.solvent = "instant" (the default): the solvent follows at once, so the ions
    trapped at t = 0+ swell the gel to ~1.19 before they diffuse out (the solvent's pace:
    tests/test_solvent.py)."""
    s = _run(tmp_path, _scene_dict(1, species=ref.species(salt)), "free")
    assert s["solvent"] == "instant" and s["permeability"] is None
    Q_ref, _ = ref.swelling(salt, 2.0, 1.0, 2.0, 1)
    assert s["statistical"]["swelling_ratio"] == pytest.approx(Q_ref, rel=1e-11)
    assert s["swelling_ratio"] == pytest.approx(Q_ref, rel=TRANSIENT_TOL[salt])
    assert s["swelling_ratio_max"] > s["swelling_ratio"] + 0.1  # trapped ions at t = 0+
    assert s["swelling_monotone"] is False
    assert s["fixed_charge_change"] < 1e-10
    names = [n for n, _ in ref.SALTS[salt][0]]
    c_gel, _ = ref.salt_donnan(salt, 1.0, 2.0 / s["swelling_ratio"])
    assert [s["gel_center"][n] for n in names] == pytest.approx(c_gel, rel=3e-5)  # <= 2.8e-6
    assert s["gel_center"][names[0]] < s["statistical"]["fixed_domain"][names[0]]
    assert s["species_totals_change"] != [0.0, 0.0]  # open bath: ions leave


TRANSIENT_TOL = {"NaCl": 3e-6, "CaCl2": 6e-6}  # measured 2.6e-7 and 6.4e-7 (dG1, tol 1e-2)


def test_zero_salt_change_nothing_moves(tmp_path):
    s = _run(
        tmp_path,
        _scene_dict(1, bath={"salt": 2.0}, time={"end": 100.0}, species=ref.species("CaCl2")),
        "still",
    )
    assert s["max_displacement_change"] < 1e-12 * 0.0025
    assert s["swelling_ratio"] == pytest.approx(1.0, abs=5e-8)  # double layer only: 2.3e-8


@pytest.mark.parametrize("boundary", ["walls", "clamped"])
def test_gel_held_in_x_cannot_swell_in_1d(boundary):
    g = gel_integrals(equilibrium(scene(1, mechanics={"boundary": boundary}), 1.0))
    assert g["volume"] / g["volume0"] == pytest.approx(1.0, abs=1e-12)


def test_gel_between_walls_swells_uniaxially():
    """Frictionless walls at x = +-gel/2: the plane-strain gel can only stretch in y, which
    is the statistical theory's uniaxial (dim = 1) equilibrium."""
    s = scene(2, mechanics={"boundary": "walls"})
    p = equilibrium(s, 1.0)
    g = gel_integrals(p)
    Q_uni, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=1)
    assert g["volume"] / g["volume0"] == pytest.approx(Q_uni, rel=1e-4)
    x = p.W1.tabulate_dof_coordinates()[:, :2]
    d = p.w1.x.array.reshape(-1, p.nf)[:, p.ns + 1 :]
    face = np.isclose(x[:, 0], 0.0025, rtol=0, atol=1e-12) & (x[:, 1] <= 0.0025)
    assert face.sum() > 3 and np.abs(d[face, 0]).max() == 0.0 and np.abs(d[face, 1]).max() > 0


def test_bad_mechanics_input_is_named():
    with pytest.raises(scn.SceneError, match="mechanics.eigen_pressure"):
        scene(1, mechanics={"eigen_pressure": 10.0})
    with pytest.raises(scn.SceneError, match="mechanics.boundary"):
        scene(1, mechanics={"boundary": "glued"})


@pytest.mark.mpi
@pytest.mark.parametrize("dim,end,salt", [(1, 3000.0, "CaCl2"), (2, 0.02, "NaCl")])
def test_serial_equals_two_ranks(tmp_path, dim, end, salt):
    d = _scene_dict(dim, time={"end": end}, species=ref.species(salt))
    ser = _run(tmp_path, d, "ser")
    f = _write(tmp_path, d, "par.toml")
    run_mpi(["-m", "gelfem.cli", "run", f, "--out", tmp_path / "par"])
    par = json.loads((tmp_path / "par" / "summary.json").read_text())
    assert par["steps"] == ser["steps"]
    for key in ("swelling_ratio", "swelling_ratio_max", "max_displacement", "gel_center_fixed_charge"):
        assert par[key] == pytest.approx(ser[key], rel=1e-8), key
    for n, _ in ref.SALTS[salt][0]:
        assert par["gel_center"][n] == pytest.approx(ser["gel_center"][n], rel=1e-8)
