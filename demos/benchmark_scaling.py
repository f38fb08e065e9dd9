# %% [markdown]
# # Parallel efficiency: strong and weak scaling, iteration counts against ranks
# The paper's 2D quarter (chemo-electric, Debye layer resolved, h_min = Debye/4) run under
# `mpirun -n P` for P = 1, 2 and, oversubscribed, 4 (this machine has 2 cores: the 4-rank
# rows show iteration counts and memory, their times are not a speedup):
# * strong: the same mesh (growth 1.3, 82k slab unknowns) on 1, 2, 4 ranks, LU over the whole
#   transient to 3000 s and the iterative solver (FGMRES + fieldsplit) over its first slabs;
# * weak: the interface grading refined with the rank count (growth 1.3 / 1.18 / 1.115:
#   41k, 82k, 166k dofs for 1, 2, 4 ranks), the first slabs with each solver.
# Every rank runs one BLAS thread (OPENBLAS_NUM_THREADS=1, as gelfem sets under mpirun), so
# 1 rank = 1 core; `serial_threads` rows are one rank with OpenBLAS on every core (the default
# of a plain `gelfem run`). Rows -> scaling.csv; a cost model fitted to the rows ->
# cost_model.json (time per slab unknown per Newton step, bytes per unknown).
#
#     python demos/benchmark_scaling.py [--quick] [--backends] [--out out/benchmark]
# --quick (or CI=true): the 1D case on 1 and 2 ranks, LU and iterative.
# --backends: instead, the distributed LU back-ends on the strong LU row (1 and 2 ranks, each
# run 3 times; medians -> backends.csv, every run -> backends_runs.csv): MUMPS as gelfem sets
# it, MUMPS with the root front factorised on one rank (ICNTL(13) = 1, no ScaLAPACK),
# SuperLU_DIST.
# --stagnant: instead, the rung that runs at scale: the electroneutral level with its bath at
# rest (`bath.transport = "diffusion"`), 3D eighth cube (5 mm gel in 15 mm of bath), the
# iterative solver, three 10-ms dG(1) slabs after the bath exchange. Strong: the largest mesh
# (bulk 0.5 mm, 176k slab unknowns) on 1, 2, 4 ranks, the 1- and 2-rank runs twice; weak: bulk
# 2 / 1.1 / 0.7 mm (27k, 55k, 97k slab unknowns) on 1, 2, 4 ranks; speedups from the solve
# time (the forms compiled beforehand by a warm-up run) -> stagnant.csv.

# %%
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve()
GEO_2D = {"dim": 2, "bath": [0.015, 0.015], "gel": [0.005, 0.005], "symmetry": "quarter", "bulk_size": 2.5e-4}
GEO_1D = {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "bulk_size": 2.5e-4}
SHORT = 0.004  # s: the first slabs of the transient (a few Newton solves)


def scene(geo, growth, solver, end, petsc=None):
    d = {
        "model": "chemo-electric",
        "geometry": {**geo, "growth": growth},
        "bath": {"salt_initial": 2.0, "salt": 1.0},
        "time": {"end": end, "scheme": "dG1", "tolerance": 1e-2, "dt_max": 400.0, "dt_initial": 1e-3},
        "numerics": {"solver": solver},
        "output": {"xdmf": False, "png": False, "checkpoint_every": 0},
    }
    if petsc:
        d["numerics"]["petsc"] = petsc
    return d


BACKENDS = {
    "mumps": {},
    "mumps_root_on_one_rank": {"mat_mumps_icntl_13": 1},
    "superlu_dist": {"pc_factor_mat_solver_type": "superlu_dist"},
}
REPEATS = 3


GEO_3D = {"dim": 3, "bath": [0.015] * 3, "gel": [0.005] * 3, "symmetry": "eighth"}


def stagnant_scene(bulk_size, slabs=3):
    return {
        "model": "electroneutral",
        "geometry": {**GEO_3D, "bulk_size": bulk_size, "growth": 1.3},
        "bath": {"salt_initial": 2.0, "salt": 1.0, "transport": "diffusion"},
        "time": {"end": 0.01 * slabs, "scheme": "dG1", "adaptive": False, "dt_initial": 0.01},
        "numerics": {"solver": "iterative"},
        "output": {"xdmf": False, "png": False, "checkpoint_every": 0},
    }


