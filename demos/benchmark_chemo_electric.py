# %% [markdown]
# # Speed against accuracy: the chemo-electric model
# Runs the paper's fixed-domain case in 1D and 2D (quarter, Debye-resolved) on several
# meshes with dG(0) and dG(1), and writes wall time, dofs, Newton iterations, slabs, LU
# factorisations and errors to CSV:
# * `steady_s`: the equilibrium (steady) solve alone;
# * `transient_s`: t = 0 to the end time (form compilation excluded: a warm-up run first);
#   every file output off (fields, pictures, checkpoints: a checkpoint costs ~10 ms, its
#   fsync, which is a fifth of a whole 1D run);
# * `donnan_err`: gel-centre Cl- at the end against the Donnan value (relative);
# * `trajectory_err`: the largest gap of the gel-centre Cl- history from a tightly converged
#   reference on the same mesh (dG(2), tolerance 2e-5), as a fraction of its total change.
# The sweep rows (`api_sweep_np*.csv`): 10 one-dimensional runs to the steady state (bath.salt
# from 0.5 to 2 mM, demos/fixed_domain_1d.toml without files) through `gelfem.run` in one
# process after a first one (mesh and compiled forms reused), against the same 10 as
# `gelfem run` processes.
# With --swelling (default when not --quick: the 1D rows always) the same for the
# chemo-electro-mechanical model (demos/swelling.toml's scene), plus `swelling_err`: the
# final V/V0 against the statistical theory, relative to its change (Q - 1), and the
# fixed-charge conservation error. The 2D swelling row has no dG(2) reference (too slow).
# Each swelling mesh also has a row with the solvent's permeation (`mechanics.solvent =
# "darcy"`, k = 1e-14, to 1e6 s, slab lengths 1 ms 4^k: the gel swells at the solvent's pace,
# ~1e4 s), run right after the instant row (dG(1), tolerance 1e-2) so that both see the same
# machine load;
# `vs_instant` is its wall time over the instant row's.
#
#     python demos/benchmark_chemo_electric.py [--quick] [--out out/benchmark] [--only-swelling]
#     mpirun -n 2 python demos/benchmark_chemo_electric.py
# Under CI=true (or --quick) only the 1D cases run.

# %%
import argparse
import csv
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI
from scipy.interpolate import PchipInterpolator

from gelfem import scene as scn
from gelfem.fem import problem as ce
from gelfem.fem.solvers.build import equilibrium_solver
from gelfem.fem.mesh import load_mesh
from gelfem.fem.driver import run
from gelfem.theory import donnan_state

COMM = MPI.COMM_WORLD


def say(*a):
    if COMM.rank == 0:
        print(*a, flush=True)


def case(dim, growth, bulk, scheme, tol, end=3000.0, model="chemo-electric", solvent="instant"):
    geo = (
        {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half"}
        if dim == 1
        else {"dim": 2, "bath": [0.015, 0.015], "gel": [0.005, 0.005], "symmetry": "quarter"}
    )
    geo.update(growth=growth, bulk_size=bulk)
    d = {
        "model": model,
        "geometry": geo,
        "time": {"end": end, "scheme": scheme, "tolerance": tol, "dt_max": 400.0},
        "output": {"xdmf": False, "png": False, "checkpoint_every": 0},
    }
    if solvent == "darcy":  # to the steady state at the solvent's pace
        d["mechanics"] = {"solvent": "darcy"}
        d["time"].update(end=1e6, dt_max=2e5, dt_ratio=4)  # as demos/swelling_darcy.toml
    return scn.parse(d)


def history(out: Path):
    with open(out / "history.csv") as fh:
        header = next(csv.reader(fh))
    rows = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1, ndmin=2)
    return rows[:, 0], rows[:, header.index("gel_centre_Cl [mol/m^3]")]


def steady_time(s, salt=None) -> float:
    """Wall time of the equilibrium solve with the bath at ``salt`` (default: initial)."""
    sm = load_mesh(s, COMM)
    p = ce.build(s, sm)
    salt = s.bath.salt_initial if salt is None else salt
    ce.set_bath(p, salt)
    ce.donnan_guess(p, salt)
    sol = equilibrium_solver(p)
    COMM.barrier()
    t0 = time.perf_counter()
    res = sol.solve()
    dt = time.perf_counter() - t0
    sol.destroy()
    assert res.converged
    return COMM.allreduce(dt, op=MPI.MAX)


