"""Newton's step test on the estimated error of the iterate (fem.newton): the last update
times rho / (1 - rho). Checked on the exact tail of a geometric sequence, and on a modified
Newton solve of a small nonlinear problem against its fully converged solution: the error
at the stop is below stol |x| and the stop comes earlier than PETSc's plain step test."""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI
from petsc4py import PETSc

from gelfem import compat
from gelfem.fem.newton import NewtonSolver, estimated_error


@pytest.mark.parametrize("r", [0.05, 0.3, 0.49])
def test_estimate_is_the_geometric_tail(r):
    # updates r^k: the error after update k is sum_{j > k} r^j = r^(k+1) / (1 - r)
    for k in range(1, 6):
        tail = r ** (k + 1) / (1 - r)
        assert estimated_error(r ** (k - 1), r**k) == pytest.approx(tail, rel=1e-13)


def test_estimate_never_exceeds_the_update():
    assert estimated_error(None, 0.3) == 0.3  # no contraction measured yet
    assert estimated_error(0.2, 0.3) == 0.3  # growing updates
    assert estimated_error(1.0, 0.8) == 0.8  # rho > 1/2: rho/(1-rho) > 1, capped


C3, S0 = 3.0, 30.0  # -u'' + C3 u^3 = S0 sin(3x) on (0, 1), u = 0 at both ends


def _problem(n=64):
    msh = mesh.create_interval(MPI.COMM_WORLD, n, [0.0, 1.0])
    V = compat.function_space(msh, compat.element("Lagrange", compat.cell_name(msh), 1))
    u, v = fem.Function(V), ufl.TestFunction(V)
    x = ufl.SpatialCoordinate(msh)
    F = (ufl.inner(ufl.grad(u), ufl.grad(v)) + C3 * u**3 * v - S0 * ufl.sin(3.0 * x[0]) * v) * ufl.dx
    facets = mesh.locate_entities_boundary(msh, 0, lambda p: np.isclose(p[0], 0.0) | np.isclose(p[0], 1.0))
    bc = fem.dirichletbc(PETSc.ScalarType(0.0), compat.locate_dofs_topological(V, 0, facets), V)
    return u, F, bc


def _solve(stol, reuse, plain=False, start=None):
    u, F, bc = _problem()
    if start is not None:
        u.x.array[:] = start
    s = NewtonSolver(F, u, [bc], rtol=1e-300, atol=1e-300, max_it=200, stol=stol)
    s.reuse = reuse  # True: the Jacobian at the first guess for every step (linear convergence)
    if plain:
        s.snes.setConvergenceTest("default")
    res = s.solve()
    x = u.x.array.copy()
    s.destroy()
    return res, x


def test_modified_newton_stops_at_the_estimated_error():
    ref_res, ref = _solve(1e-15, reuse=False)
    assert ref_res.converged
    stol = 1e-6  # modified Newton from 0.8 x the solution: contraction ~0.3 per step
    res, x = _solve(stol, reuse=True, start=0.8 * ref)
    plain, x_plain = _solve(stol, reuse=True, plain=True, start=0.8 * ref)
    assert res.converged and plain.converged
    err = np.linalg.norm(x - ref) / np.linalg.norm(ref)
    # the promise: the iterate's error below stol |x| (measured 4.9e-7), reached with fewer
    # updates than the plain test |update| < stol |x| needs (measured 11 against 12)
    assert 1e-8 < err < stol
    assert res.iterations < plain.iterations
    assert np.linalg.norm(x_plain - ref) / np.linalg.norm(ref) < err