def stagnant_cases(quick):
    """(series, ranks, scene, threads): a warm-up run compiles the forms first."""
    if quick:
        return [("strong", p, stagnant_scene(4e-3, 1), None) for p in (1, 1, 2)]
    rows = [("warm-up", 1, stagnant_scene(2e-3, 1), None)]
    rows += [("strong", p, stagnant_scene(5e-4), None) for p in (1, 2, 4, 1, 2)]
    rows += [("weak", p, stagnant_scene(h), None) for p, h in ((1, 2e-3), (2, 1.1e-3), (4, 7e-4))]
    return rows


def backend_cases(quick):
    """The strong LU row (quick: the 1D case) with every back-end, 1 and 2 ranks; the repeats
    outermost, so that the machine's drift between batches reaches every back-end alike."""
    geo, growth, end = (GEO_1D, 1.3, 20.0) if quick else (GEO_2D, 1.3, 3000.0)
    return [
        (f"backend {name}", p, scene(geo, growth, "lu", end, opts), None)
        for _ in range(1 if quick else REPEATS)
        for name, opts in BACKENDS.items()
        for p in (1, 2)
    ]


def backend_table(rows):
    """Median wall time of each back-end and rank count, the 2-rank speedup of the medians."""
    out = []
    for name in BACKENDS:
        walls = {
            p: [r["wall_s"] for r in rows if r["series"] == f"backend {name}" and r["ranks"] == p]
            for p in (1, 2)
        }
        med = {p: float(np.median(w)) for p, w in walls.items()}
        one = next(r for r in rows if r["series"] == f"backend {name}" and r["ranks"] == 1)
        out.append(
            {
                "backend": name,
                "slab_dofs": one["slab_dofs"],
                "newton": one["newton"],
                "runs": len(walls[1]),
                "wall_1_rank_median": med[1],
                "wall_2_ranks_median": med[2],
                "speedup": med[1] / med[2],
                "walls_1_rank": ";".join(f"{w:.2f}" for w in walls[1]),
                "walls_2_ranks": ";".join(f"{w:.2f}" for w in walls[2]),
                "memory_max_1_rank": one["memory_max"],
            }
        )
    return out


def cases(quick):
    """(series, ranks, scene, threads) rows; threads None = one per rank."""
    if quick:
        return [
            ("strong", p, scene(GEO_1D, 1.3, solver, 20.0), None)
            for solver in ("lu", "iterative")
            for p in (1, 2)
        ]
    rows = [("serial_threads", 1, scene(GEO_2D, 1.3, "lu", 3000.0), "all")]
    rows += [("strong", p, scene(GEO_2D, 1.3, "lu", 3000.0), None) for p in (1, 2, 4)]
    rows += [("strong", p, scene(GEO_2D, 1.3, "iterative", SHORT), None) for p in (1, 2, 4)]
    for solver in ("lu", "iterative"):
        weak = ((1, 1.3), (2, 1.18), (4, 1.115))
        rows += [("weak", p, scene(GEO_2D, g, solver, SHORT), None) for p, g in weak]
        rows += [("serial_size", 1, scene(GEO_2D, g, solver, SHORT), None) for g in (1.18, 1.115)]
    return rows


def worker(scene_file: str, row_file: str) -> None:
    """One run under mpirun: rank 0 writes the row."""
    import time

    from mpi4py import MPI

    from gelfem import scene as scn
    from gelfem.fem.driver import run

    t0 = time.perf_counter()
    d = json.loads(Path(scene_file).read_text())
    s = run(scn.parse(d), None)
    wall = time.perf_counter() - t0
    if MPI.COMM_WORLD.rank == 0:
        row = {
            "ranks": MPI.COMM_WORLD.size,
            "solver": d["numerics"]["solver"],
            "growth": d["geometry"]["growth"],
            "end": d["time"]["end"],
            "dofs": s["mesh"]["dofs"],
            "slab_dofs": s["mesh"]["slab_dofs"],
            "slabs": s["steps"],
            "newton": s["newton_iterations"],
            "factorisations": s.get("linear_solves"),
            "krylov_mean": s["linear_iterations_mean"],
            "krylov_max": s["linear_iterations_max"],
            "wall_s": wall,
            "solve_s": s["timings"]["solve"],
            "memory_rank0": s["memory_peak"]["rank0"],
            "memory_max": s["memory_peak"]["max"],
            "gel_center_Na": s["gel_center"]["Na"],
            "gel_mean_Cl": s["gel_mean"]["Cl"],
        }
        Path(row_file).write_text(json.dumps(row))


