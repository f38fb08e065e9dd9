# %% [markdown]
# # The porous medium's displacement / solvent pair under refinement
#
# The porous-media level's iterative solver (`numerics.solver = "iterative"`) is FGMRES
# around a Schur factorisation, displacement | chemistry, the chemistry's Schur complement
# preconditioned by a fixed-stress matrix. With P1 for both the displacement and the
# solvent's potential m the pair is not inf-sup stable and needs the pressure
# stabilisation (`numerics.pressure_stabilisation`, which lets the solvent in early); with a
# P2 displacement (`numerics.displacement_degree = 2`) the pair is stable without it.
#
# This benchmark runs the paper's gel (k = 1e-14 m^4/(N s)) on the eighth gel cube, three
# 1-ms dG(1) slabs after the bath exchange, at three bulk sizes, and prints the Krylov
# iterations per Newton step (mean, max) and their growth per refinement, for
#   * P1-P1 with c = 1/4 (the stabilised pair),
#   * P2-P1 without stabilisation,
# each with the default AMG sub-solves and with exact (MUMPS) sub-solves. The figures go
# to `out/benchmark/porous_pair.csv`. A benchmark, not a test: run it by hand,
#
#     python demos/benchmark_porous_pair.py [--dim 3] [--bulk 1e-3,5e-4,2.5e-4] [--quick]
#
# (`--quick`: 2D, two coarse meshes, seconds; the suite runs that.)

# %%
from __future__ import annotations

import argparse
import csv
import os
import time
from pathlib import Path

import gelfem
from gelfem.scene import SceneError

PAIRS = {
    "P1-P1, c = 1/4": {"numerics.pressure_stabilisation": 0.25},
    "P2-P1": {"numerics.displacement_degree": 2},
}
EXACT = {"fieldsplit_displacement_pc_type": "lu", "fieldsplit_chemistry_pc_type": "lu"}


def scene(dim: int, bulk: float) -> dict:
    geo = {1: ("half", 1), 2: ("quarter", 2), 3: ("eighth", 3)}[dim]
    return {
        "model": "porous-media",
        "geometry.dim": dim,
        "geometry.gel": [0.005] * dim,
        "geometry.bath": [0.015] * dim,
        "geometry.symmetry": geo[0],
        "geometry.bulk_size": bulk,
        "gel.permeability": 1e-14,
        "numerics.solver": "iterative",
        "time.end": 3e-3,
        "time.dt_initial": 1e-3,
        "time.adaptive": False,
        "output.xdmf": False,
        "output.png": False,
    }


def measure(dim: int, bulk: float, pair: str, exact: bool) -> dict | None:
    over = {**scene(dim, bulk), **PAIRS[pair]}
    if exact:
        over["numerics.petsc"] = EXACT
    t0 = time.perf_counter()
    try:
        s = gelfem.run(demo_scene(), overrides=over)
    except SceneError as err:  # e.g. more memory than the machine has
        print(f"{pair:>15s} bulk {bulk:8.3g} m: skipped ({err})", flush=True)
        return None
    return {
        "dim": dim,
        "bulk [m]": bulk,
        "pair": pair,
        "sub-solves": "exact" if exact else "AMG",
        "dofs": s["mesh"]["dofs"],
        "krylov_mean": s["linear_iterations_mean"],
        "krylov_max": s["linear_iterations_max"],
        "newton": s["newton_iterations"],
        "wall [s]": time.perf_counter() - t0,
        "swelling_ratio": s["swelling_ratio"],
    }


def demo_scene() -> Path:
    return Path(__file__).with_name("porous_media.toml")


# %%
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dim", type=int, default=3)
    ap.add_argument("--bulk", default="1e-3,5e-4,2.5e-4")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--pairs", default=";".join(PAIRS), help="separated by ';': " + "; ".join(PAIRS))
    ap.add_argument("--out", default="out/benchmark")
    a = ap.parse_args()
    dim, bulks = a.dim, [float(b) for b in a.bulk.split(",")]
    if a.quick or os.environ.get("CI"):
        dim, bulks = 2, [5e-4, 2.5e-4]
    rows = []
    for pair in a.pairs.split(";"):
        for exact in (False, True):
            series = []
            for bulk in bulks:
                r = measure(dim, bulk, pair, exact)
                if r is None:
                    continue
                rows.append(r)
                series.append(r["krylov_mean"])
                print(
                    f"{pair:>15s} {r['sub-solves']:>5s} bulk {bulk:8.3g} m  dofs {r['dofs']:7d}  "
                    f"Krylov {r['krylov_mean']:6.1f} (max {r['krylov_max']:3d})  {r['wall [s]']:7.1f} s",
                    flush=True,
                )
            growth = [b / a_ for a_, b in zip(series, series[1:])]
            print(f"{'':>15s} growth per refinement: {', '.join(f'{g:.2f}' for g in growth)}", flush=True)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "porous_pair.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {out / 'porous_pair.csv'}")


if __name__ == "__main__":
    main()