def timed_run(s, out: Path):
    run(s.with_(time={"end": 1e-3}), out)  # warm-up: JIT compilation, caches
    COMM.barrier()
    t0 = time.perf_counter()
    summary = run(s, out)
    return summary, COMM.allreduce(time.perf_counter() - t0, op=MPI.MAX)


def measure(s, tag, out, ref_dir, t_steady, c_start, c_end) -> dict:
    """One timed run and its row; c_end None: the Donnan value of the diluted charge."""
    d = out / f"{tag}_{s.time.scheme}_{s.time.tolerance:g}"
    summ, wall = timed_run(s, d)
    if c_end is None:
        c_end = donnan_state((1, -1), (1.0, 1.0), 2.0 / summ["swelling_ratio"]).c_gel[1]
    row = {
        "case": tag,
        "model": s.model,
        "dim": s.geometry.dim,
        "ranks": COMM.size,
        "scheme": s.time.scheme,
        "tolerance": s.time.tolerance,
        "cells": summ["mesh"]["cells"],
        "dofs": summ["mesh"]["dofs"],
        "slab_dofs": summ["mesh"]["slab_dofs"],
        "h_min_over_debye": round(summ["mesh"]["h_min_over_debye"], 4),
        "steady_s": round(t_steady, 3),
        "transient_s": round(wall, 3),
        "slabs": summ["steps"],
        "newton_iterations": summ["newton_iterations"],
        "lu_factorisations": summ["linear_solves"],
        "donnan_err": abs(summ["gel_center"]["Cl"] - c_end) / c_end,
        "trajectory_err": "",
    }
    if ref_dir is not None:
        t_ref, c_ref = history(ref_dir)
        t, c = history(d)
        # the reference between its slab ends: monotone cubic (PCHIP) in log t, so that the
        # measure is not the reference's own linear-interpolation error
        ref = PchipInterpolator(np.log(t_ref[1:]), c_ref[1:])
        late = t > t_ref[1]
        row["trajectory_err"] = float(np.abs(c[late] - ref(np.log(t[late]))).max()) / (c_start - c_end)
    if s.model == "chemo-electro-mechanical":
        q, q_stat = summ["swelling_ratio"], summ["statistical"]["swelling_ratio"]
        row["solvent"] = summ["solvent"]
        row["swelling_err"] = abs(q - q_stat) / (q_stat - 1)
        row["swelling_max"] = summ["swelling_ratio_max"]
        row["fixed_charge_change"] = summ["fixed_charge_change"]
    say(" ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()))
    return row


SWEEP_SCENE = Path(__file__).resolve().parent / "fixed_domain_1d.toml"


def sweep_rows(out: Path) -> list[dict]:
    """10 steady 1D runs (bath.salt 0.5..2 mM): in one process through gelfem.run after a
    first run, and as 10 `gelfem run` processes (serial only)."""
    import gelfem

    salts = np.linspace(0.5, 2.0, 10)
    over = {"output.png": False, "output.xdmf": False}
    gelfem.run(SWEEP_SCENE, overrides={**over, "bath.salt": 1.0})  # the first one
    COMM.barrier()
    t0 = time.perf_counter()
    api = [gelfem.run(SWEEP_SCENE, overrides={**over, "bath.salt": float(c)}) for c in salts]
    t_api = COMM.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    rows = [
        {
            "case": "1d_sweep_api_in_process",
            "runs": len(salts),
            "total_s": round(t_api, 3),
            "per_run_s": round(t_api / len(salts), 4),
            "solve_s": round(sum(s["timings"]["solve"] for s in api), 3),
            "dofs": api[0]["mesh"]["dofs"],
        }
    ]
    if COMM.size == 1:
        out.mkdir(parents=True, exist_ok=True)
        scenes = []
        for c in salts:  # the same scenes as files (the command line takes no overrides)
            f = out / f"sweep_{c:.4f}.toml"
            text = SWEEP_SCENE.read_text().replace("salt = 1.0", f"salt = {c!r}")
            f.write_text(text.replace("every = 5", "every = 5\npng = false\nxdmf = false"))
            scenes.append(f)
        t0 = time.perf_counter()
        for f in scenes:
            subprocess.run(
                [sys.executable, "-m", "gelfem.cli", "run", str(f), "--out", str(out / f.stem)],
                check=True,
                capture_output=True,
            )
        t_cli = time.perf_counter() - t0
        rows.append(
            {
                "case": "1d_sweep_cli_processes",
                "runs": len(salts),
                "total_s": round(t_cli, 3),
                "per_run_s": round(t_cli / len(salts), 4),
                "solve_s": "",
                "dofs": api[0]["mesh"]["dofs"],
            }
        )
    for r in rows:
        say(" ".join(f"{k}={v}" for k, v in r.items()))
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="out/benchmark")
    ap.add_argument("--fine", action="store_true", help="also the 2D growth-1.15 mesh (slow)")
    ap.add_argument("--only2d", action="store_true", help="only the 2D meshes")
    ap.add_argument("--no-swelling", action="store_true", help="skip the mechanical model")
    ap.add_argument("--only-sweep", action="store_true", help="only the API/CLI sweep rows")
    ap.add_argument("--only-swelling", action="store_true", help="only the swelling rows")
    args = ap.parse_args()
    quick = args.quick or bool(os.environ.get("CI"))
    out = Path(args.out)
    meshes = [(1, 1.3, 2.5e-4), (1, 1.15, 1e-4)]
    if not quick:
        meshes += [(2, 1.3, 2.5e-4)]
        if args.fine:
            meshes += [(2, 1.15, 1e-4)]
    if args.only2d:
        meshes = [m for m in meshes if m[0] == 2]
    schemes = [("dG0", 2e-3), ("dG1", 2e-3), ("dG1", 1e-2)]
    if not args.only_swelling:
        sweep = sweep_rows(out / "sweep")
        if COMM.rank == 0:
            out.mkdir(parents=True, exist_ok=True)
            with open(out / f"api_sweep_np{COMM.size}.csv", "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=list(sweep[0]))
                w.writeheader()
                w.writerows(sweep)
    if args.only_sweep:
        return 0
    c_end = donnan_state((1, -1), (1.0, 1.0), 2.0).c_gel[1]
    c_start = donnan_state((1, -1), (2.0, 2.0), 2.0).c_gel[1]
    rows = []
    for dim, growth, bulk in [] if args.only_swelling else meshes:
        tag = f"{dim}d_g{growth}_b{bulk:g}"
        ref_scene = case(dim, growth, bulk, "dG2", 2e-5 if dim == 1 else 1e-4)
        run(ref_scene, out / f"{tag}_ref")
        t_steady = steady_time(ref_scene)
        for scheme, tol in schemes:
            s = case(dim, growth, bulk, scheme, tol)
            rows.append(measure(s, tag, out, out / f"{tag}_ref", t_steady, c_start, c_end))
    if not args.no_swelling:
        model = "chemo-electro-mechanical"
        for dim, growth, bulk in [m for m in meshes if m[1] == 1.3]:
            tag = f"{dim}d_g{growth}_b{bulk:g}_swelling"
            ref_dir = None
            if dim == 1:
                ref_dir = out / f"{tag}_ref"
                run(case(dim, growth, bulk, "dG2", 2e-5, model=model), ref_dir)
            # the swollen steady state straight from the equilibrium solver
            t_steady = steady_time(case(dim, growth, bulk, "dG1", 1e-2, model=model), 1.0)
            for scheme, tol in schemes if dim == 1 else [("dG1", 1e-2)]:
                s = case(dim, growth, bulk, scheme, tol, model=model)
                rows.append(measure(s, tag, out, ref_dir, t_steady, c_start, None))
            # permeation, right after the instant dG(1) 1e-2 row (same machine load)
            s = case(dim, growth, bulk, "dG1", 1e-2, model=model, solvent="darcy")
            rows.append(measure(s, tag + "_darcy", out, None, t_steady, c_start, None))
            rows[-1]["vs_instant"] = round(rows[-1]["transient_s"] / rows[-2]["transient_s"], 3)
    if COMM.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
        f = out / f"chemo_electric_np{COMM.size}.csv"
        with open(f, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(dict.fromkeys(k for r in rows for k in r)), restval="")
            w.writeheader()
            w.writerows(rows)
        say(f"wrote {f.resolve()}")


if __name__ == "__main__":
    sys.exit(main())
