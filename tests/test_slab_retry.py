"""The slab retry rules (gelfem/fem/slab_retry.py) against a scripted Newton solver: which
attempt follows which outcome, and what the accepted slab reports."""

from __future__ import annotations

import pytest

from gelfem.fem.solvers.newton import NewtonResult
from gelfem.fem.stepping.slab_retry import MAX_STALE, Rules, SolverFailure, solve_slab


class Scripted:
    """A NewtonSolver stand-in: each solve() returns the next scripted (converged, iterations);
    a solve after refresh() assembles one Jacobian (linear_solves = 1)."""

    def __init__(self, outcomes, reuse=True, keeps_jacobian=True):
        self.outcomes = list(outcomes)
        self.reuse = reuse
        self.keeps_jacobian = keeps_jacobian  # False: no factors to keep (an AMG split)
        self.stale = True  # a Jacobian is kept (of the length solve_slab is told)
        self.log = []  # (reuse, fresh) of each solve

    def refresh(self):
        self.stale = False

    def solve(self):
        converged, its = self.outcomes.pop(0)
        fresh = not self.stale or not self.reuse
        self.stale = True
        self.log.append((self.reuse, fresh))
        return NewtonResult(converged, its, 2 if converged else -3, int(fresh), (its,))


def run(outcomes, jumps=None, step=1.0, kept=1.0, rules=None, keeps_jacobian=True):
    solver = Scripted(outcomes, keeps_jacobian=keeps_jacobian)
    starts = []
    jumps = list(jumps or [0.0] * 10)
    done = solve_slab(
        solver,
        5.0,
        step,
        kept,
        lambda s, first: starts.append((s, first)),
        lambda: jumps.pop(0),
        rules or Rules(tol=1e-2, dt0=1e-3, dt_floor=1e-12),
    )
    return done, solver, starts


def test_kept_jacobian_that_converges_is_kept():
    done, solver, starts = run([(True, 4)])
    assert solver.log == [(True, False)]  # no refresh: the kept Jacobian's length matches
    assert (done.step, done.retries, done.linear_solves, done.jacobian_dt) == (1.0, 0, 0, 1.0)
    assert starts == [(1.0, True)]


def test_new_length_refreshes_the_jacobian():
    done, solver, _ = run([(True, 3)], kept=0.5)
    assert solver.log == [(True, True)] and done.linear_solves == 1 and done.jacobian_dt == 1.0


def test_stale_then_fresh_then_full_newton():
    # kept Jacobian too slow, a fresh one fails, full Newton converges: same length throughout
    done, solver, starts = run([(True, MAX_STALE + 1), (False, 25), (True, 4)])
    assert solver.log == [(True, False), (True, True), (False, True)]
    assert solver.reuse is True  # modified Newton again for the next slab
    assert done.step == 1.0 and done.retries == 0 and done.linear_solves == 2
    assert [f for _, f in starts] == [True, False, False]  # only the first attempt may predict


def test_solver_without_factors_takes_full_newton_on_a_new_jacobian():
    # the porous medium's AMG split: no modified-Newton attempt on a new Jacobian (the 3D start
    # state's diverged, 5 wasted steps); the converged slab's Jacobian is kept for the next
    done, solver, _ = run([(True, 4)], kept=None, keeps_jacobian=False)
    assert solver.log == [(False, True)] and done.linear_solves == 1 and done.jacobian_dt == 1.0
    assert solver.reuse is True  # the next slab of this length: modified Newton, as with LU
    done, solver, _ = run([(True, 2)], kept=1.0, keeps_jacobian=False)
    assert solver.log == [(True, False)] and done.linear_solves == 0


def test_stale_jacobian_at_the_limit_is_accepted():
    done, solver, _ = run([(True, MAX_STALE)])
    assert len(solver.log) == 1 and done.result.iterations == MAX_STALE


def test_large_jump_halves_the_slab():
    done, solver, starts = run([(True, 3), (True, 3), (True, 3)], jumps=[0.1, 0.05, 0.03])
    assert [s for s, _ in starts] == [1.0, 0.5, 0.25]
    assert done.step == 0.25 and done.retries == 2 and done.jump == 0.03
    assert done.jacobian_dt == 0.25 and solver.log[1][1] and solver.log[2][1]  # each a fresh Jacobian


def test_failed_full_newton_quarters_the_slab():
    outcomes = [(False, 25), (False, 25), (False, 25), (True, 5)]
    done, solver, starts = run(outcomes)
    assert [s for s, _ in starts] == [1.0, 1.0, 1.0, 0.25]
    assert solver.log[-1] == (True, True)  # the shorter slab starts with modified Newton
    assert done.step == 0.25 and done.retries == 1


def test_failure_below_the_floor_stops_the_run():
    rules = Rules(tol=1e-2, dt0=1e-3, dt_floor=0.5)
    with pytest.raises(SolverFailure, match=r"t = 5 s with dt = 1 s"):
        run([(False, 25)] * 3, rules=rules)


def test_fixed_length_never_shortens():
    rules = Rules(tol=1e-2, dt0=1e-3, dt_floor=1e-12, fixed_dt=True)
    done, _, _ = run([(True, 3)], jumps=[10.0], rules=rules)  # a large jump is accepted
    assert done.step == 1.0 and done.retries == 0
    with pytest.raises(SolverFailure):
        run([(False, 25)] * 3, rules=rules)


def test_without_reuse_every_solve_is_full_newton():
    rules = Rules(tol=1e-2, dt0=1e-3, dt_floor=1e-12, reuse=False)
    solver = Scripted([(True, 30)], reuse=False)
    done = solve_slab(solver, 0.0, 1.0, 1.0, lambda s, f: None, lambda: 0.0, rules)
    assert solver.log == [(False, True)] and done.result.iterations == 30  # not judged stale
