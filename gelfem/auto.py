"""model = "auto": the cheapest level that answers every asked item within ``auto.tolerance``.

Decided before any solve, from two estimates (numpy/scipy only, no dolfinx):
  * electroneutrality: the Debye length over the gel's size, as the volume fraction of the
    gel within one Debye length of its surface, lambda S/V = 2 lambda sum_i 1/side_i (2 d
    lambda/side for a cube): the double layer that the gel-only levels leave out;
  * rigid gel: |Q - 1| from the statistical theory, what a fixed domain misses of the gel's
    volume (and so of its fixed-charge concentration).
A level answers an item or not (the double layer needs the gel + bath levels, deformation a
deforming one); its estimated error is the largest estimate of what it leaves out.
"""

from __future__ import annotations

from dataclasses import replace

from .scene import ASK_ITEMS, DARCY_MODELS, KRONECKER_MODELS, SceneError, validate

COST_ORDER = ("statistical", "electroneutral", "porous-media", "chemo-electric", "chemo-electro-mechanical")
ANSWERS = {
    "statistical": {"equilibrium"},
    "electroneutral": {"equilibrium", "kinetics"},
    "porous-media": {"equilibrium", "kinetics", "deformation"},
    "chemo-electric": {"equilibrium", "kinetics", "double_layer"},
    "chemo-electro-mechanical": set(ASK_ITEMS),
}
LEAVES_OUT = {
    "statistical": ("electroneutrality",),
    "electroneutral": ("electroneutrality", "rigid_gel"),
    "porous-media": ("electroneutrality",),
    "chemo-electric": ("rigid_gel",),
    "chemo-electro-mechanical": (),
}


def estimates(scene) -> dict:
    """{"electroneutrality": Debye S/V of the gel, "rigid_gel": |Q - 1|}."""
    from .geometry.box import smallest_debye
    from .theory.statistical import equilibrium

    debye = smallest_debye(scene)
    walls = scene.mechanics.boundary in ("walls", "clamped") and scene.geometry.dim > 1
    try:
        eq = equilibrium(
            replace(scene, geometry=replace(scene.geometry, dim=scene.geometry.dim - (1 if walls else 0)))
        )
    except ValueError as err:
        raise SceneError(
            f"ask: no level can answer {', '.join(scene.ask)}: the statistical theory "
            f"finds no swelling equilibrium for this gel ({err})"
        ) from None
    return {
        "electroneutrality": 2.0 * debye * sum(1.0 / side for side in scene.geometry.gel),
        "rigid_gel": abs(eq["swelling_ratio"] - 1.0),
    }


def _applicable(scene, level: str) -> str | None:
    """Why a level cannot run this scene (None: it can)."""
    if level == "porous-media":
        full = {1: "half", 2: "quarter", 3: "eighth"}[scene.geometry.dim]
        if scene.geometry.symmetry != full or scene.mechanics.boundary == "clamped":
            return f"needs geometry.symmetry = {full!r} and a free or walls boundary"
    return None


def choose(scene) -> tuple[str, dict]:
    """(level, model_choice) for a scene with model = "auto"."""
    asked = list(scene.ask)
    tol = scene.auto.tolerance
    est = estimates(scene)
    alternatives = []
    chosen = None
    for level in COST_ORDER:
        missing = [a for a in asked if a not in ANSWERS[level]]
        error = max((est[k] for k in LEAVES_OUT[level]), default=0.0)
        why_not = _applicable(scene, level)
        ok = not missing and why_not is None and error <= tol
        alternatives.append(
            {
                "level": level,
                "answers": not missing,
                "estimated_error": error,
                "leaves_out": list(LEAVES_OUT[level]),
                **({"not_applicable": why_not} if why_not else {}),
            }
        )
        if ok and chosen is None:
            chosen = (level, error, missing)
    if chosen is None:
        worst = min(alternatives, key=lambda a: (not a["answers"], a["estimated_error"]))
        raise SceneError(
            f"ask: {', '.join(asked)} cannot be answered within auto.tolerance = {tol:g} "
            f"by any level (best: {worst['level']}, estimated error "
            f"{worst['estimated_error']:.2g})"
        )
    level, error, _ = chosen
    left = [k for k in LEAVES_OUT[level]]
    reason = (
        f"cheapest level answering {', '.join(asked)}; it leaves out "
        + (", ".join(f"{k} (estimated {est[k]:.2g})" for k in left) if left else "nothing")
        + f", within tolerance {tol:g}"
    )
    return level, {
        "asked": asked,
        "chosen": level,
        "reason": reason,
        "estimated_error": error,
        "estimates": est,
        "alternatives": alternatives,
    }


def resolve(scene) -> tuple[object, dict | None]:
    """The scene to run (model replaced when it was "auto") and its model_choice."""
    if scene.model != "auto":
        return scene, None
    level, info = choose(scene)
    if level not in DARCY_MODELS:  # mechanics.solvent = "darcy" means nothing without a gel's motion
        scene = replace(scene, mechanics=replace(scene.mechanics, solvent="instant"))
    if level != "porous-media":  # its P1-P1 pair is the only one stabilised
        scene = replace(scene, numerics=replace(scene.numerics, pressure_stabilisation=0.0))
    if scene.numerics.solver == "kronecker" and level not in KRONECKER_MODELS:
        scene = replace(scene, numerics=replace(scene.numerics, solver="lu"))  # dG(1) slabs only
    return validate(replace(scene, model=level)), info


def run(scene, out, **kw) -> dict:
    """The registry's runner for "auto": ``gelfem.api.run`` resolves the level first."""
    from .api import run as api_run

    return api_run(scene, out, progress=None)  # as the caller shows it
