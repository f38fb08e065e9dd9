"""Manufactured solutions: measured spatial (P1, P2) and temporal (dG(0), dG(1)) rates.

One exact solution, written once for numpy and UFL (pass the maths module), nondimensional
on X = x/L in [0, 2] with ell^2 ~ 0.1 (declared permittivity scaling), so that every term of
Nernst-Planck-Poisson matters."""

import math

import numpy as np
import pytest
import ufl

from gelfem import scene as scn

A = (0.3, -0.2)  # amplitudes of ln c for Na, Cl
B = 0.5  # amplitude of phi
Z = (1, -1)
DIFF = (1.0, 0.5)  # m^2/s: D_Na, D_Cl (D_ref = 1)
FIXED = 0.5  # nondimensional fixed charge


def g_time(t, m, steady):
    return 1.0 + 0.0 * t if steady else 1.0 + 0.5 * m.sin(2.0 * t)


def exact(X, t, m, steady=False, shape="sine"):
    """(u_Na, u_Cl, phi) with u = ln c (nondimensional); ``shape`` "sine" (sin(pi X/2)) or
    "parabola" (X (2 - X), in the P2 space: no spatial error), both 0 at X = 0 and 2."""
    p = m.sin(math.pi * X / 2) if shape == "sine" else X * (2 - X)
    s = p * g_time(t, m, steady)
    return A[0] * s, A[1] * s, B * s


def _scene(degree, scheme):
    return scn.parse(
        {
            "model": "chemo-electric",
            "geometry": {"dim": 1, "bath": [2.0], "gel": [1.0], "symmetry": "half"},
            "gel": {"fixed_charge": FIXED},
            "bath": {"salt_initial": 1.0, "salt": 1.0},
            "species": [{"name": "Na", "z": 1, "D": DIFF[0]}, {"name": "Cl", "z": -1, "D": DIFF[1]}],
            "physics": {"permittivity_scaling": 1.35e14},
            "time": {"scheme": scheme},
            "numerics": {"degree": degree, "newton_rtol": 1e-12},
        }
    )


def _unit_mesh(n):
    from dolfinx import mesh
    from mpi4py import MPI
    from gelfem.fem.mesh import SceneMesh

    m = mesh.create_interval(MPI.COMM_WORLD, n, [0.0, 1.0])
    tdim = m.topology.dim
    m.topology.create_connectivity(tdim - 1, tdim)
    ncell = m.topology.index_map(tdim).size_local + m.topology.index_map(tdim).num_ghosts
    cells = np.arange(ncell, dtype=np.int32)
    ct = mesh.meshtags(m, tdim, cells, np.full(ncell, 1, dtype=np.int32))
    facets = mesh.locate_entities_boundary(m, tdim - 1, lambda x: np.isclose(x[0], 0) | np.isclose(x[0], 1))
    ft = mesh.meshtags(
        m, tdim - 1, np.sort(facets).astype(np.int32), np.full(len(facets), 12, dtype=np.int32)
    )
    return SceneMesh(m, ct, ft, debye=1.0, h_min=1.0 / n, cells=n)


def _sources_factory(prob, steady, shape="sine"):
    from gelfem.fem.stepping.dg_time import slab

    L = prob.scales.length
    ell2 = prob.data.ell2
    x = ufl.SpatialCoordinate(prob.smesh.mesh)
    X = x[0] / L
    sl = slab(prob.q)
    D = prob.data.D

    def factory(t_const, dt_const):
        def sources(i):
            T = ufl.variable(t_const + sl.nodes[i] * dt_const)
            u1, u2, phi = exact(X, T, ufl, steady, shape)
            us = (u1, u2)
            cs = [ufl.exp(u) for u in us]
            gradn = lambda f: L * ufl.grad(f)  # noqa: E731
            divn = lambda F: L * ufl.div(F)  # noqa: E731
            f = [
                ufl.diff(cs[a], T) - divn(D[a] * cs[a] * (gradn(us[a]) + Z[a] * gradn(phi))) for a in range(2)
            ]
            rho = Z[0] * cs[0] + Z[1] * cs[1] - FIXED
            gp = -ell2 * divn(gradn(phi)) - rho
            return f, gp

        return sources

    return factory


def _set_exact(prob, t, steady, shape="sine"):
    X = prob.W1.tabulate_dof_coordinates()[:, 0] / prob.scales.length
    arr = prob.w1.x.array.reshape(-1, 3)
    for k, v in enumerate(exact(X, t, np, steady, shape)):
        arr[:, k] = v
    prob.w1.x.scatter_forward()


