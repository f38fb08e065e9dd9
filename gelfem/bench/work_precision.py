"""Work-precision data in the SciML convention: for every method one point per setting,
error against wall time. Errors are relative, against a converged reference run named in
every row: the gel-centre cation and Donnan potential (final state and RMS over the saved
times) and, where the model deforms, the swelling ratio.

Timing: one untimed warm-up run per method (JIT, caches), then every setting timed as the
best of 3 where a run takes under 2 s."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import stop
from . import measure
from . import methods as mt

COLUMNS = ("method", "setting", "wall_time", "error", "error_kind", "reference", "steps", "note")


@dataclass
class Row:
    method: str
    setting: str
    wall_time: float | None
    error: float | None
    error_kind: str
    reference: str
    steps: int | None = None  # slabs / steps / chemical steps of the run
    note: str = ""

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in COLUMNS}


def _statistical(scene) -> measure.History:
    from ..theory.statistical import equilibrium

    eq = equilibrium(scene)
    return measure.History(
        np.array([scene.time.end]),
        {"swelling_ratio": np.array([eq["swelling_ratio"]])},
        {"swelling_ratio": eq["swelling_ratio"]},
    )


def _window_history(scene, setting: mt.Setting, cache: dict, window: float):
    """(wall, History with one time: the window end) of a window run."""
    from . import stepping

    key = (scene.time.scheme, scene.numerics.variable, scene.geometry.interface_size)
    if key not in cache:
        cache[key] = stepping.disturbed(scene)
    d = cache[key]
    dt = setting.dt_over_tau * d.tau
    steps = int(round(window / setting.dt_over_tau))
    coupling = dict(setting.overrides).get("numerics", {}).get("coupling", "monolithic")
    runs = [stepping.window(d, coupling, dt, steps)]
    if runs[0].wall < measure.SHORT_RUN:
        runs += [stepping.window(d, coupling, dt, steps) for _ in range(2)]
    w = runs[0]
    series = {k: np.array([v]) for k, v in w.values.items()} if w.outcome_ok else {}
    return min(r.wall for r in runs), measure.History(np.array([steps * dt]), series, {"steps": w.steps})


class Runner:
    """Runs settings and references, caching references and equilibrated problems."""

    def __init__(self, scene, p: mt.Plan, log=print):
        self.scene = mt.base(scene)
        self.plan = p
        self.log = log
        self.refs = mt.references(self.scene, p)
        self._ref_hist = {}
        self._disturbed = {}

    def scene_of(self, setting, model=None, lift=False):
        return mt.apply(self.scene, setting, model, lift)

    def history(self, setting, model, lift, kind, timed=True):
        s = self.scene_of(setting, model, lift)
        if kind == "window":
            with measure.quiet():
                return _window_history(s, setting, self._disturbed, self.plan.window)
        return (measure.timed if timed else measure.run_once)(s)

    def reference(self, key: str) -> tuple[str, measure.History]:
        ref = self.refs[key]
        if key not in self._ref_hist:
            if ref.statistical:
                h = _statistical(self.scene_of(ref.setting, ref.model, ref.lift_2d))
            else:
                kind = "window" if ref.setting.dt_over_tau else "run"
                _, h = self.history(ref.setting, ref.model, ref.lift_2d, kind, timed=False)
            self._ref_hist[key] = h
            self.log(f"  reference {ref.name}: done")
        return ref.name, self._ref_hist[key]


def work_precision(scene, quick: bool, log=print, only=None) -> list[Row]:
    """Every method's points (``only``: the names of the methods to run)."""
    r = Runner(scene, mt.plan(quick), log)
    rows = []
    for m in mt.methods(r.scene, r.plan):
        if only is not None and m.name not in only:
            continue
        reason = mt.skip_reason(m, r.scene)
        if reason:
            log(f"{m.name}: skipped ({reason})")
            rows.append(Row(m.name, "", None, None, "skipped", "", note=reason))
            continue
        try:
            ref_name, ref = r.reference(m.reference)
            r.history(m.settings[0], m.model, m.lift_2d, m.kind, timed=False)  # warm-up
        except stop.Interrupted:
            raise  # a signal ends `gelfem bench` (not a method that cannot run)
        except Exception as err:  # a level that exists but cannot run this scene
            log(f"{m.name}: skipped ({err})")
            rows.append(Row(m.name, "", None, None, "skipped", "", note=f"{type(err).__name__}: {err}"))
            continue
        for st in m.settings:
            stop.check(None, 0.0, len(rows))  # a signal ends `gelfem bench` between settings
            wall, hist = r.history(st, m.model, m.lift_2d, m.kind)
            errs = {k: e for k, e in measure.errors(hist, ref).items() if "_".join(k) in m.errors}
            steps = hist.summary.get("steps")
            if not errs:
                rows.append(Row(m.name, st.label, wall, None, "failed", ref_name, steps, "no result"))
            for (qty, kind), e in sorted(errs.items()):
                rows.append(Row(m.name, st.label, wall, e, f"{qty}_{kind}", ref_name, steps, m.note))
            shown = ", ".join(f"{q}_{k} {e:.2e}" for (q, k), e in sorted(errs.items()))
            log(f"{m.name:>24s} {st.label:>20s}  {wall:8.3f} s  {shown}")
    return rows


def time_to(rows: list[Row], method: str, kind: str, target: float) -> float:
    """Wall time at which a method's error first reaches ``target`` (log-log interpolation
    along its points ordered by wall time); inf when none of its points reaches it."""
    pts = sorted(
        (r.wall_time, r.error)
        for r in rows
        if r.method == method and r.error_kind == kind and r.error is not None
    )
    if not pts:
        return math.inf
    for k, (w, e) in enumerate(pts):
        if e <= target:
            if k == 0:
                return w
            (w0, e0) = pts[k - 1]
            f = (math.log(target) - math.log(e0)) / (math.log(e) - math.log(e0))
            return math.exp(math.log(w0) + f * (math.log(w) - math.log(w0)))
    return math.inf
