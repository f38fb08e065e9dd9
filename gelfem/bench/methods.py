"""The methods of the work-precision chart, as data: each is a list of settings (scene
overrides) and the name of the reference run it is measured against. Adding a level is
one entry in ``methods()``; a method whose model the scene parser does not accept, or that
does not apply to the scene, is skipped with its reason.

Scenes are derived from the bench scene (``base``): no field files or pictures, no slab
limit. The DE methods run on the scene's gel; a 1D scene's gel is lifted to a 2D square
(quarter) of the same side."""

from __future__ import annotations

from dataclasses import dataclass, field

from .. import levels
from ..geometry.box import smallest_debye

# The potential's trajectory is not among them: every run's first slab (time.dt_initial,
# 1 ms, against a charge-relaxation time of ~1e-10 s) steps over the double layer's
# relaxation after the bath exchange, so the potential at the first saved time is not
# converged in any run, the reference included (measured: -12.3 / -18.0 / -21.8 mV for
# dG1 / dG0 / dG2 at 1 ms, against -16.13 mV a few ms later). The cation at the gel
# centre does not move in that time.
RUN_ERRORS = ("cation_final", "cation_trajectory", "swelling_ratio_final", "swelling_ratio_trajectory")
MESH_ERRORS = RUN_ERRORS + ("donnan_potential_final",)
WINDOW_ERRORS = ("donnan_potential_final", "interface_potential_final")


@dataclass(frozen=True)
class Setting:
    label: str
    overrides: tuple = ()  # ((section, {key: value}), ...) applied to the base scene
    model: str | None = None  # None: the method's model
    dt_over_tau: float | None = None  # window methods: step / charge-relaxation time


@dataclass(frozen=True)
class Method:
    name: str
    settings: tuple[Setting, ...]
    reference: str  # a key of ``references()``
    model: str | None = None  # None: the scene's model
    kind: str = "run"  # "run": a whole run; "window": the first steps after t = 0
    note: str = ""  # what the method varies (for the CSV/figure legend)
    lift_2d: bool = False  # DE: lift a 1D scene to a 2D square
    errors: tuple = RUN_ERRORS  # error kinds reported (quantity_final / quantity_trajectory)


@dataclass(frozen=True)
class Reference:
    name: str  # written into the CSV
    setting: Setting
    model: str | None = None
    lift_2d: bool = False
    statistical: bool = False  # the homogeneous (continuum) statistical theory


@dataclass(frozen=True)
class Plan:
    tolerances: dict = field(default_factory=dict)  # scheme -> tolerances
    h_over_debye: tuple = (0.25, 0.5, 1.0, 2.0, 4.0)
    lattice_cells: tuple = (5, 10, 20)  # DE cells along the gel's half side
    window: float = 10.0  # window methods: t_end / tau
    window_dt_over_tau: tuple = (0.5, 0.25, 0.125, 0.0625)


def plan(quick: bool) -> Plan:
    if quick:
        tols = {
            "dG0": (1e-1, 3e-2, 1e-2, 3e-3),
            "dG1": (1e-1, 1e-2, 1e-3, 1e-4),
            "dG2": (1e-1, 1e-2, 1e-3, 1e-4),
        }
        return Plan(tols)
    tols = {
        "dG0": (1e-1, 3e-2, 1e-2, 3e-3, 1e-3),
        "dG1": (1e-1, 1e-2, 1e-3, 1e-4, 1e-5),
        "dG2": (1e-1, 1e-2, 1e-3, 1e-4, 1e-5),
    }
    return Plan(
        tols,
        h_over_debye=(0.25, 0.5, 1.0, 2.0, 4.0),
        lattice_cells=(5, 10, 20, 40),
        window_dt_over_tau=(0.5, 0.25, 0.125, 0.0625, 0.03125),
    )


def _time(scheme, tol) -> tuple:
    return (("time", {"scheme": scheme, "tolerance": tol}),)


def _mesh(scene, ratio, variable) -> tuple:
    return (
        ("geometry", {"interface_size": ratio * smallest_debye(scene)}),
        ("numerics", {"variable": variable}),
        ("time", {"scheme": "dG2", "tolerance": 1e-5}),
    )


def lattice_overrides(cells, scene) -> tuple:
    """A uniform lattice, run to the steady state (50 L^2/D) to compare with the statistical
    theory."""
    h = min(scene.geometry.gel) / 2 / cells
    steady = 50 * (min(scene.geometry.gel) / 2) ** 2 / min(sp.D for sp in scene.species)
    return (
        ("geometry", {"interface_size": h, "bulk_size": h, "cells": "quad"}),
        ("time", {"end": max(scene.time.end, steady)}),
    )


