"""The monolithic dG(q) slab stepper: a generator of accepted slabs for any FE level.

Slab length control: the jump at the slab start (``problem.slab_jump``: the largest of the
blocks' indicators) is an O(dt^(q+1)) local error indicator; the ideal next length
dt (tol/jump)^(1/(q+1)) is rounded down to dt0 * f^k (f = ``time.dt_ratio``, default 2; the
length grows at most f-fold per slab), so that runs of equal slabs reuse the LU
factorisation of the slab Jacobian (modified Newton). The retries (a fresh Jacobian, full
Newton, half the length on a jump above 4 tol, a quarter on a failure of full Newton,
SolverFailure below 1e-9 of the first length) are ``slab_retry.solve_slab``'s. Newton's first
guess (``numerics.predictor``, default on) is the last slab's polynomial continued (measured:
15-17 % fewer Newton iterations on the 2D Darcy swelling gel); a retry starts from the
slab-start state.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

from .. import problem as pr
from .dg_time import next_length, slab
from .slab_retry import Rules, solve_slab

if TYPE_CHECKING:
    from ..problem import Problem, SlabResult


def march(
    prob: Problem,
    t_end: float,
    dt0: float,
    dt_max: float,
    tol: float,
    max_slabs: int,
    sources_factory: Callable | None = None,
    fixed_dt: bool = False,
    reuse: bool = True,
    solver: tuple | None = None,
    start: tuple[float, float, int] | None = None,
    fresh_every: int = 0,
) -> Iterator[SlabResult]:
    """Generator of accepted slabs from the state in w1 at t = 0 to t_end (s) (module
    docstring). ``solver``: a kept ``(NewtonSolver, dt_const, t_const)`` of this problem
    (``solvers.build.slab_solver_kept``) instead of a fresh one (then not destroyed).
    ``start = (t, dt, n)`` continues a checkpointed run (time, next slab length, slabs done);
    ``fresh_every = k`` takes a fresh Jacobian and no predictor after every k-th slab, where
    checkpoints are written, so that a resumed run repeats the uninterrupted one exactly."""
    from ..solvers.build import slab_solver_kept

    own = solver is None
    solver = slab_solver_kept(prob, sources_factory) if own else solver
    stepper = _Slabs(prob, solver, Rules.of(tol, dt0, reuse, fixed_dt), dt_max, fresh_every)
    t, dt, n = start if start is not None else (0.0, dt0, 0)
    ends = _Ends(prob, dt0, dt_max)
    try:
        while t < t_end * (1 - 1e-12) and n < max_slabs:
            length, bp = ends.next(t, min(dt, t_end - t))
            step, done = stepper.solve(t, length, n)
            hit = bp is not None and step == length  # the slab ends exactly at the breakpoint
            t = bp.t if hit else t + step
            n += 1
            if not fixed_dt:
                dt = next_length(
                    step, done.jump, tol, prob.q + 1, dt0, ends.longest, prob.scene.time.dt_ratio
                )
            if hit and bp.restart:
                dt = dt0
            yield pr.SlabResult.accepted(t, done, pr.min_concentration(prob), n, dt)
    finally:
        if own:
            solver[0].destroy()


class _Ends:
    """Where slabs end: the blocks' breakpoints (a waveform's step, corners; a slab ends
    exactly there, after a step the length starts again at dt0) and their longest slab (a
    sine's period / ``waveforms.SLABS_PER_PERIOD``), besides ``dt_max``."""

    def __init__(self, prob: Problem, dt0: float, dt_max: float):
        self.points = pr.breakpoints(prob)
        self.cap = pr.longest_slab(prob)  # inf without such a block
        self.longest = min(dt_max, self.cap)
        self.eps = 1e-9 * dt0  # breakpoints closer than this to a slab's start are passed

    def next(self, t: float, length: float):
        """(the slab's length, the breakpoint it ends at or None) for a slab starting at t."""
        length = min(length, self.cap)
        bp = next((b for b in self.points if b.t > t + self.eps), None)
        if bp is None or bp.t - t > length:
            return length, None
        return bp.t - t, bp


class _Slabs:
    """One slab after the other on a kept solver: its constants, Newton's first guess (the
    predictor) and the kept Jacobian's length."""

    def __init__(self, prob: Problem, solver: tuple, rules: Rules, dt_max: float, fresh_every: int):
        self.prob, self.rules, self.fresh_every = prob, rules, fresh_every
        self.newton, self.dt_const, self.t_const = solver
        self.newton.reuse = rules.reuse
        self.sl = slab(prob.q)
        self.predictor = prob.scene.numerics.predictor
        self.jacobian_dt = None
        self.last = None  # (all copies, length) of the last accepted slab, for the predictor
        self.guess = None  # what the predictor continues for this slab (None: the slab-start state)

    def _start_slab(self, t: float, step: float, first: bool) -> None:
        sc = self.prob.scales
        self.dt_const.value = step / sc.time
        self.t_const.value = t / sc.time
        pr.slab_start(self.prob, t, step)
        ratio = step / self.guess[1] if self.guess is not None else 0.0
        if first and 0.0 < ratio <= self.prob.scene.time.dt_ratio * (1 + 1e-9):  # (round-off)
            pr.predict(self.prob, self.sl, self.guess[0], ratio)
        else:  # a retry, the first slab, a checkpoint's slab (exact resumes), or a slab far
            # longer than the last (after retries: the polynomial continued 1e4-fold was no
            # guess, J <= 0 at 1e-8 m^4/(N s), and its Jacobian broke the LU factorisation)
            pr.spread_start(self.prob)

    def solve(self, t: float, step: float, n: int):
        """(the accepted length, slab_retry.Solved) of the slab starting at t after n slabs."""
        checkpointed = self.fresh_every and n % self.fresh_every == 0
        if checkpointed:
            self.jacobian_dt = None  # a checkpoint was written here: fresh Jacobian
        self.guess = self.last if self.predictor and not checkpointed else None
        prob, sl = self.prob, self.sl
        done = solve_slab(
            self.newton,
            t,
            step,
            self.jacobian_dt,
            lambda h, first: self._start_slab(t, h, first),
            lambda: pr.slab_jump(prob, sl),
            self.rules,
        )
        self.jacobian_dt = done.jacobian_dt
        if self.predictor:
            self.last = (prob.w.x.array.copy(), done.step)
        pr.take_end(prob)
        return done.step, done
