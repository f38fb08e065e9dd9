"""model = "auto": the cheapest level and settings that answer every asked item within
``auto.tolerance``.

Decided before any solve, from one estimate per omission (``gelfem.estimates``: the double
layer, a rigid gel, a stirred bath where it is at rest, the instant solvent where it
permeates, electro-osmosis, the Maxwell stress, the statistical theory's homogeneous state),
each the largest relative error over the asked times (``auto.times``). The scene's truth is
the gel as it is: its solvent permeates with ``gel.permeability`` and its bath
(``geometry.bath``) is at rest unless ``bath.transport = "stirred"`` says it is stirred. A
candidate is a level with a choice of the settings auto decides (``bath.transport`` when the
scene leaves it open, ``mechanics.solvent`` always); it leaves out its level's
``leaves_out`` and its settings' (``Variant.leaves_out``), and costs its level's ``cost`` plus
its settings'. Its estimated error is the sum of its omissions' estimates (separate
omissions add at most). auto also keeps or lowers ``time.scheme`` / ``time.tolerance`` by
the work-precision data (demos/performance.md). ``auto.verify`` runs the next candidate up
on a coarse mesh after the chosen one and reports the measured difference.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

from . import levels
from .scene import SceneError, validate

AUTO_SETTINGS = ("bath.transport", "mechanics.solvent")  # the options auto decides
# work-precision (demos/performance.md, gelfem bench, 1D): dG(1) reached 1.6e-4 at
# time.tolerance 2e-3, error ~ tolerance^1.01; dG(0) needed ~10x the slabs for 1e-3
TIME_ERROR_PER_TOLERANCE = {"dG0": 1.0, "dG1": 0.08, "dG2": 0.005}


@dataclass(frozen=True)
class Candidate:
    level: levels.Level
    settings: tuple  # ((key, value), ...) auto chose for it
    cost: float
    leaves_out: tuple

    @property
    def label(self) -> str:
        told = ", ".join(f"{k.split('.')[1]} {v}" for k, v in self.settings)
        return f"{self.level.name} ({told})" if told else self.level.name


def candidates(scene=None) -> tuple:
    """The candidates auto may choose, cheapest first: each level with ``auto_candidate``
    and every value of the settings auto decides (those that change nothing merged)."""
    out = []
    for lv in levels.by_cost(lambda lv: lv.auto_candidate):
        keys = [k for k in AUTO_SETTINGS if _decided(scene, lv, k)]
        for values in itertools.product(*(tuple(lv.options[k]) for k in keys)):
            variants = [lv.options[k][v] for k, v in zip(keys, values)]
            extra = tuple(x for v in variants for x in v.leaves_out)
            out.append(
                Candidate(
                    lv,
                    tuple(zip(keys, values)),
                    lv.cost + sum(v.cost for v in variants),
                    lv.leaves_out + extra,
                )
            )
    return tuple(sorted(out, key=lambda c: c.cost))


def _decided(scene, level, key: str) -> bool:
    """Whether auto decides ``key`` for ``level``: the level has values of it that differ
    (blocks, domain, omissions or cost) and the scene does not fix it."""
    variants = level.options.get(key, {}).values()
    distinct = {(v.blocks, v.domain, v.leaves_out, v.cost) for v in variants}
    return len(distinct) > 1 and not _fixed(scene, key)


def _fixed(scene, key: str) -> bool:
    """A setting the scene fixes itself (bath.transport given); auto decides the others."""
    return scene is not None and key == "bath.transport" and scene.bath.transport is not None


def estimates(scene) -> dict:
    """Every omission's estimate for this scene (``gelfem.estimates``)."""
    from . import estimates as est

    try:
        q = est.statistical_swelling(scene)
    except ValueError as err:
        raise SceneError(
            f"ask: no level can answer {', '.join(scene.ask)}: the statistical theory "
            f"finds no swelling equilibrium for this gel ({err})"
        ) from None
    return est.omissions(scene, est.scales(scene, q))


