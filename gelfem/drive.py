"""The one driver of every time-marching level: a stepper (a generator of step results: FE
slabs, DE chemical steps) and output hooks. No dolfinx here.

    for result in steps:            # e.g. fem.stepping.march.march(...), de.runner.Stepper.run()
        run.advance(result)         # the run's counters
        for hook in run.hooks:
            hook.slab(run, result)

A hook that sets ``run.finished`` (a reason) ends the loop after that step (a steady
state). A signal (``gelfem.stop``) stops the loop at the end of a step: the hooks' ``interrupted``
(checkpoints) first, then ``stop.Interrupted``; ``finish`` is called always (files stay
readable).

An output is an object with hooks (null defaults here), called in list order (finish in
reverse order; a resumed run has ``run.resumed`` set when ``start`` is called):
    start(run)           before the first step (after the equilibrium of an FE level)
    slab(run, st)        after every accepted step
    interrupted(run, st) when a signal stops the run after step ``st``
    finish(run)          always, also when the run stops
    summary(run)         on success: a dict merged into summary.json
and may add history columns: ``columns(run)`` names them, ``values(run)`` gives the current
row's values, ``order`` places them. ``snapshot(run, writer, t)`` is called whenever the
fields are written, ``pictures(run)`` when PNGs are asked for. ``checkpoint(run)`` gives the
arrays a hook needs to continue, ``resume(run, arrays)`` takes them back.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from typing import Any

from . import stop
from .errors import RunFailure


class Output:
    """Null output: every hook does nothing."""

    order = 100
    needs_fields = False  # True: the nodal fields (an FE level's FieldWriter) must be kept up to date

    def columns(self, run) -> list[str]:
        return []

    def values(self, run) -> list:
        return []

    def start(self, run) -> None:
        pass

    def slab(self, run, st: Any) -> None:
        pass

    def interrupted(self, run, st: Any) -> None:
        pass

    def snapshot(self, run, writer: Any, t: float) -> None:
        pass

    def finish(self, run) -> None:
        pass

    def summary(self, run) -> dict:
        return {}

    def pictures(self, run) -> None:
        pass

    def checkpoint(self, run) -> dict:
        return {}

    def resume(self, run, arrays: dict) -> None:
        pass


def call(hooks: list, hook: str, run, *args, timings: dict | None = None) -> None:
    """Call ``hook`` on every output (``finish`` in reverse order); its time into
    ``timings["output"]``. "finish" (also while the run stops on an error) reaches every
    output even when one fails (every rank alike: failures are agreed); the first failure
    is raised after them, unless another error is on its way."""
    import sys

    t0 = time.perf_counter()
    failed = None
    for h in reversed(hooks) if hook == "finish" else hooks:
        try:
            getattr(h, hook)(run, *args)
        except RunFailure as err:
            if hook != "finish":
                raise
            failed = failed or err
    if timings is not None:
        timings["output"] += time.perf_counter() - t0
    if failed is not None and sys.exc_info()[1] is None:
        raise failed


def drive(run, steps: Iterable) -> None:
    """Every step of ``steps`` to the run's hooks (module docstring). ``run`` has ``hooks``,
    ``comm`` (None: serial), ``call(hook, *args)``, ``advance(result)``, ``t`` and
    ``steps``."""
    try:
        for st in steps:
            run.advance(st)
            run.call("slab", st)
            sig = stop.requested(run.comm, run.t)
            if sig:
                run.call("interrupted", st)
                raise stop.Interrupted(sig, run.t, run.steps)
            if getattr(run, "finished", None):  # a hook ended the run (a steady state)
                break
    finally:
        run.call("finish")


def summaries(run) -> dict:
    """Every hook's summary values, merged in list order."""
    values: dict = {}
    for h in run.hooks:
        values.update(h.summary(run))
    return values
