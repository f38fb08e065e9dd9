# %% [markdown]
# # Model no more than a scene needs: the gel-only levels against the full ones
# Side by side, one run each, rows in one CSV (`levels.csv`):
# * the paper's 2D case (quarter, demos/fixed_domain.toml), ion transient to 3000 s at the same
#   time tolerance: chemo-electric (gel + bath, Debye-resolved) and electroneutral (gel only);
#   `centre_Na_err`: the largest relative gap of the electroneutral gel-centre Na+ history from
#   the chemo-electric one (interpolated in log t, t >= 0.1 s). The paper's bath is 5 mm of
#   stagnant water: its own diffusion delays the gel by hundreds of seconds, which no gel-only
#   level can know (it assumes the stirred bath of its surface values). So a second
#   chemo-electric row has the bath the electroneutral level assumes: a thin (0.3 mm) shell,
#   well mixed (diffusivity x 1e4), held at the new salt by its outer boundary;
# * porous-media swelling to steady state: the 2D quarter and the 3D eighth gel (k = 1e-14);
#   `swelling_err`: final V/V0 against the statistical theory.
# `wall_s` is the whole run (mesh, form compilation, all slabs).
#
#     python demos/benchmark_levels.py [--quick] [--out out/benchmark]
# With --quick (or CI=true) the 1D versions run instead.

# %%
import argparse
import csv
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from mpi4py import MPI

from gelfem import scene as scn
from gelfem.fem import driver as runner

COMM = MPI.COMM_WORLD
DEMOS = Path(__file__).resolve().parent


def say(*a):
    if COMM.rank == 0:
        print(*a, flush=True)


def timed(run, scene, out):
    t0 = time.perf_counter()
    summary = run(scene, out)
    return summary, time.perf_counter() - t0


def centre_na(out: Path):
    rows = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1, ndmin=2)
    return rows[:, 0], rows[:, 5]  # t, gel_centre_<first species>


def chemo_electric_well_mixed(scene, mixing=1e4, shell=3e-4):
    """The chemo-electric run with the electroneutral level's bath (API: bath_mixing)."""
    from gelfem.fem import problem as ce
    from gelfem.fem.solvers.build import equilibrium_solver
    from gelfem.fem.stepping.march import march
    from gelfem.fem.mesh import load_mesh
    from gelfem.fem.output.probes import NodeProbe

    t0 = time.perf_counter()
    s = scene.with_(geometry={"bath": [g + 2 * shell for g in scene.geometry.gel]})
    sm = load_mesh(s)
    p = ce.build(s, sm, bath_mixing=mixing)
    ce.set_bath(p, s.bath.salt_initial)
    ce.donnan_guess(p, s.bath.salt_initial)
    sol = equilibrium_solver(p)
    res = sol.solve()
    sol.destroy()
    assert res.converged
    probe = NodeProbe(p.W1, np.zeros(s.geometry.dim))
    ce.set_bath(p, s.bath.salt)
    ce.exchange_bath(p, s.bath.salt_initial, s.bath.salt)
    tm = s.time
    hist, newton, lin, n = [], res.iterations, 0, 0
    for st in march(p, tm.end, tm.dt_initial, tm.dt_max, tm.tolerance, tm.max_slabs):
        hist.append((st.t, float(np.exp(probe.values(p.w1, p.nf)[0]) * p.scales.concentration)))
        newton, lin, n = newton + st.iterations, lin + st.linear_solves, st.slab
    summary = {
        "mesh": {"cells": sm.cells, "dofs": p.W1.dofmap.index_map.size_global * p.nf},
        "steps": n,
        "newton_iterations": newton,
        "linear_solves": lin,
    }
    t, na = np.array(hist).T
    return summary, time.perf_counter() - t0, t, na


def history_gap(t_a, a, t_b, b, t_min=0.1):
    m = t_a >= t_min
    return float(np.max(np.abs(a[m] - np.interp(np.log(t_a[m]), np.log(t_b), b)) / a[m]))


def row(case, level, summary, wall, **extra):
    m = summary["mesh"]
    return {
        "case": case,
        "level": level,
        "cells": m["cells"],
        "dofs": m["dofs"],
        "slabs": summary["steps"],
        "newton": summary["newton_iterations"],
        "linear_solves": summary["linear_solves"],
        "wall_s": round(wall, 3),
        **extra,
    }