def launch(series, ranks, d, threads, tmp: Path, i: int) -> dict:
    sf, rf = tmp / f"scene{i}.json", tmp / f"row{i}.json"
    sf.write_text(json.dumps(d))
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    for key in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        if threads == "all":
            env.pop(key, None)
        else:
            env[key] = "1"
    cmd = [sys.executable, str(HERE), "--worker", str(sf), str(rf)]
    if ranks > 1:
        cmd = ["mpirun", "--oversubscribe", "-n", str(ranks), *cmd]
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
    row = {"series": series, "threads": threads or "1 per rank", **json.loads(rf.read_text())}
    text = (f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items())
    print(", ".join(text), flush=True)
    return row


def derived(rows):
    """Speedup and efficiency of each strong/weak row against its 1-rank row (the latest one
    before it, where a series repeats its runs)."""

    def same(a, b):
        return all(a[k] == b[k] for k in ("series", "solver", "end"))

    for i, r in enumerate(rows):
        ones = [b for b in rows[: i + 1] if same(b, r) and b["ranks"] == 1]
        base = ones[-1] if ones else next((b for b in rows if same(b, r) and b["ranks"] == 1), None)
        if r["series"] == "strong" and base:
            r["speedup"] = base["wall_s"] / r["wall_s"]
            r["solve_speedup"] = base["solve_s"] / r["solve_s"]
            r["efficiency"] = r["speedup"] / r["ranks"]
        elif r["series"] == "weak" and base:
            r["efficiency"] = base["solve_s"] / r["solve_s"]
    return rows


def cost_model(rows):
    """Serial solve time per Newton step against slab unknowns, t = a N^b (least squares in
    log-log over the one-rank rows of each solver), the two-rank efficiency, and memory per
    slab unknown (the largest row, all ranks together)."""
    model = {}
    for solver in ("lu", "iterative"):
        one = [r for r in rows if r["ranks"] == 1 and r["solver"] == solver and r["threads"] != "all"]
        one = [r for r in one if r["series"] != "warm-up"]
        one = [r for r in one if r["end"] == SHORT] or one
        if len(one) < 2:
            continue
        n = np.array([r["slab_dofs"] for r in one], float)
        t = np.array([r["solve_s"] / max(r["newton"], 1) for r in one])
        b, loga = np.polyfit(np.log(n), np.log(t), 1)
        two = [r for r in rows if r["series"] == "strong" and r["ranks"] == 2 and r["solver"] == solver]
        big = max(one, key=lambda r: r["slab_dofs"])
        model[solver] = {
            "seconds_per_newton_step": f"{np.exp(loga):.3g} * N^{b:.3f}",
            "a": float(np.exp(loga)),
            "b": float(b),
            "two_rank_efficiency": two[0].get("efficiency") if two else None,
            "bytes_per_slab_unknown": big["memory_max"] / big["slab_dofs"],
            "extrapolated_1e8_dofs_s_per_newton_step_one_rank": float(np.exp(loga) * (2e8) ** b),
            "rows": len(one),
        }
    return model


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--backends", action="store_true", help="the LU back-ends instead")
    ap.add_argument("--stagnant", action="store_true", help="the stagnant-bath rung in 3D instead")
    ap.add_argument("--out", default="out/benchmark")
    ap.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        return worker(*a.worker)
    quick = a.quick or bool(os.environ.get("CI"))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        todo = backend_cases(quick) if a.backends else stagnant_cases(quick) if a.stagnant else cases(quick)
        rows = [launch(*c, Path(tmp), i) for i, c in enumerate(todo)]
    rows = derived(rows)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    name = "backends_runs.csv" if a.backends else "stagnant.csv" if a.stagnant else "scaling.csv"
    with open(out / name, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    if a.backends:
        table = backend_table(rows)
        with open(out / "backends.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(table[0]))
            w.writeheader()
            w.writerows(table)
        for r in table:
            print(
                f"{r['backend']}: 1 rank {r['wall_1_rank_median']:.3g} s, 2 ranks "
                f"{r['wall_2_ranks_median']:.3g} s, speedup {r['speedup']:.3g} (medians of {r['runs']})"
            )
        return
    model = cost_model(rows)
    model_file = out / ("stagnant_cost_model.json" if a.stagnant else "cost_model.json")
    model_file.write_text(json.dumps(model, indent=1))
    for r in rows:
        if "speedup" in r or "efficiency" in r:
            speedup = r.get("speedup", float("nan"))
            print(
                f"{r['series']} {r['solver']} ranks={r['ranks']} speedup={speedup:.3g} "
                f"efficiency={r['efficiency']:.3g} krylov_mean={r['krylov_mean']}"
            )
    print(json.dumps(model, indent=1))


if __name__ == "__main__":
    main()
