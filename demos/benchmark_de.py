# %% [markdown]
# # Discrete element throughput, and side by side with LAMMPS
# Beam-force evaluations per second and velocity-Verlet steps per second for regular
# Hrennikoff lattices of 1e3 to 1e6 beams, one core, in 2D (square cells with diagonals, 2D
# corotational beams) and 3D (cubes with face diagonals, 3D beams with three rotations per
# particle), by each available kernel (numpy, and Numba-compiled where Numba is installed;
# gelfem/de/kernels.py). Then the same lattices as trusses (axial springs only) integrated
# by gelfem's truss mode and by LAMMPS (Debian's `lmp`, harmonic bonds, NVE) from the same
# data: steps/s of both and their ratio, and how far apart the two trajectories end.
# Every time is the best of --repeat runs (the machine is shared: the best is the least
# disturbed), as wall time and as the process's CPU time (*_cpu_* columns: on a loaded
# machine the wall time counts the other processes' turns too; LAMMPS's CPU time is its
# loop time times its "% CPU use"). The LAMMPS ratio is of CPU times (ratio_wall: of wall
# times). Writes de_throughput.csv and de_lammps.csv.
#
#     python demos/benchmark_de.py [--quick] [--out out/benchmark] [--repeat 3]
#                                  [--kernels numpy,numba] [--lammps | --no-lammps]
#
# --quick (or CI=true) takes the small sizes, one repeat, and leaves LAMMPS out unless
# --lammps is given. Without LAMMPS installed, the LAMMPS columns stay empty.

# %%
import argparse
import csv
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from gelfem.de import kernels, lammps
from gelfem.de.calibrate import beam_set, calibrate, regular_block
from gelfem.de.dynamics import Integrator, State, critical_step, forces
from gelfem.de.lattice import beam_share
from gelfem.de.truss import TrussSet, truss_of


def lattice(n, dim=2):
    x, cells, beams, diag = regular_block(*([n] * dim))
    x = x * 1e-4
    alpha, gamma = calibrate(2.4e4, 0.3, dim)
    share = beam_share(cells, beams) if dim == 3 else None
    return x, beam_set(x, beams, diag, 2.4e4, alpha, gamma, share=share)


def timed(fn, min_time=0.5, repeat=1):
    """(wall, CPU) seconds per call: each the best over ``repeat`` blocks of calls lasting
    min_time each."""
    fn()
    best, best_cpu = float("inf"), float("inf")
    for _ in range(repeat):
        k, t0, c0 = 0, time.perf_counter(), time.process_time()
        while True:
            fn()
            k += 1
            dt = time.perf_counter() - t0
            if dt > min_time:
                break
        best = min(best, dt / k)
        best_cpu = min(best_cpu, (time.process_time() - c0) / k)
    return best, best_cpu


def throughput(sizes, names, min_time, repeat):
    rows = []
    for dim, n in sizes:
        x, b = lattice(n, dim)
        rot = (len(x),) if dim == 2 else (len(x), 3)
        theta = np.zeros(rot)
        rest = np.linalg.norm(b.d0, axis=1) * 1.01
        mass = np.full(len(x), 1e-5)
        inertia = mass * 1e-8 / 6
        dtc = critical_step(b, x, mass, inertia) if len(x) < 2e4 else 1e-6
        for name in names:
            t_force, c_force = timed(
                lambda b=b, x=x, theta=theta, rest=rest, name=name: forces(b, x, theta, rest, name),
                min_time,
                repeat,
            )
            integ = Integrator(b, mass, inertia, 0.5 * dtc, dtc, 100.0, kernel=name)
            st = integ.start(State(x.copy(), theta.copy(), np.zeros_like(x), np.zeros(rot)), rest)
            t_step, c_step = timed(
                lambda integ=integ, st=st, rest=rest: integ.step(st, rest), min_time, repeat
            )
            nb = len(b.i)
            rows.append(
                {
                    "dim": dim,
                    "beams": nb,
                    "particles": len(x),
                    "kernel": name,
                    "force_eval_s": t_force,
                    "beam_evals_per_s": nb / t_force,
                    "steps_per_s": 1.0 / t_step,
                    "force_eval_cpu_s": c_force,
                    "beam_evals_per_cpu_s": nb / c_force,
                    "steps_per_cpu_s": 1.0 / c_step,
                }
            )
            print(
                f"{dim}D {nb:8d} beams  {len(x):7d} particles  {name:5s}  force "
                f"{t_force * 1e3:8.3f} ms  {nb / t_force:10.3e} beam evaluations/s  "
                f"{1 / t_step:9.1f} steps/s  (CPU time: {nb / c_force:10.3e} beam evaluations/s  "
                f"{1 / c_step:9.1f} steps/s)",
                flush=True,
            )
    return rows


def truss_case(n, dim):
    """The lattice's springs, with k_a and rest lengths one value per LAMMPS bond type."""
    x, b = lattice(n, dim)
    t = truss_of(b)
    kind, ka, rest = lammps.bond_types(t.ka, np.linalg.norm(b.d0, axis=1) * 1.01)
    return x, TrussSet(t.i, t.j, ka[kind], t.n_particles, dim), rest[kind]