# %%
def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="out/benchmark")
    args = ap.parse_args()
    quick = args.quick or bool(os.environ.get("CI"))
    out = Path(args.out)
    rows = []

    # ---- ion transient: chemo-electric vs electroneutral on the same scene
    paper = scn.load(DEMOS / ("fixed_domain_1d.toml" if quick else "fixed_domain.toml"))
    paper = paper.with_(output={"xdmf": False, "png": False})
    if quick:
        paper = paper.with_(time={"tolerance": 1e-2})
    case = f"{paper.geometry.dim}D paper case, transient to {paper.time.end:g} s"
    ce_sum, ce_wall = timed(runner.run, paper, out / "ce")
    en_scene = scn.validate(replace(paper, model="electroneutral"))
    en_sum, en_wall = timed(runner.run, en_scene, out / "en")
    t_ce, na_ce = centre_na(out / "ce")
    t_en, na_en = centre_na(out / "en")
    err = history_gap(t_en, na_en, t_ce[1:], na_ce[1:])
    wm_sum, wm_wall, t_wm, na_wm = chemo_electric_well_mixed(paper)
    err_wm = history_gap(t_en, na_en, t_wm, na_wm)
    rows.append(row(case + ", stagnant 5 mm bath", "chemo-electric", ce_sum, ce_wall, speedup=1.0))
    rows.append(
        row(
            case + ", stagnant 5 mm bath",
            "electroneutral",
            en_sum,
            en_wall,
            speedup=round(ce_wall / en_wall, 2),
            centre_Na_err=f"{err:.3g}",
        )
    )
    rows.append(row(case + ", well-mixed bath", "chemo-electric", wm_sum, wm_wall, speedup=1.0))
    rows.append(
        row(
            case + ", well-mixed bath",
            "electroneutral",
            en_sum,
            en_wall,
            speedup=round(wm_wall / en_wall, 2),
            centre_Na_err=f"{err_wm:.3g}",
        )
    )
    say(
        f"{case}: chemo-electric {ce_wall:.2f} s (well-mixed thin bath {wm_wall:.2f} s), "
        f"electroneutral {en_wall:.2f} s ({ce_wall / en_wall:.1f}x / {wm_wall / en_wall:.1f}x); "
        f"gel-centre Na history within {err:.2g} of the stagnant-bath run, {err_wm:.2g} of the "
        "well-mixed one"
    )

    # ---- porous-media swelling to steady state
    dims = (1,) if quick else (2, 3)
    for dim in dims:
        geo = {
            1: {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "bulk_size": 1e-4},
            2: {"dim": 2, "bulk_size": 2.5e-4},
            3: {"dim": 3, "bath": [0.015] * 3, "gel": [0.005] * 3, "symmetry": "eighth", "bulk_size": 5e-4},
        }[dim]
        s = scn.parse(
            {
                "model": "porous-media",
                "geometry": geo,
                "gel": {"permeability": 1e-14},
                "time": {"end": 1e6, "dt_max": 2e5, "tolerance": 1e-2},
                "output": {"xdmf": False, "png": False, "checkpoint_every": 0},
            }
        )
        summ, wall = timed(runner.run, s, out / f"pm{dim}")
        Q = summ["statistical"]["swelling_ratio"]
        name = {1: "1D half", 2: "2D quarter", 3: "3D eighth"}[dim]
        rows.append(
            row(
                f"porous-media {name} gel to steady state",
                "porous-media",
                summ,
                wall,
                swelling_err=f"{abs(summ['swelling_ratio'] / Q - 1):.3g}",
                swelling_monotone=summ["swelling_monotone"],
            )
        )
        say(
            f"porous-media {name}: {wall:.2f} s, V/V0 = {summ['swelling_ratio']:.7f} "
            f"(statistical {Q:.7f}), {summ['steps']} slabs"
        )

    if COMM.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        keys = []
        for r in rows:
            keys += [k for k in r if k not in keys]
        with open(out / f"levels_np{COMM.size}.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=keys)
            w.writeheader()
            w.writerows(rows)
        say(f"wrote {out / f'levels_np{COMM.size}.csv'}")


if __name__ == "__main__":
    main()
