"""``[auto] verify = true``: after the level auto chose has run, run the next candidate up (the
next one in cost that answers the scene's ``ask``, runs it and is estimated closer) and the
chosen one again, both on one mesh twice as coarse (the next level's surface cells for both:
the meshes' own errors, alike in both, cancel from the difference, which is then the
omission's) with a time tolerance four times as loose, and measure the difference of what is
asked: the gel-mean ions (kinetics) and V/V0 (deformation; 1 for a rigid level) at the asked
times, from both runs' histories (interpolated in log t), or the final gel-centre ions and
V/V0 when a run has no history (the statistical theory). The result goes to
``model_choice.verified_error``; above ``auto.tolerance`` gelfem warns (the run still exits
0) and names the next level up as the one that would meet it.
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import auto

COARSER = 2.0  # mesh: bulk cells this much larger
LOOSER = 4.0  # time.tolerance this much larger


def next_up(scene, info):
    """The cheapest candidate above the chosen one that answers the ask, runs the scene and is
    estimated closer to it (None: none)."""
    rows, _ = auto._ranked(scene)
    chosen = auto.chosen_candidate(scene, info)
    error = info["estimated_error"]
    above = [
        c for c, answers, e, why in rows if answers and why is None and c.cost > chosen.cost and e < error
    ]
    return above[0] if above else None


def coarse(scene):
    """The scene on a mesh ``COARSER`` times coarser, ``LOOSER`` times the time tolerance, no
    pictures or fields; to the steady state for an equilibrium question."""
    g = scene.geometry
    bulk = (g.bulk_size if g.bulk_size is not None else min(g.gel) / 25) * COARSER
    kinetic = any(a in ("kinetics", "deformation", "actuation") for a in scene.ask)
    t = replace(scene.time, tolerance=min(scene.time.tolerance * LOOSER, 0.05))
    if not kinetic:
        t = replace(t, end=t.steady_limit, steady=True)
    return replace(
        scene,
        geometry=replace(g, bulk_size=bulk),
        time=t,
        output=replace(scene.output, png=False, xdmf=False, checkpoint_every=0),
    )


def matched(scene, up_scene):
    """``scene`` on the surface cells of ``up_scene``'s mesh (``geometry.interface_size``)."""
    from .geometry.box import mesh_spec

    if scene.geometry.mesh or scene.geometry.geo:
        return scene
    return replace(scene, geometry=replace(scene.geometry, interface_size=mesh_spec(up_scene).interface_size))


def verify(original, info: dict, summary: dict) -> dict:
    """Run the next level up and the chosen one on its mesh, and measure (``original``: the
    scene as written, model auto)."""
    from .api import compute

    up = next_up(original, info)
    if up is None:
        return {"level": None, "verified_error": 0.0, "note": "no level above the chosen one runs this scene"}
    base = coarse(original)
    scene = auto._as(base, up)
    mine_scene = auto._as(matched(base, scene), auto.chosen_candidate(original, info))
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        other = compute(scene, Path(tmp) / "verify", checked=False)
        mine_summary = compute(mine_scene, Path(tmp) / "chosen", checked=False)
        cost = time.perf_counter() - t0
        mine = _history(Path(tmp) / "chosen")
        theirs = _history(Path(tmp) / "verify")
    error, how = _difference(original, mine_summary, mine, other, theirs)
    chosen_wall = float(summary.get("wall_time") or 0.0)
    result = {
        "level": up.label,
        "verified_error": error,
        "compared": how,
        "wall_s": round(cost, 3),
        "chosen_wall_s": round(chosen_wall, 3),
        "cost_ratio": round(cost / chosen_wall, 3) if chosen_wall > 0 else None,
    }
    if error > original.auto.tolerance:
        result["warning"] = (
            f"auto verify: {info['chosen']} differs from {up.label} (coarse mesh) by {error:.2g} in "
            f"{', '.join(original.ask)}, above auto.tolerance = {original.auto.tolerance:g}: "
            f"{up.label} would meet it"
        )
        from .api import _comm

        comm = _comm()
        if comm is None or comm.rank == 0:
            print(f"gelfem: warning: {result['warning']}", file=sys.stderr, flush=True)
    return result


def _history(out: Path | None) -> dict | None:
    f = None if out is None else out / "history.csv"
    if f is None or not f.exists():
        return None
    h = np.genfromtxt(f, delimiter=",", names=True)
    return {k: np.atleast_1d(np.asarray(h[k], dtype=float)) for k in h.dtype.names}


def _asked(h: dict, ask, times) -> dict:
    t = h["t_s"]
    keep = t > 0
    out = {}
    if "kinetics" in ask:
        for k in (k for k in h if k.startswith("gel_mean_")):
            out[k] = np.interp(np.log(times), np.log(t[keep]), h[k][keep])
    if "deformation" in ask or "actuation" in ask:
        v = h.get("swelling_ratio")
        out["V"] = np.ones(len(times)) if v is None else np.interp(np.log(times), np.log(t[keep]), v[keep])
    return out


def _final(summary: dict, ask) -> dict:
    out = {f"centre_{k}": np.array([v]) for k, v in (summary.get("gel_center") or {}).items()}
    if any(a in ask for a in ("deformation", "actuation", "equilibrium")):
        v = summary.get("swelling_ratio")
        out["V"] = np.array([1.0 if v is None else v])
    return out


def _difference(scene, summary, mine, other, theirs) -> tuple[float, str]:
    """Largest relative difference over the quantities both runs have."""
    times = np.array([t for t in auto._times(scene) if math.isfinite(t)])
    if mine is not None and theirs is not None and len(times):
        a, b, how = _asked(mine, scene.ask, times), _asked(theirs, scene.ask, times), "at the asked times"
    else:
        a, b, how = _final(summary, scene.ask), _final(other, scene.ask), "at the end"
    keys = [k for k in a if k in b]
    if not keys:
        return math.nan, "nothing in common"
    return max(float(np.max(np.abs(a[k] / b[k] - 1))) for k in keys), how
