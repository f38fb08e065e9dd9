# %% [markdown]
# # Discrete element throughput
# Beam-force evaluations per second and velocity-Verlet steps per second for regular
# Hrennikoff lattices of 1e3 to 1e6 beams, one core, numpy only, in 2D (square cells with
# diagonals, 2D corotational beams) and 3D (cubes with face diagonals, 3D beams with three
# rotations per particle). Writes CSV.
#
#     python demos/benchmark_de.py [--quick] [--out out/benchmark]

# %%
import argparse
import csv
import os
import time
from pathlib import Path

import numpy as np

from gelfem.de.calibrate import beam_set, calibrate, regular_block
from gelfem.de.dynamics import Integrator, State, critical_step, forces
from gelfem.de.lattice import beam_share


def lattice(n, dim=2):
    x, cells, beams, diag = regular_block(*([n] * dim))
    x = x * 1e-4
    alpha, gamma = calibrate(2.4e4, 0.3, dim)
    share = beam_share(cells, beams) if dim == 3 else None
    return x, beam_set(x, beams, diag, 2.4e4, alpha, gamma, share=share)


def timed(fn, min_time=0.5):
    fn()
    k, t0 = 0, time.perf_counter()
    while True:
        fn()
        k += 1
        dt = time.perf_counter() - t0
        if dt > min_time:
            return dt / k


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="out/benchmark")
    args = ap.parse_args()
    quick = args.quick or bool(os.environ.get("CI"))
    sizes = [(2, n) for n in ([8, 25, 80, 250] if quick else [8, 25, 80, 250, 450])]
    sizes += [(3, n) for n in ([4, 10, 20] if quick else [4, 10, 20, 40])]
    rows = []
    for dim, n in sizes:
        x, b = lattice(n, dim)
        rot = (len(x),) if dim == 2 else (len(x), 3)
        theta = np.zeros(rot)
        rest = np.linalg.norm(b.d0, axis=1) * 1.01
        t_force = timed(lambda: forces(b, x, theta, rest))
        mass = np.full(len(x), 1e-5)
        inertia = mass * 1e-8 / 6
        dtc = critical_step(b, x, mass, inertia) if len(x) < 2e4 else 1e-6
        integ = Integrator(b, mass, inertia, 0.5 * dtc, dtc, 100.0)
        st = integ.start(State(x.copy(), theta.copy(), np.zeros_like(x), np.zeros(rot)), rest)
        t_step = timed(lambda: integ.step(st, rest))
        nb = len(b.i)
        row = {"dim": dim, "beams": nb, "particles": len(x), "force_eval_s": t_force,
               "beam_evals_per_s": nb / t_force, "steps_per_s": 1.0 / t_step}
        rows.append(row)
        print(f"{dim}D {nb:8d} beams  {len(x):7d} particles  force {t_force * 1e3:8.3f} ms  "
              f"{nb / t_force:10.3e} beam evaluations/s  {1 / t_step:9.1f} steps/s", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "de_throughput.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {(out / 'de_throughput.csv').resolve()}")


if __name__ == "__main__":
    main()
