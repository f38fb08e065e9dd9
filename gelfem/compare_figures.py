"""What ``gelfem compare`` draws from the levels' own files (rank 0, no dolfinx):

* profiles along the gel's x-axis (all other coordinates 0) at the first and the last saved
  time: FE levels from ``fields.h5`` (P1 values at the mesh nodes), the discrete elements
  from ``particles.xdmf`` (meshio); x is the deformed position X + u_x;
* ``figure7.png`` (the paper's figure 7: initial / steady without deformation / steady with
  deformation, FE lines and DE markers on the same axes) and ``figure7.csv`` (its numbers);
* ``swelling.png``: V/V0 of every deforming level against time, the statistical Q dashed;
* ``compare.pvd``: the final state of every level side by side (one block per level, each
  shifted along x by 1.25 x the largest extent), fields in SI units as the runs write them.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from . import levels

STATES = ("initial", "steady")
CELL_TYPES = {(1, 2): "line", (2, 3): "triangle", (2, 4): "quad", (3, 4): "tetra", (3, 8): "hexahedron"}
PALETTE = ("C3", "C0", "C2", "C4", "C5", "C6")


def _ls(name: str) -> str:
    """The level's line style (``Level.style``)."""
    return levels.get(name).style.get("ls", ":")


def _markers(name: str) -> bool:
    """A level drawn as markers (particles), not lines."""
    return levels.get(name).style.get("marker") is not None


def _time_of(key: str) -> float:
    return float(key.replace("_", "."))


def _functions(h) -> dict:
    """{function name: [(t, values), ...] sorted by t}; names hold "/" (units), which HDF5
    reads as nested groups: the dataset's path without its last part is the name."""
    import h5py

    found: dict = {}

    def visit(path, obj):
        if isinstance(obj, h5py.Dataset):
            name, key = path.rsplit("/", 1)
            found.setdefault(name, []).append((_time_of(key), obj[:]))

    h["Function"].visititems(visit)
    return {name: sorted(s, key=lambda item: item[0]) for name, s in found.items()}


def fe_states(path: Path) -> dict:
    """{state: (points (N, 3), topology, {field name: values (N, k)}, t)} from a dolfinx
    XDMF/HDF5 pair (first and last time of every function)."""
    import h5py

    with h5py.File(path, "r") as h:
        X = np.asarray(h["Mesh/mesh/geometry"][:], dtype=float)
        topo = np.asarray(h["Mesh/mesh/topology"][:], dtype=np.int64)
        fields = _functions(h)
    X = np.column_stack([X, np.zeros((len(X), 3 - X.shape[1]))])
    out = {}
    for state, k in zip(STATES, (0, -1)):
        vals = {name: np.asarray(s[k][1]).reshape(len(X), -1) for name, s in fields.items()}
        t = next(iter(fields.values()))[k][0]
        out[state] = (X, topo, vals, t)
    return out


def de_states(path: Path) -> dict:
    """The same from the discrete elements' ``particles.xdmf`` (meshio time series)."""
    import meshio

    with meshio.xdmf.TimeSeriesReader(str(path)) as r:
        points, cells = r.read_points_cells()
        steps = [r.read_data(k) for k in range(r.num_steps)]
    topo = cells[0].data
    out = {}
    for state, k in zip(STATES, (0, -1)):
        t, pdata, _ = steps[k]
        vals = {name: np.asarray(v).reshape(len(points), -1) for name, v in pdata.items()}
        out[state] = (np.asarray(points, float), topo, vals, t)
    return out


def level_states(run) -> dict:
    if run.out is None:
        return {}
    if (run.out / "fields.h5").exists():
        return fe_states(run.out / "fields.h5")
    if (run.out / "particles.xdmf").exists():
        return de_states(run.out / "particles.xdmf")
    return {}


def _field(vals: dict, name: str):
    for key, v in vals.items():
        if key.split(" [")[0] == name:
            return v
    return None


