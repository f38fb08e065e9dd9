"""``gelfem compare SCENE --out DIR [--levels a,b] [--quick]``: every level that applies to a
scene, on one geometry, side by side.

The scene's geometry is shared: the FE levels of the gel in its bath run on the scene's Gmsh
mesh (Debye-graded), the gel-only levels (electroneutral, porous-media) and the discrete
elements on its gel part. The discrete elements take the gel's cells of ``bulk_size``
without the Debye grading (``interface_size = bulk_size``): particles nm apart would need
a critical step of 1e-10 s. The gel-only levels likewise need no Debye grading.

Each level runs through ``gelfem.run`` into ``DIR/<level>/``; a level that does not apply
(``SceneError`` from its checks or its runner, e.g. discrete elements in 1D) becomes a row
with the reason. FE levels run on every rank, the numpy levels on rank 0 (as ``gelfem.run``
does); rank 0 writes:

* ``compare.csv``: one row per level; ``reference`` names the level each row is compared
  with (deforming levels: the statistical theory; fixed-domain levels: the chemo-electric
  level, else the electroneutral one), ``diff_*`` are relative differences to it; a scene
  with ``[[electrodes]]`` adds their potentials, currents, charges, the cell voltage and a
  strip's bending, compared with the chemo-electric level (``compare_electrodes``);
* ``figure7.png`` / ``figure7.csv``, ``swelling.png``, ``compare.pvd`` (``compare_figures``).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

from . import compare_electrodes as electrodes
from . import levels, stop
from .scene import Scene, SceneError, override

SOLVENT_TIMES = 50.0  # porous-media runs to 50 poroelastic times L^2/(k M)


@dataclass
class LevelRun:
    level: str
    scene: Scene | None = None
    out: Path | None = None
    summary: dict | None = None
    reason: str = ""
    profiles: dict = field(default_factory=dict)  # state -> {"x": ..., "c_A": ..., species}


def level_names() -> tuple[str, ...]:
    """The levels compare runs (``Level.in_compare``), cheapest first."""
    return tuple(lv.name for lv in levels.by_cost(lambda lv: lv.in_compare))


def parse_levels(text: str | None) -> tuple[str, ...]:
    """The ``--levels`` list (default: all); SceneError naming ``--levels`` for unknown names."""
    LEVELS = level_names()
    if text is None:
        return LEVELS
    if not text.strip():
        raise SceneError(f"--levels: an empty list; allowed: {', '.join(LEVELS)} (comma-separated)")
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in LEVELS]
    if bad or not names:
        raise SceneError(f"--levels: {', '.join(bad) or text!r} not known; allowed: {', '.join(LEVELS)}")
    return tuple(n for n in LEVELS if n in names)


def quick_overrides(scene: Scene) -> dict:
    """Coarser cells and slabs for ``--quick``: at most 10 bulk cells per gel half-side,
    growth 2 from the Debye layer, slab tolerance 5e-2, fields only at the first and last
    slab, no per-level pictures."""
    g = scene.geometry
    coarse = min(g.gel) / 20
    return {
        "geometry.bulk_size": max(g.bulk_size or 0.0, coarse),
        "geometry.growth": max(g.growth, 2.0),
        "time.tolerance": max(scene.time.tolerance, 5e-2),
        "output.every": 0,
        "output.png": False,
    }


def level_overrides(scene: Scene, name: str) -> dict:
    """What a level changes in the shared scene (see the module docstring)."""
    ov: dict = {"model": name, "output.xdmf": True}  # the profiles and the .pvd read the fields
    g = scene.geometry
    lv = levels.get(name)
    if lv.compare_overrides is not None:
        ov.update(lv.compare_overrides(scene))
    if not lv.takes_darcy and scene.mechanics.solvent == "darcy":
        ov["mechanics.solvent"] = "instant"  # a level without a deforming gel has no solvent
    permeates = lv.takes_darcy and any(b.permeates for b in lv.composed(scene).blocks)
    if not permeates and scene.numerics.pressure_stabilisation > 0:
        ov["numerics.pressure_stabilisation"] = 0.0  # a Darcy solvent's P1-P1 pair only
    if permeates:  # the solvent's pace
        half = min(g.gel) / 2
        M = 2 * scene.gel.shear_modulus * (1 - scene.gel.poisson_ratio) / (1 - 2 * scene.gel.poisson_ratio)
        end = max(scene.time.end, SOLVENT_TIMES * half**2 / (scene.gel.permeability * M))
        ov.update({"time.end": end, "time.dt_max": max(scene.time.longest, end / 5)})
    return ov


def _scene_for(scene: Scene, name: str, quick: bool) -> Scene:
    ov = quick_overrides(scene) if quick else {}
    ov.update(level_overrides(scene, name))
    lv_scene = override(scene, ov)
    levels.get(name).validate(lv_scene)
    return lv_scene


def run_levels(scene: Scene, out: Path, names, quick: bool = False, log=print) -> list[LevelRun]:
    from . import api
    from .outdir import prepare

    runs = []
    for name in names:
        r = LevelRun(name, out=out / name)
        runs.append(r)
        try:
            r.scene = _scene_for(scene, name, quick)
        except SceneError as err:
            r.reason = f"does not apply: {err}"
            log(f"gelfem compare: {name} skipped ({err})")
            continue
        # out/<level> a usable directory holding this run only (exit 2 on every rank if not)
        api.on_rank0(lambda: prepare(r.out, lock=False))
        try:
            log(f"gelfem compare: {name} -> {r.out}")
            r.summary = api.run(r.scene, r.out, progress=None)  # as the caller shows it
        except SceneError as err:
            r.reason = f"does not apply: {err}"
            log(f"gelfem compare: {name} skipped ({err})")
        except Exception as err:
            from .errors import is_run_failure, one_line

            if not is_run_failure(err) or isinstance(err, stop.Interrupted):
                raise  # a bug, or a signal: it ends `gelfem compare`
            r.reason = f"run stopped: {one_line(err)}"
            log(f"gelfem compare: {name} stopped ({one_line(err)})")
    return runs


def _reference(run: LevelRun, by_name: dict) -> LevelRun | None:
    """The first of the level's ``references`` that ran."""
    for n in levels.get(run.level).references:
        ref = by_name.get(n)
        if ref is not None and ref.summary is not None and ref is not run:
            return ref
    return None


