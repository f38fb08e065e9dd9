"""Output hooks of the FE runner and the run context they read.

An output is an object with four hooks, called by ``fem.runner.run`` in list order (finish
in reverse order; a resumed run has ``run.resumed`` set when ``start`` is called):
    start(run)        after the equilibrium at t <= 0, before the bath exchange
    slab(run, st)     after every accepted slab (``st``: chemo_electric.SlabResult)
    finish(run)       always, also when the run stops (files stay readable)
    summary(run)      on success: a dict merged into summary.json
and may add history columns: ``columns(run)`` names them, ``values(run)`` gives the current
row's values, ``order`` places them (blocks' quantities first). ``snapshot(run, writer, t)``
is called whenever the fields are written, ``pictures(run)`` when PNGs are asked for.
History columns are read back by name: ``run.column("swelling_ratio")``. ``checkpoint(run)``
gives the arrays a hook needs to continue (``fem.checkpoint`` stores them), ``resume(run,
arrays)`` takes them back.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RunFailure


class Output:
    """Null output: every hook does nothing."""

    order = 100
    needs_fields = False  # True: the nodal fields (FieldWriter) must be kept up to date

    def columns(self, run: RunContext) -> list[str]:
        return []

    def values(self, run: RunContext) -> list:
        return []

    def start(self, run: RunContext) -> None:
        pass

    def slab(self, run: RunContext, st: Any) -> None:
        pass

    def snapshot(self, run: RunContext, writer: Any, t: float) -> None:
        pass

    def finish(self, run: RunContext) -> None:
        pass

    def summary(self, run: RunContext) -> dict:
        return {}

    def pictures(self, run: RunContext) -> None:
        pass

    def checkpoint(self, run: RunContext) -> dict:
        return {}

    def resume(self, run: RunContext, arrays: dict) -> None:
        pass


@dataclass
class RunContext:
    """Mutable state of one run (the problem record and the scene stay untouched)."""

    prob: object
    comm: object
    out: Path | None
    memo: dict  # compiled forms etc., kept across runs by the API
    probes: dict  # "centre", "face", "far" -> probes.NodeProbe
    hooks: list = field(default_factory=list)
    t: float = 0.0
    steps: int = 0
    newton: int = 0
    linear_solves: int = 0
    min_concentration: float = np.inf
    last: object = None  # the last SlabResult (None at t = 0)
    header: list = field(default_factory=list)
    rows: list = field(default_factory=list)
    writer: object = None
    warnings: list = field(default_factory=list)
    resumed: object = None  # fem.checkpoint.Saved of a resumed run
    timings: dict = field(default_factory=lambda: {"mesh": 0.0, "setup": 0.0, "solve": 0.0, "output": 0.0})

    @property
    def scene(self):
        return self.prob.scene

    def path(self, name: str) -> Path | None:
        return None if self.out is None else self.out / name

    def cached(self, key: str, factory):
        if key not in self.memo:
            self.memo[key] = factory()
        return self.memo[key]

    def at(self, where: str) -> dict:
        """Nodal values (numpy, one per component) of the state w1 at a probe, by field."""
        p = self.prob
        v = self.probes[where].values(p.w1, p.nf)
        return {name: p.layout.take(v, name) for name in p.layout.names}

    def column(self, name: str) -> np.ndarray:
        k = self.header.index(name)
        return np.array([float(r[k]) for r in self.rows])

    def call(self, hook: str, *args) -> None:
        """``hook`` of every output in turn. "finish" (also while the run stops on an error)
        reaches every output even when one fails (every rank alike: failures are agreed);
        the first failure is raised after them, unless another error is on its way."""
        t0 = time.perf_counter()
        hooks = reversed(self.hooks) if hook == "finish" else self.hooks
        failed = None
        for h in hooks:
            try:
                getattr(h, hook)(self, *args)
            except RunFailure as err:
                if hook != "finish":
                    raise
                failed = failed or err
        self.timings["output"] += time.perf_counter() - t0
        if failed is not None and sys.exc_info()[1] is None:
            raise failed

    def say(self, *args, file=sys.stdout) -> None:
        if self.comm.rank == 0:
            print(*args, file=file, flush=True)


def _concentrations(prob, values) -> np.ndarray:
    return (np.exp(values) if prob.data.variable == "log" else values) * prob.scales.concentration


class IonProbes(Output):
    """Per species: gel mean and gel centre concentration (history), totals (summary)."""

    order = 10

    def _forms(self, run):
        from . import probes

        return run.cached("gel_forms", lambda: probes.gel_forms(run.prob))

    def names(self, run) -> list[str]:
        return [sp.name for sp in run.scene.species]

    def centre(self, run) -> list[float]:
        from .blocks import ion_fields

        at = run.at("centre")
        return [float(_concentrations(run.prob, at[f])) for f in ion_fields(run.scene)]

    def columns(self, run):
        n = self.names(run)
        return [f"gel_mean_{a} [mol/m^3]" for a in n] + [f"gel_centre_{a} [mol/m^3]" for a in n]

    def values(self, run):
        from . import probes

        return probes.gel_average(run.prob, self._forms(run)) + self.centre(run)

    def start(self, run):
        from . import probes

        self.initial_totals = probes.totals(run.prob, self._forms(run))

    def summary(self, run):
        from . import probes

        forms = self._forms(run)
        n = self.names(run)
        return {
            "gel_center": dict(zip(n, self.centre(run))),
            "gel_mean": dict(zip(n, probes.gel_average(run.prob, forms))),
            "species_totals_change": [
                abs(a - b) / max(abs(b), 1e-300)
                for a, b in zip(probes.totals(run.prob, forms), self.initial_totals)
            ],
        }


class PotentialProbes(Output):
    """The potential at the gel centre (history); Donnan and interface potentials against
    the far field (summary)."""

    order = 20

    def _psi(self, run, where: str) -> float:
        return float(run.at(where)["phi"] * run.prob.scales.potential)

    def columns(self, run):
        return ["gel_centre_psi [V]"]

    def values(self, run):
        return [self._psi(run, "centre")]

    def summary(self, run):
        far = self._psi(run, "far")
        return {
            "donnan_potential": self._psi(run, "centre") - far,
            "interface_potential": self._psi(run, "face") - far,
        }


class MinConcentration(Output):
    """Smallest nodal concentration of the last slab (history) and of the run (summary)."""

    order = 30

    def columns(self, run):
        return ["min_concentration [mol/m^3]"]

    def values(self, run):
        if run.last is None:
            from . import chemo_electric as ce

            return [ce.min_concentration(run.prob)]
        return [run.last.min_concentration]

    def summary(self, run):
        return {"min_concentration": run.min_concentration}


class History(Output):
    """history.csv (rank 0; flushed every row so a stopped run leaves a readable file) and
    the rows in memory; the columns of every other hook, in their ``order``."""

    def start(self, run):
        from .output import SLAB_COLUMNS, HistoryFile

        self.providers = sorted((h for h in run.hooks if h is not self), key=lambda h: h.order)
        run.header = list(SLAB_COLUMNS)
        for h in self.providers:
            run.header += h.columns(run)
        self.file = HistoryFile(run.path("history.csv"), run.header, run.comm)
        if run.resumed is None:
            self._add(run, 0.0, 0.0, 0, 0)
            return
        for row in run.resumed.meta["rows"]:  # the rows up to the checkpoint
            run.rows.append(row)
            self.file.add(row)

    def _add(self, run, t, dt, its, jacobians):
        row = [t, dt, its, jacobians]
        for h in self.providers:
            row += list(h.values(run))
        run.rows.append(row)
        self.file.add(row)

    def slab(self, run, st):
        self._add(run, st.t, st.dt, st.iterations, st.linear_solves)

    def finish(self, run):
        self.file.close()


class Fields(Output):
    """Nodal fields (concentrations, potential, charge density, displacement, c_A): into
    fields.xdmf (and fields.pvd on a deforming level) every ``output.every`` slabs and at the
    end; kept up to date without a file when another hook needs them."""

    def __init__(self, write: bool):
        self.write = write

    def start(self, run):
        from .output import FieldWriter

        path = run.path("fields.xdmf") if self.write else None
        self.last_written = None
        if run.resumed is not None:  # the series goes on (a second .pvd beside the first)
            steps = run.resumed.meta["steps"]
            run.writer = FieldWriter(run.prob, path, append=True, pvd_name=f"fields_from_{steps}.pvd")
            return
        run.writer = FieldWriter(run.prob, path)
        self._snapshot(run, 0.0)

    def _snapshot(self, run, t):
        run.writer.write(t)
        self.last_written = t
        for h in run.hooks:
            h.snapshot(run, run.writer, t)

    def slab(self, run, st):
        every = run.scene.output.every
        if every and st.slab % every == 0:
            self._snapshot(run, st.t)

    def finish(self, run):
        if run.writer is None:
            return
        if self.last_written != run.t:
            self._snapshot(run, run.t)
        run.writer.close()


class Progress(Output):
    """One line every 10 slabs and at the end (rank 0)."""

    def slab(self, run, st):
        if st.slab % 10 == 0 or st.t >= run.scene.time.end:
            run.say(
                f"  slab {st.slab:4d}  t = {st.t:10.4g} s  dt = {st.dt:9.3g} s  "
                f"Newton {st.iterations}  min c = {st.min_concentration:.4g} mM"
            )


class Pictures(Output):
    """fields.png, history.png and every other hook's pictures (on success)."""

    def summary(self, run):
        from .pictures import final_fields_png, history_png

        final_fields_png(run.prob, run.path("fields.png"))
        if run.comm.rank == 0:
            history_png(run, run.path("history.png"))
        for h in run.hooks:
            if h is not self:
                h.pictures(run)
        return {}


def outputs_for(prob: Any, out: Path | None) -> list[Output]:
    """The hooks of a run: the blocks' quantities, then those chosen by ``[output]``."""
    o = prob.scene.output
    hooks = [h for b in prob.level.blocks for h in b.outputs(prob)]
    if "ions" in prob.parts:
        hooks.append(MinConcentration())
    hooks.append(History())
    if (o.xdmf and out is not None) or any(h.needs_fields for h in hooks):
        hooks.append(Fields(o.xdmf and out is not None))
    hooks.append(Progress())
    if o.png and out is not None:
        hooks.append(Pictures())
    if out is not None:
        from .checkpoint import Checkpoint

        hooks.append(Checkpoint())
    return hooks