def gelfem_truss(t, x, rest, mass, dt, steps, name):
    """(wall and CPU seconds for ``steps`` steps from rest, final positions), gelfem's truss
    mode."""
    m = np.full(len(x), mass)
    integ = Integrator(t, m, m, dt, dt, 0.0, kernel=name)
    st = integ.start(State(x.copy(), np.zeros(0), np.zeros_like(x), np.zeros(0)), rest)
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        integ.step(st, rest)
    return time.perf_counter() - t0, time.process_time() - c0, st.x


def side_by_side(sizes, names, steps, repeat, work):
    """gelfem's truss mode against LAMMPS on the same lattices, runs interleaved."""
    rows, exe = [], lammps.binary()
    if exe is None:
        print("LAMMPS is not installed (Debian: apt-get install lammps): no LAMMPS column")
    mass = 1e-5
    for dim, n in sizes:
        x, t, rest = truss_case(n, dim)
        dt = 0.9 * _gershgorin_step(t, np.full(len(x), mass))
        best = {name: [float("inf")] * 2 for name in names}  # wall, CPU
        best_l, final, ref = [float("inf")] * 2, {}, None
        for name in names:  # compile, warm the caches
            gelfem_truss(t, x, rest, mass, dt, 2, name)
        for _ in range(repeat):
            if exe:
                ref = lammps.run(t, x, mass, rest, dt, steps, work / f"truss{dim}d_{n}")
                best_l = [min(best_l[0], ref["loop_time"]), min(best_l[1], ref["cpu_time"])]
            for name in names:
                sec, cpu, final[name] = gelfem_truss(t, x, rest, mass, dt, steps, name)
                best[name] = [min(best[name][0], sec), min(best[name][1], cpu)]
        for name in names:
            g, gc = steps / best[name][0], steps / best[name][1]
            row = {
                "dim": dim,
                "bonds": len(t.i),
                "particles": len(x),
                "steps": steps,
                "kernel": name,
                "gelfem_steps_per_s": g,
                "gelfem_steps_per_cpu_s": gc,
                "lammps_steps_per_s": "",
                "lammps_steps_per_cpu_s": "",
                "ratio_gelfem_over_lammps": "",
                "ratio_wall": "",
                "trajectory_difference": "",
            }
            line = f"{dim}D truss {len(t.i):8d} bonds  {name:5s}  gelfem {gc:8.1f} steps/CPU s"
            if exe:
                u = float(np.abs(ref["x"] - x).max())
                diff = float(np.abs(final[name] - ref["x"]).max()) / u
                lw, lc = steps / best_l[0], steps / best_l[1]
                row.update(
                    lammps_steps_per_s=lw,
                    lammps_steps_per_cpu_s=lc,
                    ratio_gelfem_over_lammps=gc / lc,
                    ratio_wall=g / lw,
                    trajectory_difference=diff,
                )
                line += (
                    f"  LAMMPS {lc:8.1f} steps/CPU s  ratio {gc / lc:5.2f} (wall: {g:7.1f} / "
                    f"{lw:7.1f} = {g / lw:5.2f})  positions apart {diff:.1e} of the displacement"
                )
            rows.append(row)
            print(line, flush=True)
    return rows


def _gershgorin_step(t, m):
    """2 / sqrt(lambda_max) with lambda_max bounded by 2 max_p sum k_a / m_p: below the
    critical step, and free (the Lanczos estimate costs seconds on these lattices)."""
    k = np.bincount(t.i, t.ka, t.n_particles) + np.bincount(t.j, t.ka, t.n_particles)
    return 2.0 / np.sqrt(float((2.0 * k / m).max()))


def write(rows, path):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {path.resolve()}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="out/benchmark")
    ap.add_argument("--repeat", type=int, default=None, help="best of this many runs (3; quick 1)")
    ap.add_argument(
        "--kernels",
        default=None,
        help="comma-separated: numpy, numba (default: both where Numba is installed)",
    )
    ap.add_argument("--lammps", action="store_true", help="the LAMMPS comparison in --quick too")
    ap.add_argument("--no-lammps", action="store_true")
    args = ap.parse_args()
    quick = args.quick or bool(os.environ.get("CI"))
    repeat = args.repeat or (1 if quick else 3)
    names = (
        args.kernels.split(",")
        if args.kernels
        else ["numpy"] + (["numba"] if kernels.numba_available() else [])
    )
    for name in names:
        if kernels.choose(name) != name:
            raise SystemExit(f"--kernels: {name} is not available here")
    sizes = [(2, n) for n in ([8, 25, 80, 250] if quick else [8, 25, 80, 250, 450])]
    sizes += [(3, n) for n in ([4, 10, 20] if quick else [4, 10, 20, 40])]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write(throughput(sizes, names, 0.25 if quick else 0.5, repeat), out / "de_throughput.csv")
    if args.no_lammps or (quick and not args.lammps):
        return
    truss_sizes = [(2, 211), (3, 20)] if quick else [(2, 211), (2, 450), (3, 20), (3, 40)]
    with tempfile.TemporaryDirectory() as tmp:
        rows = side_by_side(truss_sizes, names, 100, repeat, Path(tmp))
    write(rows, out / "de_lammps.csv")


if __name__ == "__main__":
    main()