def _rel(a, b) -> float:
    if a is None or b is None:
        return math.nan
    return abs(a - b) / max(abs(b), 1e-300)


def fixed_charge(run: LevelRun) -> float | None:
    """c_A at the gel centre: the summary's value, else the steady profile's at x = 0."""
    s = run.summary
    for key in ("fixed_charge_center", "fixed_charge"):
        if isinstance(s.get(key), (int, float)):
            return float(s[key])
    prof = run.profiles.get("steady")
    if prof is not None and len(prof["x"]):
        return float(prof["c_A"][0])
    return None


def rows(runs: list[LevelRun], species: tuple[str, ...]) -> list[dict]:
    by_name = {r.level: r for r in runs}
    out = []
    for r in runs:
        row = {"level": r.level, "status": "ran" if r.summary is not None else "skipped", "reason": r.reason}
        if r.summary is not None:
            s = r.summary
            mesh = s.get("mesh") or {}
            row.update(
                wall_time=s.get("wall_time"),
                solve_time=(s.get("timings") or {}).get("solve"),
                dofs=mesh.get("dofs"),
                particles=mesh.get("particles"),
                swelling_ratio=s.get("swelling_ratio"),
                fixed_charge=fixed_charge(r),
                interface_potential=s.get("interface_potential"),
            )
            row.update(electrodes.values(s))
            for sp in species:
                row[f"gel_center_{sp}"] = (s.get("gel_center") or {}).get(sp)
            ref = _reference(r, by_name)
            if ref is not None:
                rs = ref.summary
                row["reference"] = ref.level
                row["diff_gel_center"] = max(
                    _rel(row[f"gel_center_{sp}"], (rs.get("gel_center") or {}).get(sp)) for sp in species
                )
                row["diff_fixed_charge"] = _rel(row["fixed_charge"], fixed_charge(ref))
                if levels.get(r.level).is_deforming:
                    row["diff_swelling_ratio"] = _rel(row["swelling_ratio"], rs.get("swelling_ratio"))
        out.append(row)
    electrodes.add_diffs(out)
    return out