def _applicable(scene, cand) -> str | None:
    """Why a candidate cannot run this scene (None: it can): its level's own checks, and
    those of the scene's electrodes on it (``gelfem.electrodes``)."""
    from .electrodes import validate_electrodes

    s = _as(scene, cand)
    try:
        cand.level.validate(s)
        validate_electrodes(s)
    except SceneError as err:
        return str(err)
    return None


def _no_electrode_level(asked: list, alternatives: list) -> None:
    """SceneError: no level that takes the scene's electrodes answers ``asked``, with why the
    cheapest that answers it cannot."""
    why = next((a["not_applicable"] for a in alternatives if a["answers"] and "not_applicable" in a), "")
    raise SceneError(
        f"ask: no level that takes the scene's electrodes answers {', '.join(asked)} "
        f"(the cheapest that answers it: {why.split('; ')[0]})"
    )


def _electrode_reason(scene) -> str:
    """model_choice's word on the scene's electrodes ("" without them)."""
    kinds = sorted({e.kind for e in scene.electrodes})
    if not kinds:
        return ""
    why = f"; it takes the scene's {' and '.join(kinds)} electrodes"
    if "blocking" in kinds:
        why += " (a blocking electrode needs its double layer: a Debye-resolved level)"
    return why


def _as(scene, cand):
    """The scene for a candidate: its settings, and settings its level does not take back at
    their defaults (a stabilisation without a solvent, the Kronecker solver off the levels
    that take it)."""
    level = cand.level
    for key, value in cand.settings:
        section, _, name = key.partition(".")
        scene = replace(scene, **{section: replace(getattr(scene, section), **{name: value})})
    if not level.takes_darcy:
        scene = replace(scene, mechanics=replace(scene.mechanics, solvent="instant"))
        scene = replace(scene, numerics=replace(scene.numerics, pressure_stabilisation=0.0))
    if scene.numerics.solver not in level.solvers:
        scene = replace(scene, numerics=replace(scene.numerics, solver="lu"))
    return replace(scene, model=level.name)


def _ranked(scene) -> list:
    """[(candidate, answers, estimated error, why not applicable)], cheapest first."""
    est = estimates(scene)
    rows = []
    for cand in candidates(scene):
        answers = all(a in cand.level.answers for a in scene.ask)
        error = sum(est[k] for k in cand.leaves_out)
        rows.append((cand, answers, error, _applicable(scene, cand)))
    return rows, est


def choose(scene) -> tuple[str, dict]:
    """(level name, model_choice) for a scene with model = "auto"."""
    asked, tol = list(scene.ask), scene.auto.tolerance
    rows, est = _ranked(scene)
    alternatives = [
        {
            "level": c.level.name,
            "settings": dict(c.settings),
            "answers": answers,
            "estimated_error": error,
            "leaves_out": list(c.leaves_out),
            **({"not_applicable": why} if why else {}),
        }
        for c, answers, error, why in rows
    ]
    ok = [r for r in rows if r[1] and r[3] is None and r[2] <= tol]
    if scene.electrodes and not any(r[1] and r[3] is None for r in rows):
        _no_electrode_level(asked, alternatives)
    if not ok:
        worst = min(alternatives, key=lambda a: (not a["answers"], a["estimated_error"]))
        raise SceneError(
            f"ask: {', '.join(asked)} cannot be answered within auto.tolerance = {tol:g} "
            f"by any level (best: {worst['level']}, estimated error "
            f"{worst['estimated_error']:.2g})"
        )
    cand, _, error, _ = ok[0]
    left = [k for k in cand.leaves_out if est[k] > 0] or ["nothing this scene has"]
    reason = (
        f"cheapest level answering {', '.join(asked)}; it leaves out "
        + ", ".join(f"{k} (estimated {est[k]:.2g})" if k in est else k for k in left)
        + f", within tolerance {tol:g}"
        + _electrode_reason(scene)
    )
    return cand.level.name, {
        "asked": asked,
        "times": [t for t in _times(scene) if math.isfinite(t)],
        "chosen": cand.level.name,
        "settings": _settings_why(scene, cand, rows, tol),
        "reason": reason,
        "estimated_error": error,
        "estimates": est,
        "alternatives": alternatives,
    }


