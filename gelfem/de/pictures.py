"""PNG pictures of the DE run: particle fields at three times (paper figure 5), the outline
before and after (figure 6), and the swelling ratio over time."""

from __future__ import annotations

import numpy as np

from .. import outfile
from ..plotting import log_times, uniform, zero_tick, zero_time


def _outline(lat):
    """Boundary edges of the gel cells (edges of exactly one cell); in 3D the boundary edges
    of the face z = 0 (the cut the pictures show)."""
    cells = lat.cells
    if lat.dim == 3:
        from .lattice import HEX_FACES

        on = np.abs(lat.x0[:, 2]) < 1e-12 * np.abs(lat.x0).max()
        faces = np.concatenate([cells[:, list(f)] for f in HEX_FACES])
        cells = faces[np.all(on[faces], axis=1)]
    k = cells.shape[1]
    e = np.sort(np.concatenate([cells[:, [a, (a + 1) % k]] for a in range(k)]), axis=1)
    u, cnt = np.unique(e, axis=0, return_counts=True)
    return u[cnt == 1]


def _particles_panel(fig, a, x, values, title: str) -> None:
    """Particles at their positions coloured by ``values`` (one colour, the value in the
    title, when uniform)."""
    uniform_ = uniform(values)
    colour = np.zeros(len(values)) if uniform_ else values
    sc = a.scatter(
        x[:, 0] * 1e3,
        x[:, 1] * 1e3,
        c=colour,
        s=6,
        cmap="viridis",
        vmin=-1 if uniform_ else None,
        vmax=1 if uniform_ else None,
    )
    if uniform_:
        title += f": {float(np.mean(values)):.6g} everywhere"
    else:
        cb = fig.colorbar(sc, ax=a, shrink=0.85)
        cb.formatter.set_useOffset(False)
        cb.update_ticks()
    a.set_aspect("equal")
    a.set_title(title, fontsize=9)
    a.set_xlabel("x [mm]")


def de_pictures(out, scene, lat, snaps, rows, co_name: str, co: int) -> None:
    """``co``: index of the species shown beside the fixed charge (the co-ion ``co_name``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    keys = sorted(snaps)
    cut = (
        np.ones(lat.n, bool) if lat.dim == 2 else np.abs(lat.x0[:, 2]) < 1e-12 * np.abs(lat.x0).max()
    )  # 3D: the particles at z = 0
    fig, ax = plt.subplots(2, len(keys), figsize=(4.3 * len(keys), 8.2), layout="constrained", squeeze=False)
    rows_of = ("fixed charge c_A [mM]", f"mobile co-ions c_{co_name} [mM]")
    for col, k in enumerate(keys):
        t, x, c, cA = snaps[k]
        for row, values in enumerate((cA[cut], c[co][cut])):
            _particles_panel(fig, ax[row, col], x[cut], values, f"t = {t:.3g} s")
    for row, name in enumerate(rows_of):
        ax[row, 0].set_ylabel(f"{name}\ny [mm]")
    fig.suptitle(f"particles (deformed positions){'; the plane z = 0' if lat.dim == 3 else ''}")
    outfile.savefig(fig, out / "particles.png", dpi=100)
    plt.close(fig)

    edges = _outline(lat)
    x0 = snaps[keys[0]][1]
    t1, x1 = snaps[keys[-1]][0], snaps[keys[-1]][1]
    fig, a = plt.subplots(figsize=(5.5, 5.5))
    for x, color, label in ((x0, "black", "t <= 0"), (x1, "0.55", f"steady state (t = {t1:.3g} s)")):
        segs = x[edges][:, :, :2] * 1e3
        a.add_collection(LineCollection(segs, colors=color, linewidths=2, label=label))
    a.autoscale()
    a.set_aspect("equal")
    a.legend(loc="lower left")
    a.set_xlabel("x [mm]")
    a.set_ylabel("y [mm]")
    a.set_title(f"gel outline, V/V0 = {rows[-1][1]:.4f}")
    fig.tight_layout()
    outfile.savefig(fig, out / "outline.png")
    plt.close(fig)

    r = np.array(rows)
    fig, a = plt.subplots(figsize=(6, 4))
    zero = zero_time(r[:, 0])
    a.semilogx(log_times(r[:, 0], zero), r[:, 1], "o-", ms=3)
    zero_tick(a, zero)
    a.set_xlabel("t [s]")
    a.set_ylabel("swelling ratio V/V0")
    a.grid(alpha=0.3)
    fig.tight_layout()
    outfile.savefig(fig, out / "swelling.png")
    plt.close(fig)
    if lat.dim == 3:  # the whole lattice, warped, particles coloured (pyvista)
        from ..view import picture_3d

        picture_3d(out, "particles3d.png")
