"""The initial equilibrium's Newton (``fem.driver``): with ``numerics.reuse_factorisation``
modified Newton on one Jacobian and its factors, and full Newton from the Donnan start if
that fails; the state equals full Newton's."""

import numpy as np
import pytest

from gelfem import scene as scn

GEO_1D = {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "growth": 1.3, "bulk_size": 5e-4}


def _problem(model, reuse=True):
    from gelfem.fem import problem as ce
    from gelfem.fem.mesh import load_mesh

    s = scn.parse(
        {
            "model": model,
            "geometry": GEO_1D,
            "bath": {"salt_initial": 2.0, "salt": 1.0},
            "numerics": {"reuse_factorisation": reuse},
            "output": {"xdmf": False, "png": False},
        }
    )
    p = ce.build(s, load_mesh(s))
    ce.set_bath(p, s.bath.salt_initial)
    ce.donnan_guess(p, s.bath.salt_initial)
    return s, p


def _equilibrium(model, reuse):
    from gelfem.fem.solvers.build import equilibrium_solver
    from gelfem.fem.driver import _solve_equilibrium

    s, p = _problem(model, reuse)
    eq = equilibrium_solver(p)
    res = _solve_equilibrium(eq, p, s)
    eq.destroy()
    return res, p.w1.x.array.copy()


@pytest.mark.parametrize("model", ["chemo-electric", "chemo-electro-mechanical"])
def test_modified_newton_equilibrium_takes_one_jacobian_and_equals_full_newton(model):
    mod, w_mod = _equilibrium(model, True)
    full, w_full = _equilibrium(model, False)
    assert mod.converged and full.converged
    assert mod.linear_solves == 1  # one Jacobian, one factorisation
    assert full.linear_solves == full.iterations  # every full Newton step a new one
    assert mod.iterations > full.iterations  # linear, not quadratic, convergence
    # both meet the residual tolerance 1e-10 (relative); measured 7e-11 (1D, both models)
    err = np.max(np.abs(w_mod - w_full)) / np.max(np.abs(w_full))
    assert err < 1e-9, err


def test_failed_modified_newton_falls_back_to_full_newton_from_the_donnan_start():
    from gelfem.fem.solvers.build import equilibrium_solver
    from gelfem.fem.solvers.newton import NewtonResult
    from gelfem.fem.driver import _solve_equilibrium

    s, p = _problem("chemo-electric")
    eq = equilibrium_solver(p)
    calls = []

    class Flaky:
        """The real solver, whose modified Newton fails and leaves garbage behind."""

        reuse = True

        def refresh(self):
            eq.refresh()

        def solve(self):
            calls.append(self.reuse)
            if self.reuse:
                p.w1.x.array[:] = 1e3  # exp(1e3): full Newton cannot start from here
                return NewtonResult(False, 50, -5, 1, (1,))
            eq.reuse = self.reuse
            return eq.solve()

    res = _solve_equilibrium(Flaky(), p, s)
    w = p.w1.x.array.copy()
    eq.destroy()
    assert calls == [True, False]  # modified, then full Newton
    assert res.converged and res.iterations > 50 and res.linear_solves == res.iterations - 50 + 1
    _, w_full = _equilibrium("chemo-electric", False)
    assert np.max(np.abs(w - w_full)) < 1e-12 * np.max(np.abs(w_full))
