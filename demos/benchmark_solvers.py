# %% [markdown]
# # LU against the block-preconditioned iterative solver
# The paper's fixed-domain case (1D half, 2D quarter; Debye layer resolved, h_min = Debye/4)
# on bulk meshes refined twice, each with `numerics.solver = "lu"` (MUMPS on the slab) and
# `"iterative"` (FGMRES + fieldsplit by field name: every field but the potential eliminated
# and factorised by MUMPS, the potential's Schur complement by BoomerAMG on the
# screened-Poisson and conductivity Laplacians). Shortened end times (a few slabs in 2D).
# Each also with `"kronecker"` (GMRES around the dG(1) slab's time-diagonalised
# preconditioner: one spatial LU in block low-rank factors). `--paper-3d` runs instead the 3D
# paper case to steady state (eighth cube, bulk 2 mm, growth 3, 162k slab unknowns; LU
# ~18 min, kronecker ~9.5 min on 2 ranks of a 2-core machine, README).
# Writes dofs, slabs, Newton iterations, Krylov iterations per Newton step (mean, max), wall
# time, peak memory and the gel-centre Na+ to CSV. `--newton-tolerance` runs instead the
# chemo-electro-mechanical level (kronecker) to steady state with numerics.newton_rtol = 1e-10
# (the default) .. 1e-4 (atol = rtol / 10, stol = 10 rtol): Newton iterations, Jacobians,
# wall time, V/V0 and gel-centre Na+ against the default's (1D half; 2D quarter unless quick).
#
#     python demos/benchmark_solvers.py [--quick] [--out out/benchmark]
#     mpirun -n 2 python demos/benchmark_solvers.py [--paper-3d | --newton-tolerance]
# Under CI=true (or --quick) only the 1D rows run. The rows share one process, so a row's
# peak memory (ru_maxrss) is at least every earlier row's: compare memory across processes
# (`--paper-3d` runs kronecker first for that reason).

# %%
import argparse
import csv
import os
import time
from pathlib import Path

from mpi4py import MPI

from gelfem import scene as scn
from gelfem.fem.driver import run

COMM = MPI.COMM_WORLD
GEO = {
    1: {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "growth": 1.3},
    2: {"dim": 2, "bath": [0.015, 0.015], "gel": [0.005, 0.005], "symmetry": "quarter", "growth": 1.3},
    3: {"dim": 3, "bath": [0.015] * 3, "gel": [0.005] * 3, "symmetry": "eighth", "growth": 3.0},
}
SOLVERS = ("lu", "iterative", "kronecker")


def scene(dim, bulk, solver, end, model="chemo-electric", **numerics):
    return scn.parse(
        {
            "model": model,
            "geometry": {**GEO[dim], "bulk_size": bulk},
            "time": {"end": end, "scheme": "dG1", "tolerance": 1e-2, "dt_max": 400.0},
            "numerics": {"solver": solver, **numerics},
            "output": {"xdmf": False, "png": False},
        }
    )


def row(dim, bulk, solver, end):
    t0 = time.perf_counter()
    s = run(scene(dim, bulk, solver, end), None)
    return {
        "dim": dim,
        "bulk_size": bulk,
        "solver": solver,
        "ranks": COMM.size,
        "end": end,
        "slab_dofs": s["mesh"]["slab_dofs"],
        "h_min_over_debye": s["mesh"]["h_min_over_debye"],
        "steps": s["steps"],
        "newton": s["newton_iterations"],
        "krylov_mean": s["linear_iterations_mean"],
        "krylov_max": s["linear_iterations_max"],
        "wall_s": time.perf_counter() - t0,
        "solve_s": s["timings"]["solve"],
        "memory_rank0": s["memory_peak"]["rank0"],
        "memory_max": s["memory_peak"]["max"],
        "gel_center_Na": s["gel_center"]["Na"],
        "donnan_potential": s["donnan_potential"],
    }


NEWTON_RTOLS = (1e-10, 1e-8, 1e-6, 1e-4)


def newton_rows(dim, bulk):
    """The chemo-electro-mechanical level to steady state at each Newton tolerance."""
    rows = []
    for rtol in NEWTON_RTOLS:
        tol = {"newton_rtol": rtol, "newton_atol": rtol / 10, "newton_stol": rtol * 10}
        sc = scene(dim, bulk, "kronecker", 3000.0, "chemo-electro-mechanical", **tol)
        t0 = time.perf_counter()
        s = run(sc, None)
        rows.append(
            {
                "dim": dim,
                "bulk_size": bulk,
                "ranks": COMM.size,
                "newton_rtol": rtol,
                "slab_dofs": s["mesh"]["slab_dofs"],
                "steps": s["steps"],
                "newton": s["newton_iterations"],
                "jacobians": s["linear_solves"],
                "wall_s": time.perf_counter() - t0,
                "swelling_ratio": s["swelling_ratio"],
                "statistical_swelling_ratio": s["statistical"]["swelling_ratio"],
                "gel_center_Na": s["gel_center"]["Na"],
            }
        )
    ref = rows[0]
    for r in rows:
        for key in ("swelling_ratio", "gel_center_Na"):
            r[f"{key}_change"] = abs(r[key] / ref[key] - 1)
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="out/benchmark")
    ap.add_argument("--paper-3d", action="store_true", help="the 3D paper case to steady state")
    ap.add_argument("--newton-tolerance", action="store_true", help="Newton tolerance series")
    a = ap.parse_args()
    quick = a.quick or bool(os.environ.get("CI"))
    if a.newton_tolerance:
        rows = newton_rows(1, 2.5e-4) + ([] if quick else newton_rows(2, 2.5e-4))
    elif a.paper_3d:  # LU and kronecker only: the iterative solver's transient is far slower
        rows = [row(3, 2e-3, solver, 3000.0) for solver in ("kronecker", "lu")]
    else:
        cases = [(1, b, 20.0) for b in (4e-4, 2e-4, 1e-4)]
        if not quick:  # the paper case (bulk 0.25 mm) and its bulk refinement series
            cases += [(2, b, 0.004) for b in (1e-3, 5e-4, 2.5e-4)]
        rows = [row(d, b, solver, end) for d, b, end in cases for solver in SOLVERS]
    if COMM.rank == 0:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        name = "newton_tolerance" if a.newton_tolerance else "solvers_3d" if a.paper_3d else "solvers"
        with open(out / f"{name}_{COMM.size}ranks.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        for r in rows:
            text = (f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in r.items())
            print(", ".join(text), flush=True)


if __name__ == "__main__":
    main()
