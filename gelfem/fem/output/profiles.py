"""Profiles along the x-axis through the gel centre (all other coordinates 0), in the deformed
configuration: c_A, the mobile ions, x = X + u_x. ``profiles.csv`` gets one block of rows per
recorded time (flushed, readable after a stop); ``figure7_png`` draws three of them like the
paper's figure 7, with the fixed-domain (undiluted) Donnan values for comparison."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mpi4py import MPI
from ... import outfile


class AxisProfile:
    def __init__(self, writer, path: Path | None, comm):
        self.writer = writer
        self.comm = comm
        prob = writer.prob
        V = writer.V
        n_own = V.dofmap.index_map.size_local
        x = V.tabulate_dof_coordinates()[:n_own]
        scale = max(float(np.abs(x).max(initial=0.0)), 1e-300)
        dim = prob.scene.geometry.dim
        on_axis = np.all(np.abs(x[:, 1:dim]) < 1e-12 * comm.allreduce(scale, op=MPI.MAX), axis=1)
        self.idx = np.flatnonzero(on_axis)
        self.X = x[self.idx, 0]
        self.names = [sp.name for sp in prob.scene.species]
        self.snapshots = []
        head = ["t [s]", "X [m]", "x [m]", "c_A [mol/m^3]"] + [f"c_{n} [mol/m^3]" for n in self.names]
        self.log = outfile.CsvLog(path, head, comm, fmt=lambda v: f"{v:.10g}")

    def add(self, t: float) -> None:
        """Sample the writer's nodal fields (call after ``writer.update()``)."""
        wr = self.writer
        u, c_fix = wr.function("displacement [m]"), wr.function("c_A [mol/m^3]")
        ux = u.x.array.reshape(-1, wr.prob.nd)[self.idx, 0] if u is not None else 0.0 * self.X
        cols = [self.X, self.X + ux, c_fix.x.array[self.idx] if c_fix is not None else 0.0 * self.X]
        cols += [wr.function(f"c_{n} [mol/m^3]").x.array[self.idx] for n in self.names]
        parts = self.comm.gather(np.column_stack(cols), root=0)
        rows = []
        if self.comm.rank == 0:
            arr = np.concatenate(parts)
            arr = arr[np.argsort(arr[:, 0])]
            self.snapshots.append((t, arr))
            rows = [[t, *row] for row in arr]
        self.log.rows(rows)  # every rank (a failure ends them together)

    def restore(self, snapshots) -> None:
        """Snapshots of an earlier part of the run (rank 0 keeps them, as ``add`` does)."""
        rows = []
        if self.comm.rank == 0:
            for t, arr in snapshots:
                self.snapshots.append((t, arr))
                rows += [[t, *row] for row in arr]
        self.log.rows(rows)

    def close(self) -> None:
        self.log.close()


def pick_times(snapshots, times, mean) -> list[int]:
    """Indices of the first snapshot, the one nearest the time when a gel-mean concentration
    (history column ``mean`` at history ``times``) has made half its total change, and the
    last."""
    snap_times = np.array([t for t, _ in snapshots])
    mean = np.asarray(mean, dtype=float)
    half = 0.5 * (mean[0] + mean[-1])
    k = int(np.argmin(np.abs(mean - half)))
    mid = int(np.argmin(np.abs(snap_times - times[k])))
    return sorted({0, mid, len(snapshots) - 1})


def figure7_png(snapshots, picks, names, gel_half: float, reference: dict, path) -> None:
    """c_A and the mobile ions against the deformed x at the picked times; dashed: the
    steady state of the same bath on a fixed domain (Donnan, undiluted c_A0)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(picks), figsize=(4.6 * len(picks), 3.8), sharey=True)
    axes = np.atleast_1d(axes)
    colours = ["C3", "C0", "C2", "C4", "C5"]
    for ax, k in zip(axes, picks):
        t, arr = snapshots[k]
        x = arr[:, 1] * 1e3
        gel = arr[:, 2] > 0
        ax.plot(x[gel], arr[gel, 2], color="k", lw=2, label="c_A (fixed)")
        for a, n in enumerate(names):
            ax.plot(x, arr[:, 3 + a], color=colours[a % 5], lw=1.5, label=f"c {n}")
        if k == picks[-1]:
            for a, n in enumerate(names):
                ax.axhline(reference[n], color=colours[a % 5], ls="--", lw=0.8)
            ax.axhline(reference["fixed"], color="k", ls="--", lw=0.8)
            ax.set_title(f"t = {t:.4g} s (steady; dashed: fixed domain)", fontsize=9)
        else:
            ax.set_title(f"t = {t:.4g} s", fontsize=9)
        ax.axvline(gel_half * 1e3, color="0.7", lw=0.8)
        ax.set_xlabel("x (deformed) [mm]")
    axes[0].set_ylabel("concentration [mM]")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    outfile.savefig(fig, path)
    plt.close(fig)
