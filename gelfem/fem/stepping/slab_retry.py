"""One slab's Newton solve with its retries: the rules every slab stepper shares
(``chemo_electric.march`` for the Debye-resolved levels, ``electroneutral.march`` for the
gel-only ones).

A slab is solved first on the kept Jacobian and its LU factors (modified Newton); a kept
Jacobian that needs more than ``MAX_STALE`` iterations, or fails, is refreshed once; if that
fails too, full Newton solves the same slab. A solver that keeps no factorisation
(``NewtonSolver.keeps_jacobian``: the porous medium's AMG split) takes full Newton on a new
Jacobian at once: there modified Newton saves only an assembly and an AMG set-up, and on the
first slab the start state's Jacobian diverges (measured on the 3D eighth cube: SNES DTOL
after 5 steps of 80 Krylov iterations each, LU alike); a Jacobian that solved a slab is kept
for the next slab of that length, as with LU. A converged slab whose jump indicator exceeds
4 tol is redone at half its length; a failure of full Newton retries at a quarter of the
length, and below ``Rules.dt_floor`` the run stops with ``SolverFailure``. A new slab
length always means a fresh Jacobian.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ...errors import RunFailure

if TYPE_CHECKING:
    from ..solvers.newton import NewtonResult, NewtonSolver

MAX_STALE = 12  # iterations on a kept Jacobian before it counts as too stale to keep


class SolverFailure(RunFailure):
    """The run cannot go on (Newton failed at the smallest allowed step)."""


@dataclass(frozen=True)
class Rules:
    tol: float  # the jump indicator's tolerance
    dt0: float  # s, the first slab length: never halved below it on a jump
    dt_floor: float  # s, below this a failed slab stops the run
    reuse: bool = True  # modified Newton (keep the Jacobian and its factors)
    fixed_dt: bool = False  # no shortening: a failure stops the run

    @classmethod
    def of(cls, tol: float, dt0: float, reuse: bool = True, fixed_dt: bool = False) -> Rules:
        """The steppers' rules: the floor at 1e-9 of the first length."""
        return cls(tol, dt0, dt0 * 1e-9, reuse, fixed_dt)


@dataclass
class Solved:
    step: float  # s, the length the slab was solved with (shorter than asked after retries)
    result: NewtonResult  # the last, converged solve
    jump: float  # the slab-start jump indicator of the solved slab
    linear_solves: int  # Jacobian assemblies over every attempt
    krylov: tuple[int, ...]  # Krylov iterations of every Newton step of every attempt
    retries: int  # shortened attempts
    jacobian_dt: float  # s, the slab length the kept Jacobian belongs to


def solve_slab(
    solver: NewtonSolver,
    t: float,
    step: float,
    jacobian_dt: float | None,
    start: Callable[[float, bool], None],
    jump: Callable[[], float],
    rules: Rules,
) -> Solved:
    """Solve the slab starting at ``t`` (s) with length ``step`` (s), shortening it as the
    rules above say. ``start(step, first)`` sets the slab's constants and Newton's first
    guess (``first``: the slab's first attempt, where a predictor may be used; a retry starts
    from the slab-start state); ``jump()`` is the indicator of the solved slab.
    ``jacobian_dt``: the length of the kept Jacobian (None: none is kept)."""
    reuse, fixed_dt = rules.reuse, rules.fixed_dt
    retries, lin, krylov, first = 0, 0, (), True
    while True:
        if step != jacobian_dt:
            solver.refresh()
            jacobian_dt = step
            # a new Jacobian on a solver that keeps no factors: full Newton (module docstring)
            solver.reuse = solver.reuse and solver.keeps_jacobian
        start(step, first)
        first = False
        res = solver.solve()
        lin += res.linear_solves
        krylov += res.krylov
        fresh = res.linear_solves > 0  # this solve started from a new Jacobian
        if res.converged and (fresh or not reuse or res.iterations <= MAX_STALE):
            indicator = jump()
            if fixed_dt or indicator <= 4 * rules.tol or step <= rules.dt0:
                break
            step *= 0.5  # too large a jump: redo at half length
            retries += 1
            continue
        if solver.reuse and res.linear_solves == 0:
            solver.refresh()  # stale Jacobian: try once more with a fresh one
            continue
        if solver.reuse:  # modified Newton failed: full Newton, same slab
            solver.reuse = False
            solver.refresh()
            continue
        solver.reuse = reuse
        retries += 1
        if fixed_dt or step * 0.25 < rules.dt_floor:
            raise SolverFailure(
                f"Newton failed at t = {t:.6g} s with dt = {step:.3g} s "
                f"(SNES reason {res.reason}); cannot go on"
            )
        step *= 0.25
    solver.reuse = reuse
    return Solved(step, res, indicator, lin, krylov, retries, jacobian_dt)