def _times(scene) -> list:
    from .estimates import asked_times

    return [float(t) for t in asked_times(scene)]


def _settings_why(scene, cand, rows, tol: float) -> dict:
    """Every setting auto decided, with its value and why."""
    out = {}
    for key, value in cand.settings:
        rest = {k: v for k, v in cand.settings if k != key}
        others = [
            (c, e)
            for c, answers, e, why in rows
            if c.level is cand.level and dict(c.settings).get(key) != value and answers and why is None
        ]  # the same level with this setting changed, its other settings kept where there is one
        kept = [(c, e) for c, e in others if all(dict(c.settings).get(k) == v for k, v in rest.items())]
        others = kept or others
        if not others:
            why = _only_value(cand, key, value, rows)
        else:
            other, e = min(others, key=lambda r: r[0].cost)
            cheaper = other.cost < cand.cost
            why = f"{dict(other.settings)[key]} would be estimated at {e:.2g}" + (
                " (above the tolerance)" if cheaper else " and cost more"
            )
        out[key] = {"value": value, "why": why}
    if _fixed(scene, "bath.transport"):
        out["bath.transport"] = {"value": scene.bath.transport, "why": "set in the scene"}
    out.update(_numerics(scene, tol))
    return out


def _only_value(cand, key: str, value, rows) -> str:
    """Why a setting has the only value the level takes: the first reason another value fails."""
    for c, _, _, why in rows:
        other = dict(c.settings).get(key)
        if c.level is cand.level and other not in (None, value) and why is not None:
            return f"the only value this level takes here ({other}: {why.split(';')[0]})"
    return "the only value this level takes here"


def _numerics(scene, tol: float) -> dict:
    """time.scheme and time.tolerance from the work-precision data: the time error about
    TIME_ERROR_PER_TOLERANCE x time.tolerance must stay below a tenth of auto.tolerance."""
    scheme, t_tol = scene.time.scheme, scene.time.tolerance
    why_scheme = "kept: the work-precision data show it cheapest (or the scene's higher order)"
    if scheme == "dG0" and TIME_ERROR_PER_TOLERANCE["dG0"] * t_tol > tol / 10:
        scheme, why_scheme = "dG1", "dG(0) would need ~10x the slabs (work-precision data)"
    limit = tol / 10 / TIME_ERROR_PER_TOLERANCE[scheme]
    why_tol = (
        f"kept: time error ~{TIME_ERROR_PER_TOLERANCE[scheme] * t_tol:.2g} within a tenth of the tolerance"
    )
    if t_tol > limit:
        t_tol, why_tol = (
            limit,
            f"lowered so that the time error (~{tol / 10:.2g}) is a tenth of the tolerance",
        )
    return {
        "time.scheme": {"value": scheme, "why": why_scheme},
        "time.tolerance": {"value": t_tol, "why": why_tol},
    }


def resolve(scene) -> tuple[object, dict | None]:
    """The scene to run (model and the settings auto chose) and its model_choice."""
    if not levels.get(scene.model).chooser:
        return scene, None
    name, info = choose(scene)
    cand = chosen_candidate(scene, info)
    s = _as(scene, cand)
    numerics = info["settings"]
    s = replace(
        s,
        time=replace(
            s.time, scheme=numerics["time.scheme"]["value"], tolerance=numerics["time.tolerance"]["value"]
        ),
    )
    return validate(s), info


def chosen_candidate(scene, info) -> Candidate:
    settings = {k: v["value"] for k, v in info["settings"].items() if k in AUTO_SETTINGS}
    return next(
        c
        for c in candidates(scene)
        if c.level.name == info["chosen"] and all(settings.get(k) == v for k, v in c.settings)
    )


def run(scene, out, comm=None, workspace=None, resume: bool = False) -> dict:
    """The registry's runner for "auto": ``gelfem.api.run`` resolves the level first."""
    from .api import run as api_run

    return api_run(scene, out, progress=None)  # as the caller shows it
