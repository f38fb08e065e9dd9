"""Small matplotlib pictures of the final fields and the time history (rank 0 draws)."""

from __future__ import annotations

import numpy as np

from .. import compat, outfile


def _gather_nodes(prob):
    """Owned node coordinates and [c_1..c_n (mol/m^3), psi (V) if the level has it] gathered
    on rank 0."""
    comm = prob.smesh.mesh.comm
    n_own = prob.W1.dofmap.index_map.size_local
    x = compat.dof_coordinates(prob.W1)[:n_own]
    arr = prob.w1.x.array.reshape(-1, prob.nf)[:n_own].copy()
    sc = prob.scales
    c = arr[:, prob.species_columns]
    c = np.exp(c) if prob.data.variable == "log" else c
    cols = [c * sc.concentration]
    if "phi" in prob.layout:
        cols.append(prob.layout.take(arr, "phi")[:, None] * sc.potential)
    vals = np.column_stack(cols)
    xs, vs = comm.gather(x, root=0), comm.gather(vals, root=0)
    if comm.rank != 0:
        return None, None
    return np.concatenate(xs), np.concatenate(vs)


def final_fields_png(prob, path) -> None:
    x, v = _gather_nodes(prob)
    if x is None:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    potential = "phi" in prob.layout
    names = [f"c {sp.name} [mM]" for sp in prob.scene.species] + (["psi [mV]"] if potential else [])
    v = v.copy()
    if potential:
        v[:, -1] *= 1e3
    dim = prob.scene.geometry.dim
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6), squeeze=False)
    axes = axes[0]
    if dim == 1:
        order = np.argsort(x[:, 0])
        g = prob.scene.geometry.gel[0] / 2
        for ax, k, name in zip(axes, range(len(names)), names):
            ax.plot(x[order, 0] * 1e3, v[order, k], lw=1.5)
            ax.axvline(g * 1e3, color="0.6", ls="--", lw=0.8)
            ax.set_xlabel("x [mm]")
            ax.set_title(name)
        if potential:  # inset of the Debye layer for the potential
            ins = axes[-1].inset_axes([0.5, 0.12, 0.45, 0.45])
            s = (x[order, 0] - g) / prob.smesh.debye
            keep = np.abs(s) < 12
            ins.plot(s[keep], v[order, -1][keep], lw=1.2)
            ins.set_xlabel("(x - x_i)/Debye", fontsize=7)
            ins.tick_params(labelsize=6)
    else:
        import matplotlib.tri as mtri

        if dim == 3:  # the plane z = 0 (or the lowest node plane)
            zmin = x[:, 2].min()
            keep = np.isclose(x[:, 2], zmin)
            x, v = x[keep], v[keep]
        tri = mtri.Triangulation(x[:, 0] * 1e3, x[:, 1] * 1e3)
        for ax, k, name in zip(axes, range(len(names)), names):
            # tripcolor fills every triangle (contour levels leave the extreme values blank)
            m = ax.tripcolor(tri, v[:, k], shading="gouraud", cmap="viridis")
            fig.colorbar(m, ax=ax, shrink=0.8)
            ax.set_aspect("equal")
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
            ax.set_title(name)
    fig.suptitle(
        f"{prob.scene.model}: final state ({prob.scene.time.scheme}, {compat.cell_name(prob.smesh.mesh)})"
    )
    fig.tight_layout()
    outfile.savefig(fig, path)
    plt.close(fig)


def history_png(run, path) -> None:
    """Gel-centre and gel-mean concentrations against time (history columns by name)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = run.column("t [s]")
    fig, ax = plt.subplots(figsize=(6, 4))
    for name in (sp.name for sp in run.scene.species):
        ax.plot(
            np.maximum(t, 1e-4),
            run.column(f"gel_centre_{name} [mol/m^3]"),
            "o-",
            ms=3,
            label=f"{name} gel centre",
        )
        ax.plot(np.maximum(t, 1e-4), run.column(f"gel_mean_{name} [mol/m^3]"), "--", label=f"{name} gel mean")
    ax.set_xscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("concentration [mM]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    outfile.savefig(fig, path)
    plt.close(fig)
