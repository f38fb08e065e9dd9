"""Small matplotlib pictures of the final fields and the time history (rank 0 draws)."""

from __future__ import annotations

import numpy as np

from ... import compat, outfile
from ...plotting import log_times, panel_title, uniform, zero_tick, zero_time


def _gather_nodes(prob):
    """Owned node coordinates and [c_1..c_n (mol/m^3), psi (V) if the level has it] gathered
    on rank 0."""
    comm = prob.comm
    first = prob.transport_fields[0]
    x = prob.one.coordinates(first)[: prob.one.owned_nodes(first)]
    values = prob.values(owned=True)
    sc = prob.scales
    cols = [np.exp(prob.log_concentrations(values)) * sc.concentration]
    if "phi" in prob.layout:
        cols.append(values["phi"][:, None] * sc.potential)
    vals = np.column_stack(cols)
    xs, vs = comm.gather(x, root=0), comm.gather(vals, root=0)
    if comm.rank != 0:
        return None, None
    return np.concatenate(xs), np.concatenate(vs)


def final_fields_png(prob, path) -> None:
    x, v = _gather_nodes(prob)
    if x is None:
        return
    potential = "phi" in prob.layout
    names = [f"c {sp.name} [mM]" for sp in prob.scene.species] + (["psi [mV]"] if potential else [])
    v = v.copy()
    if potential:
        v[:, -1] *= 1e3
    where = "reference configuration, " if "mechanics" in prob.parts else ""
    title = (
        f"{prob.scene.model}: final state ({where}{prob.scene.time.scheme}, "
        f"{compat.cell_name(prob.smesh.mesh)})"
    )
    debye = prob.smesh.debye if potential and prob.level.resolves_debye else None
    fields_png(x, v, names, prob.scene.geometry.dim, title, path, prob.scene.geometry.gel[0] / 2, debye)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plain_numbers(ax) -> None:
    """Tick labels as the values themselves (no "1e-12+2.414" offset above the axes)."""
    ax.ticklabel_format(useOffset=False, style="plain", axis="both")


def fields_png(x, v, names, dim: int, title: str, path, gel_half=None, debye=None) -> None:
    """One panel per field (columns of ``v``) on the nodes ``x`` (m): lines in 1D (with the
    gel's surface at ``gel_half`` and, given ``debye``, an inset of the last field across
    the Debye layer), the plane z = 0 in 2D/3D. A uniform field is drawn flat with its value
    in the panel title."""
    plt = _pyplot()
    fig, axes = plt.subplots(
        1,
        len(names),
        figsize=(4.4 * len(names), 3.9 if dim == 1 else 4.3),
        squeeze=False,
        layout="constrained",
    )
    axes = axes[0]
    if dim == 1:
        _lines(axes, x, v, names, gel_half, debye)
    else:
        _maps(fig, axes, x, v, names)
    fig.suptitle(title)
    outfile.savefig(fig, path)
    plt.close(fig)


def _lines(axes, x, v, names, gel_half, debye) -> None:
    order = np.argsort(x[:, 0])
    xs = x[order, 0]
    for ax, k, name in zip(axes, range(len(names)), names):
        y = v[order, k]
        ax.plot(xs * 1e3, y, lw=1.5)
        if gel_half is not None:
            ax.axvline(gel_half * 1e3, color="0.6", ls="--", lw=0.8)
        if uniform(y):
            m = float(np.mean(y))
            ax.set_ylim(m - (abs(m) * 0.05 or 1.0), m + (abs(m) * 0.05 or 1.0))
        _plain_numbers(ax)
        ax.set_xlabel("x [mm]")
        ax.set_title(panel_title(name, y), fontsize=10)
    y = v[order, -1]
    if debye is not None and gel_half is not None and not uniform(y):  # the potential's Debye layer
        ins = axes[-1].inset_axes([0.52, 0.5, 0.44, 0.4])
        s = (xs - gel_half) / debye
        keep = np.abs(s) < 12
        ins.plot(s[keep], y[keep], lw=1.2)
        ins.set_xlabel("(x - x_i)/Debye", fontsize=7, labelpad=1)
        ins.tick_params(labelsize=6, pad=1)
        ins.set_yticks([])


def _maps(fig, axes, x, v, names) -> None:
    import matplotlib.tri as mtri

    if x.shape[1] > 2 and np.ptp(x[:, 2]) > 0:  # 3D: the plane z = 0 (or the lowest node plane)
        keep = np.isclose(x[:, 2], x[:, 2].min())
        x, v = x[keep], v[keep]
    tri = mtri.Triangulation(x[:, 0] * 1e3, x[:, 1] * 1e3)
    for ax, k, name in zip(axes, range(len(names)), names):
        if uniform(v[:, k]):  # one colour, no colourbar of equal ticks
            ax.tripcolor(tri, np.zeros(len(x)), shading="gouraud", cmap="viridis", vmin=-1, vmax=1)
        else:
            # tripcolor fills every triangle (contour levels leave the extreme values blank)
            m = ax.tripcolor(tri, v[:, k], shading="gouraud", cmap="viridis")
            cb = fig.colorbar(m, ax=ax, shrink=0.85)
            cb.formatter.set_useOffset(False)
            cb.update_ticks()
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_title(panel_title(name, v[:, k]), fontsize=10)


def history_png(run, path) -> None:
    """Gel-centre and gel-mean concentrations against time (history columns by name)."""
    t = run.column("t [s]")
    series = {}
    for name in (sp.name for sp in run.scene.species):
        series[f"{name} gel centre"] = (run.column(f"gel_centre_{name} [mol/m^3]"), "o-")
        series[f"{name} gel mean"] = (run.column(f"gel_mean_{name} [mol/m^3]"), "--")
    swelling = run.column("swelling_ratio") if "swelling_ratio" in run.header else None
    history_figure(t, series, path, swelling)


def history_figure(t, series: dict, path, swelling=None) -> None:
    """Concentrations (``series``: label -> (values, style)) against time, t = 0 drawn at
    the left edge of the log axis (marked "0"); with ``swelling`` (V/V0 values) a second
    panel."""
    plt = _pyplot()
    fig, axes = plt.subplots(
        1, 2 if swelling is not None else 1, figsize=(11 if swelling is not None else 6.4, 4)
    )
    axes = np.atleast_1d(axes)
    tt = log_times(t)
    has_zero = bool((np.asarray(t) <= 0).any())
    for label, (values, style) in series.items():
        axes[0].plot(tt, values, style, ms=3, label=label)
    axes[0].set_ylabel("concentration [mM]")
    axes[0].legend(fontsize=8, loc="best")
    if swelling is not None:
        axes[1].plot(tt, swelling, "o-", ms=3)
        axes[1].set_ylabel("V/V0 of the gel")
    for ax in axes:
        ax.set_xscale("log")
        if has_zero:
            zero_tick(ax, zero_time(t))
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
        ax.yaxis.get_major_formatter().set_useOffset(False)
    fig.tight_layout()
    outfile.savefig(fig, path)
    plt.close(fig)