def axis_profiles(run) -> dict:
    """{state: {"X", "x", "c_A", <species>...}} along the x-axis, sorted by X."""
    states = level_states(run)
    if not states:
        return {}
    sc = run.scene
    dim = sc.geometry.dim
    half_gel = sc.geometry.gel[0] / 2
    species = [sp.name for sp in sc.species]
    out = {}
    for state, (X, _, vals, t) in states.items():
        scale = np.abs(X).max()
        on = np.all(np.abs(X[:, 1:dim]) <= 1e-9 * scale, axis=1) & (X[:, 0] >= -1e-12 * scale)
        idx = np.flatnonzero(on)
        idx = idx[np.argsort(X[idx, 0])]
        Xa = X[idx, 0]
        u = _field(vals, "displacement")
        cA = _field(vals, "c_A")
        if cA is None:
            cA = _field(vals, "c_fixed")
        if cA is None:  # fixed domain: the bound charge of the initial state, in the gel only
            fixed = np.where(Xa <= half_gel * (1 + 1e-9), sc.gel.fixed_charge, 0.0)
        else:
            fixed = cA[idx, 0]
        prof = {"t": t, "X": Xa, "x": Xa + (u[idx, 0] if u is not None else 0.0), "c_A": fixed}
        for n in species:
            prof[n] = _field(vals, f"c_{n}")[idx, 0]
        out[state] = prof
    return out


def write_all(runs, scene, out: Path) -> list[Path]:
    """The figures, figure7.csv and compare.pvd; returns the files written (a picture with
    nothing to show is left out)."""
    species = [sp.name for sp in scene.species]
    ran = [r for r in runs if r.summary is not None]
    write_profiles_csv(ran, species, out / "figure7.csv")
    stat = next((r.summary for r in ran if levels.get(r.level).homogeneous), None)
    salts = (scene.bath.salt_initial, scene.bath.salt)
    written = [figure7_png(ran, species, stat, out / "figure7.png", salts)]
    written.append(swelling_png(ran, stat, out / "swelling.png"))
    written.append(write_pvd(ran, out))
    return [p for p in written if p is not None]


def write_profiles_csv(runs, species, path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["level", "state", "t [s]", "X [m]", "x [m]", "c_A [mol/m^3]"]
            + [f"c_{n} [mol/m^3]" for n in species]
        )
        for r in runs:
            for state, p in r.profiles.items():
                for k in range(len(p["X"])):
                    vals = [p["X"][k], p["x"][k], p["c_A"][k]] + [p[n][k] for n in species]
                    w.writerow([r.level, state, f"{p['t']:.10g}"] + [f"{v:.10g}" for v in vals])


def _panels(run) -> list:
    """(panel index, state) pairs where a level's profiles go: 0 initial, 1 steady on a fixed
    domain, 2 steady with deformation."""
    steady = 1 if levels.get(run.level).fixed_domain else 2
    return [(0, "initial"), (steady, "steady")]


PANELS = (
    ("initial (t = 0)", "x along the gel's axis [mm]"),
    ("steady, fixed domain", "x along the gel's axis [mm]"),
    ("steady, with deformation", "x along the gel's axis (deformed) [mm]"),
)


def figure7_png(runs, species, stat: dict | None, path: Path, salts=None) -> Path:
    """The paper's figure 7: one panel per state, every level's profiles, the statistical
    values over the (swollen) gel; ``salts``: the bath before and after t = 0 (mM)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        1,
        4,
        figsize=(15, 4.8),
        sharey=True,
        layout="constrained",
        gridspec_kw={"width_ratios": (1, 1, 1, 0.42)},
    )
    key, axes = axes[3], axes[:3]
    quantities = ["c_A"] + list(species)
    colour = {q: ("k" if q == "c_A" else PALETTE[i % len(PALETTE)]) for i, q in enumerate(quantities)}
    used = [r.level for r in runs if r.profiles]
    for r in runs:
        for panel, state in _panels(r) if r.profiles else ():
            _draw_profiles(axes[panel], r, r.profiles[state], quantities, colour)
    if stat is not None:
        _statistical_lines(axes[2], runs, stat, quantities, colour)
    for ax, (title, xlabel) in zip(axes, PANELS):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(xlabel)
    axes[0].set_ylabel("concentration [mM]")
    key.axis("off")  # the legend beside the panels, clear of the data
    key.legend(handles=_legend_handles(quantities, colour, used, stat), fontsize=8, loc="upper left")
    if salts is not None:
        fig.suptitle(f"bath salt {salts[0]:g} mM until t = 0, then {salts[1]:g} mM", fontsize=10)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _draw_profiles(ax, r, p, quantities, colour) -> None:
    x = p["x"] * 1e3
    de = _markers(r.level)
    for q in quantities:
        y = p[q]
        keep = y > 0 if q == "c_A" else np.ones(len(y), bool)
        if de:
            ax.plot(x[keep], y[keep], "o", ms=3.5, mfc="none", color=colour[q])
        else:
            ax.plot(x[keep], y[keep], _ls(r.level), lw=1.3, color=colour[q])


def _statistical_lines(ax, runs, stat: dict, quantities, colour) -> None:
    """The statistical values from the centre to the swollen gel's surface (that of a
    deforming level's steady profile, else the largest x of a c_A > 0)."""
    ref = dict(stat["gel_center"], c_A=stat.get("fixed_charge"))
    ends = [
        float(np.max(r.profiles["steady"]["x"][r.profiles["steady"]["c_A"] > 0]))
        for r in runs
        if r.profiles and not levels.get(r.level).fixed_domain and (r.profiles["steady"]["c_A"] > 0).any()
    ]
    if not ends:
        return
    end = max(ends) * 1e3
    for q in quantities:
        if ref.get(q) is not None:
            ax.plot(
                [0.0, end], [ref[q], ref[q]], color=colour[q], ls=(0, (1, 3)), lw=1.2, label="statistical"
            )