def columns(species: tuple[str, ...]) -> list[str]:
    return (
        ["level", "status", "wall_time", "solve_time", "dofs", "particles", "swelling_ratio"]
        + [f"gel_center_{sp}" for sp in species]
        + ["fixed_charge", "interface_potential", "reference", "diff_gel_center", "diff_fixed_charge"]
        + ["diff_swelling_ratio", "reason"]
    )


def write_csv(path: Path, table: list[dict], species: tuple[str, ...]) -> None:
    cols = columns(species)
    cols[-1:-1] = electrodes.columns(table)  # a scene with electrodes: theirs, before the reason
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for row in table:
            w.writerow([_cell(row.get(c)) for c in cols])


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.10g}"
    return str(v)


def result_table(table: list[dict], species: tuple[str, ...]) -> str:
    """compare.csv's main columns as aligned text: level, status, wall time, V/V0, the gel
    centre's ions, the largest difference against the reference level, and why a level was
    skipped or stopped; with electrodes, the cell voltage and a strip's tip deflection."""
    head = ["level", "status", "wall [s]", "V/V0"] + [f"{sp} [mM]" for sp in species]
    with_electrodes = any(r.get("voltage") is not None for r in table)
    head += ["voltage [V]", "tip [m]"] if with_electrodes else []
    head += ["vs", "max diff", "note"]

    def num(v, fmt):
        return "" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)

    lines = []
    for r in table:
        diffs = [
            r.get(k) for k in ("diff_gel_center", "diff_fixed_charge", "diff_swelling_ratio", "diff_voltage")
        ]
        diffs = [d for d in diffs if d is not None and not math.isnan(d)]
        cells = [r["level"], r["status"], num(r.get("wall_time"), ".3g"), num(r.get("swelling_ratio"), ".5g")]
        cells += [num(r.get(f"gel_center_{sp}"), ".5g") for sp in species]
        cells += electrodes.text_cells(r) if with_electrodes else []
        cells += [
            r.get("reference") or r.get("electrode_reference") or "",
            num(max(diffs), ".2g") if diffs else "",
            r.get("reason") or "",
        ]
        lines.append(cells)
    widths = [max(len(str(c)) for c in col) for col in zip(head, *lines)]
    rows = [head] + lines
    return "\n".join("  ".join(str(c).ljust(w) for c, w in zip(row, widths)).rstrip() for row in rows)


def compare(path_or_scene, out, names=None, quick: bool = False, log=print) -> list[dict]:
    """Run the levels ``names`` (default: all that apply) of a scene into ``out``; write the
    CSV, figures and the .pvd on rank 0; return the CSV rows."""
    from . import api
    from . import compare_figures as figures

    scene = api.scene_of(path_or_scene)
    out = Path(out)
    comm = api._comm()
    rank0 = comm is None or comm.rank == 0
    say = log if rank0 else (lambda *a, **k: None)
    runs = run_levels(scene, out, names or level_names(), quick, say)
    species = tuple(sp.name for sp in scene.species)
    if comm is not None:
        comm.barrier()
    table = None
    if rank0:
        out.mkdir(parents=True, exist_ok=True)
        for r in runs:
            if r.summary is not None:
                r.profiles = figures.axis_profiles(r)
        table = rows(runs, species)
        write_csv(out / "compare.csv", table, species)
        written = figures.write_all(runs, scene, out)
        names = ", ".join(Path(p).name for p in written)
        say(f"gelfem compare: wrote {(out / 'compare.csv').resolve()}, {names}")
    if comm is not None and comm.size > 1:
        table = comm.bcast(table, root=0)
    return table