def methods(scene, p: Plan) -> list[Method]:
    out = [
        Method(
            s,
            tuple(Setting(f"tol {t:g}", _time(s, t)) for t in p.tolerances[s]),
            "time",
            note="time scheme, tolerance",
        )
        for s in ("dG0", "dG1", "dG2")
    ]
    for var in ("log", "concentration"):
        out.append(
            Method(
                f"{var} variable",
                tuple(Setting(f"h/Debye {r:g}", _mesh(scene, r, var)) for r in p.h_over_debye),
                "space",
                note="interface cell h_min/Debye (dG2, tol 1e-5)",
                errors=MESH_ERRORS,
            )
        )
    for coupling in ("staggered", "monolithic"):
        out.append(
            Method(
                f"{coupling} (t < {p.window:g} tau)",
                tuple(
                    Setting(
                        f"dt/tau {f:g}",
                        (("numerics", {"coupling": coupling}), ("time", {"scheme": "dG0"})),
                        dt_over_tau=f,
                    )
                    for f in p.window_dt_over_tau
                ),
                "window",
                kind="window",
                note="backward Euler steps after t = 0",
                errors=WINDOW_ERRORS,
            )
        )
    for level in gel_only_levels():
        out.append(
            Method(
                level,
                tuple(Setting(f"tol {t:g}", _time("dG1", t), level) for t in p.tolerances["dG1"]),
                f"{level} reference",
                model=level,
                note="level, tolerance",
            )
        )
    for lv in levels.by_cost(lambda lv: lv.lattice):
        out.append(
            Method(
                lv.style.get("label", lv.name),
                tuple(Setting(f"{n} cells/half side", lattice_overrides(n, scene)) for n in p.lattice_cells),
                "statistical",
                model=lv.name,
                lift_2d=True,
                note="lattice size",
            )
        )
    return out


def gel_only_levels() -> tuple[str, ...]:
    """The finite element levels of the gel alone (its bath as surface values)."""
    return tuple(lv.name for lv in levels.by_cost(lambda lv: lv.finite_element and lv.domain == "gel"))


def theory_level() -> str:
    """The homogeneous theory's level (the references of the deforming methods)."""
    return next(lv.name for lv in levels.by_cost(lambda lv: lv.homogeneous))


def references(scene, p: Plan) -> dict[str, Reference]:
    tight = min(min(t) for t in p.tolerances.values()) / 100
    refs = {
        "time": Reference(f"dG2 tol {tight:g}, scene mesh", Setting("ref", _time("dG2", tight))),
        "space": Reference(
            f"log variable, h/Debye {min(p.h_over_debye) / 2.5:g}, dG2 tol 1e-6",
            Setting("ref", _mesh(scene, min(p.h_over_debye) / 2.5, "log") + (("time", {"tolerance": 1e-6}),)),
        ),
        "window": Reference(
            "monolithic dG2, dt/tau 1/64", Setting("ref", (("time", {"scheme": "dG2"}),), dt_over_tau=1 / 64)
        ),
        "statistical": Reference(
            "statistical theory (homogeneous continuum)",
            Setting("ref"),
            model=theory_level(),
            lift_2d=True,
            statistical=True,
        ),
    }
    for level in gel_only_levels():
        refs[f"{level} reference"] = Reference(
            f"{level} dG2 tol {tight:g}", Setting("ref", _time("dG2", tight), level), model=level
        )
    return refs


def base(scene):
    """The bench scene without field files, pictures or slab limit."""
    return scene.with_(output={"xdmf": False, "png": False}, time={"max_slabs": 10**6})


def lifted(scene):
    """A 1D scene's gel and bath as a 2D quarter (the DE lattice needs 2D or 3D)."""
    g = scene.geometry
    if g.dim > 1:
        return scene
    return scene.with_(
        geometry={"dim": 2, "bath": (g.bath[0],) * 2, "gel": (g.gel[0],) * 2, "symmetry": "quarter"}
    )


def skip_reason(method: Method, scene) -> str | None:
    """Why a method cannot run on this scene, or None."""
    model = method.model or scene.model
    if model not in levels.names():
        return f"model {model!r} is not accepted by gelfem.scene (allowed: {', '.join(levels.names())})"
    own = levels.compose(scene)
    if method.kind == "window" and "staggered" not in own.couplings:
        staggered = [lv.name for lv in levels.by_cost(lambda lv: "staggered" in lv.couplings)]
        return f"the first-steps window (staggered against monolithic) is for {', '.join(staggered)} only"
    if method.model is None and not own.resolves_debye:
        fields = [lv.name for lv in levels.by_cost(lambda lv: lv.resolves_debye)]
        return f"needs a field model ({' or '.join(fields)}), scene is {scene.model!r}"
    return None


def apply(scene, setting: Setting, model: str | None, lift: bool):
    """The scene of one setting: the model (if another level) and the overrides."""
    s = lifted(scene) if lift else scene
    model = setting.model or model
    if model and model != s.model:
        s = s.with_(model=model)
    sections = {}
    for section, values in setting.overrides:
        sections.setdefault(section, {}).update(values)
    return s.with_(**sections) if sections else s