def _legend_handles(quantities, colour, used, stat) -> list:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=colour[q], lw=2, label=q if q == "c_A" else f"c {q}") for q in quantities]
    for lv in used:
        de = _markers(lv)
        style = {"ls": "none", "marker": "o"} if de else {"ls": _ls(lv)}
        handles.append(Line2D([], [], color="0.3", mfc="none", label=lv, **style))
    if stat is not None:
        handles.append(Line2D([], [], color="0.3", ls=(0, (1, 3)), lw=1.2, label="statistical (gel)"))
    return handles


def _history(path: Path):
    with open(path, newline="") as fh:
        rd = csv.DictReader(fh)
        rows = [
            (float(row["t [s]"]), float(row["swelling_ratio"])) for row in rd if row.get("swelling_ratio")
        ]
    return np.array(rows).reshape(-1, 2)


def swelling_png(runs, stat: dict | None, path: Path) -> Path | None:
    """V/V0 of every deforming level against time (t = 0 at the left edge, marked); None and
    no file when no level has a swelling history."""
    histories = []
    for r in runs:
        hist = r.out / "history.csv" if r.out is not None else None
        if r.summary.get("swelling_ratio") is None or hist is None or not hist.exists():
            continue
        h = _history(hist)
        if len(h):
            histories.append((r.level, h))
    if not histories:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plotting import log_times, zero_tick, zero_time

    fig, ax = plt.subplots(figsize=(6.4, 4.0), layout="constrained")
    zero = zero_time(*(h[:, 0] for _, h in histories))
    for level, h in histories:
        de = _markers(level)
        ax.semilogx(log_times(h[:, 0], zero), h[:, 1], "o-" if de else "-", ms=3, mfc="none", label=level)
    if stat is not None:
        q = stat["swelling_ratio"]
        ax.axhline(q, color="k", ls="--", lw=0.8, label=f"statistical Q = {q:.4f}")
    zero_tick(ax, zero)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("V/V0")
    ax.legend(fontsize=8, loc="best")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def write_pvd(runs, out: Path) -> Path:
    """``compare.pvd``: one block per level (``compare_pvd/<level>.vtu``, the final state,
    deformed, shifted along x). Every block has timestep 0: ParaView shows only the blocks of
    the current time, and the levels end at different times."""
    import meshio

    blocks = []
    for r in runs:
        states = level_states(r)
        if states:
            blocks.append((r.level, r.scene.geometry.dim, states["steady"]))
    if not blocks:
        return out / "compare.pvd"
    extent = max(float(np.ptp(X[:, 0])) for _, _, (X, *_rest) in blocks)
    folder = out / "compare_pvd"
    folder.mkdir(exist_ok=True)
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">', "  <Collection>"]
    for part, (level, dim, (X, topo, vals, _t)) in enumerate(blocks):
        pts = X.copy()
        u = _field(vals, "displacement")
        if u is not None:
            pts[:, : u.shape[1]] += u
        pts[:, 0] += 1.25 * extent * part
        kind = CELL_TYPES[(dim, topo.shape[1])]
        data = {name: (v[:, 0] if v.shape[1] == 1 else v) for name, v in vals.items()}
        meshio.write(str(folder / f"{level}.vtu"), meshio.Mesh(pts, [(kind, topo)], point_data=data))
        lines.append(
            f'    <DataSet timestep="0" part="{part}" name="{level}" file="compare_pvd/{level}.vtu"/>'
        )
    lines += ["  </Collection>", "</VTKFile>"]
    path = out / "compare.pvd"
    path.write_text("\n".join(lines) + "\n")
    return path
