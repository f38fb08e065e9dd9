"""Output hooks of the finite element levels and the run context they read (the hooks'
protocol: ``gelfem.drive``). History columns are read back by name:
``run.column("swelling_ratio")``; ``checkpoint(run)`` gives the arrays a hook needs to
continue (``output.checkpoint`` stores them), ``resume(run, arrays)`` takes them back.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ... import drive
from ...drive import Output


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
    resumed: object = None  # checkpoints.Saved of a resumed run
    krylov: list = field(default_factory=list)  # Krylov iterations of every Newton step
    timings: dict = field(default_factory=lambda: {"mesh": 0.0, "setup": 0.0, "solve": 0.0, "output": 0.0})
    finished: str | None = None  # why the run ended before time.end (a steady state), if it did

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
        """Nodal values (numpy) of the state w1 at a probe (``probes.FieldProbe``), by field."""
        return self.probes[where].values()

    def column(self, name: str) -> np.ndarray:
        k = self.header.index(name)
        return np.array([float(r[k]) for r in self.rows])

    def call(self, hook: str, *args) -> None:
        drive.call(self.hooks, hook, self, *args, timings=self.timings)

    def advance(self, st) -> None:
        """The counters after slab ``st`` (``problem.SlabResult``)."""
        self.steps, self.t, self.last = st.slab, st.t, st
        self.newton += st.iterations
        self.linear_solves += st.linear_solves
        self.krylov += st.krylov
        self.min_concentration = min(self.min_concentration, st.min_concentration)

    def say(self, *args, file=sys.stdout) -> None:
        from ... import progress

        if self.comm.rank == 0 and (file is sys.stderr or progress.is_shown()):
            print(*args, file=file, flush=True)


class GelIons(Output):
    """Per species: gel mean (amount J c over the gel's current volume) and gel centre
    concentration (history), totals over the domain (summary)."""

    order = 10

    def _forms(self, run):
        from . import probes

        return run.cached("gel_forms", lambda: probes.gel_forms(run.prob))

    def names(self, run) -> list[str]:
        return [sp.name for sp in run.scene.species]

    def centre(self, run) -> list[float]:
        prob = run.prob
        at = run.at("centre")
        lnc = prob.log_concentrations({k: np.asarray(v) for k, v in at.items()})
        return [float(c) for c in np.exp(lnc) * prob.scales.concentration]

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


INTERFACE_NOTE = (
    "estimated: Donnan potential of the surface state minus the Poisson-Boltzmann "
    "first-integral correction (the double layer is not resolved at this level)"
)


class SurfacePotentials(PotentialProbes):
    """An electroneutral level (potential relative to the bath, no double layer): the
    centre's and the surface node's Donnan potentials, and the interface potential
    estimated from the surface state by the Poisson-Boltzmann first integral."""

    def summary(self, run):
        from ...theory.donnan import bath_concentrations
        from ...theory.poisson_boltzmann import interface_potential

        s, prob = run.scene, run.prob
        face = run.at("face")
        lnc = prob.log_concentrations({k: np.asarray(v) for k, v in face.items()})
        c_face = np.exp(lnc) * prob.scales.concentration
        local_fixed = float(np.dot(prob.data.z, c_face))  # electroneutrality there: c_A0/J
        cb = bath_concentrations(s.species, s.bath.salt)
        _, y0 = interface_potential(prob.data.z, cb, max(local_fixed, 0.0))
        return {
            "donnan_potential": self._psi(run, "centre"),
            "interface_potential": float(y0 * prob.scales.potential),
            "interface_potential_estimated": True,
            "interface_potential_note": INTERFACE_NOTE,
            "surface_donnan_potential": self._psi(run, "face"),
        }


class Values(Output):
    """Fixed summary values of a block (e.g. which variable its fields are)."""

    def __init__(self, **values) -> None:
        self.fixed = values

    def summary(self, run):
        return dict(self.fixed)


class MinConcentration(Output):
    """Smallest nodal concentration of the last slab (history) and of the run (summary)."""

    order = 30

    def columns(self, run):
        return ["min_concentration [mol/m^3]"]

    def values(self, run):
        if run.last is None:
            from ..problem import min_concentration

            return [min_concentration(run.prob)]
        return [run.last.min_concentration]

    def summary(self, run):
        return {"min_concentration": run.min_concentration}


class History(Output):
    """history.csv (rank 0; flushed every row so a stopped run leaves a readable file) and
    the rows in memory; the columns of every other hook, in their ``order``."""

    def start(self, run):
        from .files import SLAB_COLUMNS, HistoryFile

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
        from .files import FieldWriter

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
    """The run's progress (``gelfem.progress``: a bar in a terminal, plain lines otherwise)."""

    def start(self, run):
        from ... import progress

        self.bar = progress.bar()
        self.bar.start(run.scene.time.end, run.scene.time.dt_initial)

    def slab(self, run, st):
        self.bar.update(st.t, st.slab, st.iterations, st.dt, f"min c = {st.min_concentration:.4g} mM")

    def finish(self, run):
        if hasattr(self, "bar"):
            self.bar.close()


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
    hooks.append(History())
    if (o.xdmf and out is not None) or any(h.needs_fields for h in hooks):
        hooks.append(Fields(o.xdmf and out is not None))
    hooks.append(Progress())
    if prob.scene.time.steady:
        hooks.append(SteadyState())
    if o.png and out is not None:
        hooks.append(Pictures())
    if out is not None:
        from .checkpoint import Checkpoint

        hooks.append(Checkpoint())
    return hooks


STEADY_PREFIXES = ("gel_mean_", "gel_centre_", "swelling_ratio")  # the gel's quantities
STEADY_FLOOR = 1e-6  # of a quantity's size: a change below it counts as none


class SteadyState(Output):
    """``time.end = "steady"``: the run ends after the slab at which every gel quantity of
    history.csv (``STEADY_PREFIXES``) changed, per e-folding of time, by less than
    ``time.steady_tolerance`` of its change since t = 0 (or of 1e-6 of its size, for one that
    has hardly changed). Decided on every rank alike (the rows are the same everywhere)."""

    order = 1000  # no columns

    def slab(self, run, st):
        if len(run.rows) < 4 or run.rows[-2][0] <= 0.0:
            return
        tol = run.scene.time.steady_tolerance
        t0, t1 = run.rows[-2][0], run.rows[-1][0]
        ln = np.log(t1 / t0)
        worst, name = 0.0, ""
        for k, col in enumerate(run.header):
            if not col.startswith(STEADY_PREFIXES):
                continue
            q = np.array([float(r[k]) for r in run.rows])
            scale = max(abs(q[-1] - q[0]), STEADY_FLOOR * np.abs(q).max(), 1e-300)
            rate = abs(q[-1] - q[-2]) / ln / scale
            if rate > worst:
                worst, name = rate, col
        if worst < tol:
            run.finished = (
                f"steady state at t = {t1:.6g} s: every gel quantity changes by less than "
                f"time.steady_tolerance = {tol:g} of its change per e-folding of time "
                f"(the most, {worst:.2g}, {name})"
            )