def _solve(n, degree, scheme, steps, T, steady, shape="sine"):
    from gelfem.fem import problem as ce
    from gelfem.fem.stepping.march import march

    s = _scene(degree, scheme)
    prob = ce.build(s, _unit_mesh(n))
    _set_exact(prob, 0.0, steady, shape)
    dt = T / steps * prob.scales.time
    for st in march(
        prob,
        T * prob.scales.time,
        dt,
        dt,
        1.0,
        steps + 1,
        sources_factory=_sources_factory(prob, steady, shape),
        fixed_dt=True,
        reuse=False,
    ):
        pass
    return prob


def _l2_error(prob, T, steady):
    from dolfinx import fem
    from mpi4py import MPI

    x = ufl.SpatialCoordinate(prob.smesh.mesh)
    ex = exact(x[0] / prob.scales.length, T, ufl, steady)
    err = sum((prob.w1[k] - ex[k]) ** 2 for k in range(3)) * ufl.dx(metadata={"quadrature_degree": 8})
    val = fem.assemble_scalar(fem.form(err))
    return math.sqrt(prob.smesh.mesh.comm.allreduce(val, op=MPI.SUM))


@pytest.mark.parametrize("degree,expected", [(1, 2.0), (2, 3.0)])
def test_spatial_rate(degree, expected):
    ns = [8, 16, 32, 64]
    errs = []
    for n in ns:
        prob = _solve(n, degree, "dG0", 3, 1e4, steady=True)
        errs.append(_l2_error(prob, 0.0, steady=True))
    rate = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    print(f"P{degree}: L2 errors {errs}, fitted rate {rate:.3f}")
    assert rate == pytest.approx(expected, abs=0.25), (errs, rate)


def _end_values(prob):
    return prob.w1.x.array.reshape(-1, 3).copy()


# a self-convergence check (against a dG(2) run of the same code) on the sine solution, whose
# spatial error is not zero; dG(0) is checked against the exact solution only (below)
@pytest.mark.parametrize("scheme,expected", [("dG1", 3.0)])
def test_temporal_rate_at_slab_ends(scheme, expected):
    n, T = 24, 1.0
    ref = _end_values(_solve(n, 2, "dG2", 128, T, steady=False))
    steps = [8, 16, 32, 64] if scheme == "dG1" else [16, 32, 64, 128]
    errs = [np.abs(_end_values(_solve(n, 2, scheme, k, T, steady=False)) - ref).max() for k in steps]
    rate = -np.polyfit(np.log(steps), np.log(errs), 1)[0]
    print(f"{scheme}: slab-end errors {errs}, fitted rate {rate:.3f}")
    assert rate == pytest.approx(expected, abs=0.25), (errs, rate)
    # and the converged solution is the exact one (spatial error only)
    prob = _solve(n, 2, "dG2", 32, T, steady=False)
    assert _l2_error(prob, T, steady=False) < 1e-4


def _nodal_error(prob, T, shape):
    """Largest slab-end nodal error against the exact solution (every field, every dof)."""
    from mpi4py import MPI

    X = prob.W1.tabulate_dof_coordinates()[:, 0] / prob.scales.length
    ex = np.column_stack(exact(X, T, np, False, shape))
    err = float(np.abs(_end_values(prob) - ex).max())
    return prob.smesh.mesh.comm.allreduce(err, op=MPI.MAX)


@pytest.mark.parametrize(
    "scheme,steps,expected", [("dG0", (8, 16, 32, 64), 1.0), ("dG1", (32, 64, 128), 3.0)]
)
def test_temporal_rate_against_the_exact_solution(scheme, steps, expected):
    """The exact solution X (2 - X) g(t) lies in the P2 space at every time, so the Galerkin
    solution has no spatial error (up to quadrature: 3.6e-8 here, 5e-6 on 4 cells) and its
    slab-end error against the exact solution is the time discretisation's alone: dG(0)
    (backward Euler) first order, dG(1) third (Radau IIA: the Radau nodes and weights of
    dg_time; its error ratios per halving, 7.28, 7.64, 7.82, approach 8 from below)."""
    n, T = 32, 1.0
    errs = [
        _nodal_error(_solve(n, 2, scheme, k, T, steady=False, shape="parabola"), T, "parabola") for k in steps
    ]
    rate = -np.polyfit(np.log(steps), np.log(errs), 1)[0]
    print(f"{scheme}: slab-end errors against the exact solution {errs}, fitted rate {rate:.3f}")
    assert rate == pytest.approx(expected, abs=0.1), (errs, rate)  # measured 1.004, 2.950
