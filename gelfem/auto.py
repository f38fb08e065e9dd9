"""model = "auto": the cheapest level that answers every asked item within ``auto.tolerance``.

Decided before any solve, from two estimates (numpy/scipy only, no dolfinx):
  * electroneutrality: the Debye length over the gel's size, as the volume fraction of the
    gel within one Debye length of its surface, lambda S/V (a box: 2 lambda sum_i 1/side_i,
    2 d lambda/side for a cube; a sphere 6 lambda/d, a disk 4 lambda/d, a cylinder lambda
    (4/d + 2/L)): the double layer that the gel-only levels leave out;
  * rigid gel: |Q - 1| from the statistical theory, what a fixed domain misses of the gel's
    volume (and so of its fixed-charge concentration).
A level answers an item or not (the double layer needs the gel + bath levels, deformation a
deforming one); its estimated error is the largest estimate of what it leaves out.
"""

from __future__ import annotations

from dataclasses import replace

from . import levels
from .scene import SceneError, validate


def candidates() -> tuple:
    """The levels auto may choose, cheapest first (``Level.auto_candidate``)."""
    return levels.by_cost(lambda lv: lv.auto_candidate)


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
        "electroneutrality": debye * _surface_per_volume(scene.geometry),
        "rigid_gel": abs(eq["swelling_ratio"] - 1.0),
    }


def _surface_per_volume(geometry) -> float:
    """S/V of the whole gel (perimeter / area in 2D; 2/L in 1D) from its shape and extents (a
    mesh file or script: the box around its gel)."""
    from .geometry.shapes import volume_and_surface

    shape = geometry.shape if geometry.mesh is None and geometry.geo is None else "box"
    volume, surface = volume_and_surface(shape, geometry.dim, tuple(geometry.gel))
    return surface / volume


def _applicable(scene, level) -> str | None:
    """Why a level cannot run this scene (None: it can): its own checks."""
    try:
        level.validate(_as(scene, level))
    except SceneError as err:
        return str(err)
    return None


def _as(scene, level):
    """The scene for ``level``: settings the level does not take fall back to their defaults
    (a Darcy solvent without a deforming gel, a stabilisation without a solvent, the
    Kronecker solver off the levels that take it)."""
    if not level.takes_darcy:
        scene = replace(scene, mechanics=replace(scene.mechanics, solvent="instant"))
        scene = replace(scene, numerics=replace(scene.numerics, pressure_stabilisation=0.0))
    if scene.numerics.solver not in level.solvers:
        scene = replace(scene, numerics=replace(scene.numerics, solver="lu"))
    return replace(scene, model=level.name)


def choose(scene) -> tuple[str, dict]:
    """(level name, model_choice) for a scene with model = "auto"."""
    asked = list(scene.ask)
    tol = scene.auto.tolerance
    est = estimates(scene)
    alternatives = []
    chosen = None
    for lv in candidates():
        missing = [a for a in asked if a not in lv.answers]
        error = max((est[k] for k in lv.leaves_out), default=0.0)
        why_not = _applicable(scene, lv)
        ok = not missing and why_not is None and error <= tol
        alternatives.append(
            {
                "level": lv.name,
                "answers": not missing,
                "estimated_error": error,
                "leaves_out": list(lv.leaves_out),
                **({"not_applicable": why_not} if why_not else {}),
            }
        )
        if ok and chosen is None:
            chosen = (lv, error, missing)
    if chosen is None:
        worst = min(alternatives, key=lambda a: (not a["answers"], a["estimated_error"]))
        raise SceneError(
            f"ask: {', '.join(asked)} cannot be answered within auto.tolerance = {tol:g} "
            f"by any level (best: {worst['level']}, estimated error "
            f"{worst['estimated_error']:.2g})"
        )
    level, error, _ = chosen
    left = list(level.leaves_out)
    reason = (
        f"cheapest level answering {', '.join(asked)}; it leaves out "
        + (", ".join(f"{k} (estimated {est[k]:.2g})" for k in left) if left else "nothing")
        + f", within tolerance {tol:g}"
    )
    return level.name, {
        "asked": asked,
        "chosen": level.name,
        "reason": reason,
        "estimated_error": error,
        "estimates": est,
        "alternatives": alternatives,
    }


def resolve(scene) -> tuple[object, dict | None]:
    """The scene to run (model replaced when it was "auto") and its model_choice."""
    if not levels.get(scene.model).chooser:
        return scene, None
    name, info = choose(scene)
    return validate(_as(scene, levels.get(name))), info


def run(scene, out, comm=None, workspace=None, resume: bool = False) -> dict:
    """The registry's runner for "auto": ``gelfem.api.run`` resolves the level first."""
    from .api import run as api_run

    return api_run(scene, out, progress=None)  # as the caller shows it
