"""`gelfem view RUN_DIR --out PNG [--field NAME] [--time T]`: an off-screen pyvista picture of
a run's fields: ``fields.pvd`` (deforming field models: every field on one grid, warped by
the displacement), else ``fields.xdmf`` (dolfinx: one grid per field), else ``particles.xdmf``
(discrete elements, meshio: particles coloured by a species, lattice warped).

VTK and dolfinx: with dolfinx imported first, VTK's rendering aborts (std::bad_alloc,
PLATFORM.md). ``pyvista_module`` is the one place that imports pyvista; when dolfinx is
already in the process, ``render`` draws in a fresh interpreter instead. No X display is
needed: the pip vtk wheel falls back to EGL or OSMesa (Debian libegl1 libegl-mesa0
libosmesa6)."""

from __future__ import annotations

import difflib
import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .plotting import uniform
from .scene import SceneError

XI = "{http://www.w3.org/2001/XInclude}"
VTK_CELLS = {"polyline": 3, "triangle": 5, "quadrilateral": 9, "tetrahedron": 10, "hexahedron": 12}
DISPLACEMENT = "displacement [m]"


@dataclass
class Snapshot:
    points: np.ndarray  # (n, 3) reference positions, m
    cells: np.ndarray  # (nc, k) point indices
    cell_type: str  # a key of VTK_CELLS
    fields: dict  # name -> (n,) or (n, 3)
    time: float
    times: tuple  # every time in the file
    source: str
    particles: bool = False


def pyvista_module():
    """pyvista, imported here only (before dolfinx; see the module docstring)."""
    _no_x_display()
    try:
        import pyvista
    except ImportError:  # pragma: no cover - install.sh installs it
        raise SceneError(
            "gelfem view: needs pyvista (pip install pyvista, or pip install -e .[view])"
        ) from None
    pyvista.OFF_SCREEN = True
    return pyvista


def _no_x_display() -> None:
    """Without X, ask VTK for EGL first (it would try X, warn, then fall back)."""
    import os

    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


# ------------------------------------------------------------------ reading
def _h5(run: Path, item, cache) -> np.ndarray:
    import h5py

    fname, path = item.text.strip().split(":", 1)
    if fname not in cache:
        cache[fname] = h5py.File(run / fname, "r")
    return np.asarray(cache[fname][path])


def _pad3(x: np.ndarray) -> np.ndarray:
    x = x.reshape(len(x), -1)
    return np.column_stack([x, np.zeros((len(x), 3 - x.shape[1]))]) if x.shape[1] < 3 else x


def check_time(time: float | None) -> None:
    if time is not None and not math.isfinite(time):
        raise SceneError(f"--time: must be a finite time in seconds, got {time}")


def nearest(times, time: float | None) -> float:
    """The saved time nearest ``time`` (the last for None); ``time`` is clamped to the saved
    range first, so that a huge value means the last time and not a tie of rounded distances."""
    if not times:
        raise SceneError("no saved times to draw")
    if time is None:
        return max(times)
    check_time(time)
    time = min(max(time, min(times)), max(times))
    return min(times, key=lambda v: abs(v - time))


def read_xdmf(path: Path, time: float | None) -> Snapshot:
    """A dolfinx or meshio XDMF time series: the mesh and every point field at the saved time
    nearest ``time`` (default: the last)."""
    run = path.parent
    root = ET.parse(path).getroot()
    grids = list(root.iter("Grid"))
    mesh = next((g for g in grids if g.find("Topology") is not None), None)
    if mesh is None:
        raise SceneError(f"{path}: no mesh (Topology) in the file")
    cache = {}
    try:
        topo = mesh.find("Topology")
        kind = topo.get("TopologyType").lower()
        if kind not in VTK_CELLS:
            raise SceneError(f"{path}: cell type {kind!r} not supported; allowed: {', '.join(VTK_CELLS)}")
        cells = _h5(run, topo.find("DataItem"), cache).astype(np.int64)
        points = _pad3(_h5(run, mesh.find("Geometry").find("DataItem"), cache))
        stamped = [(float(g.find("Time").get("Value")), g) for g in grids if g.find("Time") is not None]
        times = sorted({t for t, _ in stamped})
        if not times:
            raise SceneError(f"{path}: no time steps in the file")
        t = nearest(times, time)
        fields = {}
        for tt, g in stamped:
            if tt != t:
                continue
            for att in g.findall("Attribute"):
                v = _h5(run, att.find("DataItem"), cache)
                fields[att.get("Name")] = _pad3(v) if att.get("AttributeType") == "Vector" else v.ravel()
    finally:
        for f in cache.values():
            f.close()
    return Snapshot(
        points,
        cells.reshape(len(cells), -1),
        kind,
        fields,
        t,
        tuple(times),
        str(path),
        particles=path.name.startswith("particles"),
    )


def read_pvd(path: Path, time: float | None, pv) -> tuple[object, float, tuple]:
    reader = pv.get_reader(str(path))
    times = tuple(float(v) for v in reader.time_values)
    t = nearest(times, time)
    reader.set_active_time_value(t)
    data = reader.read()
    grid = data.combine() if hasattr(data, "combine") else data
    return grid, t, times


def find_output(run: Path) -> Path:
    for name in ("fields.pvd", "fields.xdmf", "particles.xdmf"):
        if (run / name).is_file():
            return run / name
    raise SceneError(
        f"RUN_DIR: {run} holds none of fields.pvd, fields.xdmf, particles.xdmf "
        "(a run with output.xdmf = true writes them)"
    )


def _grid(snap: Snapshot, pv):
    cells = np.column_stack([np.full(len(snap.cells), snap.cells.shape[1]), snap.cells]).ravel()
    types = np.full(len(snap.cells), VTK_CELLS[snap.cell_type], np.uint8)
    grid = pv.UnstructuredGrid(cells, types, snap.points)
    for name, v in snap.fields.items():
        grid.point_data[name] = v
    return grid


def gelfem_fields(names) -> list[str]:
    """The point fields gelfem wrote (not VTK's own vtkOriginalPointIds, vtkGhostType)."""
    return [n for n in names if not n.startswith("vtk")]


def short_name(name: str) -> str:
    """``c_Cl [mol/m^3]`` -> ``c_Cl``."""
    return name.split(" [")[0]


def pick_field(field: str, names, source: str) -> str:
    """The field named ``field``: its full name or its short name (``c_Cl``, ``psi``), case
    ignored; SceneError with the nearest name and the allowed short names otherwise."""
    key = field.strip().lower()
    for match in (lambda n: n == field, lambda n: n.lower() == key, lambda n: short_name(n).lower() == key):
        found = [n for n in names if match(n)]
        if len(found) == 1:
            return found[0]
    shorts = [short_name(n) for n in names]
    near = difflib.get_close_matches(key, [n.lower() for n in shorts], n=1, cutoff=0.5)
    hint = f"did you mean {shorts[[n.lower() for n in shorts].index(near[0])]!r}? " if near else ""
    raise SceneError(f"--field: {field!r} is not in {source}; {hint}allowed: {', '.join(shorts)}")


def picked_line(png: Path, asked: float | None) -> str:
    """What ``gelfem view`` drew, from PNG.json: the field and the time it picked."""
    info = json.loads(Path(png).with_suffix(".json").read_text())
    t, times = info["time"], info["times"]
    if asked is None:
        why = f"the last of {len(times)} saved times"
    elif t == asked:
        why = "a saved time"
    else:
        why = f"the saved time nearest --time {asked:g}"
    return f"gelfem: drew {info['field']} at t = {t:.6g} s ({why})"


def default_field(names) -> str:
    """The first cation concentration, else the first concentration, else the first field."""
    conc = [n for n in names if n.startswith("c_") and "fixed" not in n and not n.startswith("c_A ")]
    for n in conc:
        if n.split()[0][2:] in ("Na", "K", "Ca", "Mg", "Li", "H"):
            return n
    return conc[0] if conc else sorted(names)[0]


# ------------------------------------------------------------------ drawing
def _read(src: Path, time: float | None, pv):
    """(grid, picked time, saved times, particles?) of a run's output file."""
    try:
        if src.suffix == ".pvd":
            grid, t, times = read_pvd(src, time, pv)
            return grid, t, times, False
        snap = read_xdmf(src, time)
        return _grid(snap, pv), snap.time, snap.times, snap.particles
    except SceneError:
        raise
    except Exception as err:  # a truncated or garbage file (a run killed while writing it)
        first = (str(err).splitlines() or [type(err).__name__])[0][:120]
        raise SceneError(
            f"RUN_DIR: {src} (or the data it points to) cannot be read ({type(err).__name__}: {first}); "
            "was its run killed while writing it?"
        ) from None


def _title(run: Path, field: str, values, t: float, asked: float | None, warped: bool) -> str:
    value = f" = {float(np.nanmean(values)):.6g} everywhere" if uniform(values) else ""
    when = f"t = {t:.4g} s"
    if asked is not None and t != asked:
        when += f" (the saved time nearest {asked:g} s)"
    return f"{run.name}: {field}{value}, {when}" + (", warped by the displacement" if warped else "")


def _line_plot(shown, field: str, title: str, png: Path) -> None:
    """A 1D run: the field against x (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.asarray(shown.points[:, 0]) * 1e3
    v = np.asarray(shown.point_data[field], float)
    order = np.argsort(x)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    ax.plot(x[order], v[order], lw=1.8, color="C0")
    if uniform(v):
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.set_ylim(*_padded(float(np.nanmean(v))))
    ax.set_xlabel("x [mm]")
    ax.set_ylabel(field)
    ax.set_title(title, fontsize=9, wrap=True)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def _padded(v: float) -> tuple[float, float]:
    d = abs(v) * 0.05 or 1.0
    return v - d, v + d


def _scale_bar(pl, mm, dim: int) -> None:
    """A ruler of a round length (1, 2 or 5 x 10^k mm, about a third of the width) under the
    body."""
    x0, x1, y0, y1, z0, _ = mm.bounds
    width = max(x1 - x0, 1e-12)
    k = math.floor(math.log10(width / 3))
    length = max(m * 10.0**k for m in (1, 2, 5) if m * 10.0**k <= width / 2.5 or m == 1)
    below = y0 - 0.12 * max(y1 - y0, width)
    pl.add_ruler(
        [x0, below, z0], [x0 + length, below, z0], title=f"{length:g} mm", number_labels=2, label_format="%g"
    )


def _surface_plot(pv, shown, field, title, png, particles, dim, camera_bounds, size) -> None:
    """2D/3D: the body in mm, coloured by the field (one colour when it is uniform), axes
    in mm, a scale bar."""
    mm = shown.scale(1e3, inplace=False)
    values = np.asarray(mm.point_data[field], float)
    flat = uniform(values)
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    bar = {"title": field, "vertical": False, "position_x": 0.2, "position_y": 0.03, "width": 0.6}
    look = {"color": "#21918c"} if flat else {"scalars": field, "scalar_bar_args": bar}
    pl.add_mesh(mm, show_edges=particles, edge_color="grey", opacity=0.6 if particles else 1.0, **look)
    if particles:
        cloud = pv.PolyData(np.asarray(mm.points))
        cloud.point_data[field] = values
        look = {"color": "#21918c"} if flat else {"scalars": field, "show_scalar_bar": False}
        size_px = int(np.clip(300 / np.sqrt(cloud.n_points), 4, 16))
        pl.add_mesh(cloud, render_points_as_spheres=True, point_size=size_px, **look)
    pl.add_text(title, font_size=9)
    pl.show_bounds(
        mesh=mm,
        xtitle="x [mm]",
        ytitle="y [mm]",
        ztitle="z [mm]",
        show_zaxis=dim == 3,
        font_size=10,
        fmt="%.3g",
    )
    if dim == 3:
        pl.view_isometric()
    else:
        pl.view_xy()
        _scale_bar(pl, mm, dim)
    if camera_bounds is not None:
        pl.reset_camera(bounds=[1e3 * b for b in camera_bounds])
    png.parent.mkdir(parents=True, exist_ok=True)
    pl.screenshot(str(png))
    pl.close()


def _draw(
    run: Path, png: Path, field: str | None, time: float | None, camera_bounds=None, size=(900, 700)
) -> dict:
    pv = pyvista_module()
    src = find_output(run)
    grid, t, times, particles = _read(src, time, pv)
    names = list(grid.point_data.keys())
    scalars = gelfem_fields([n for n in names if grid.point_data[n].ndim == 1])
    field = pick_field(field, scalars, src.name) if field else default_field(scalars)
    warped = DISPLACEMENT in names
    shown = grid.warp_by_vector(DISPLACEMENT, factor=1.0) if warped else grid
    dim = 3 if np.ptp(grid.points[:, 2]) > 0 else 2 if np.ptp(grid.points[:, 1]) > 0 else 1
    title = _title(run, field, shown.point_data[field], t, time, warped)
    if dim == 1:
        _line_plot(shown, field, title, png)
    else:
        _surface_plot(pv, shown, field, title, png, particles, dim, camera_bounds, size)
    gel = _gel_bounds(shown)
    return {
        "png": str(png),
        "source": src.name,
        "field": field,
        "title": title,
        "time": t,
        "times": list(times),
        "warped": warped,
        "dim": dim,
        "points": int(shown.n_points),
        "bounds": [float(b) for b in shown.bounds],
        "gel_bounds": None if gel is None else [float(b) for b in gel],
        "range": [float(np.nanmin(shown.point_data[field])), float(np.nanmax(shown.point_data[field]))],
    }


def _gel_bounds(grid):
    """Bounds of the gel: where the fixed charge is non-zero (every point of a DE lattice)."""
    key = next((n for n in ("c_A [mol/m^3]", "c_fixed [mol/m^3]") if n in grid.point_data.keys()), None)
    if key is None:
        return None
    pts = grid.points[np.asarray(grid.point_data[key]) > 0]
    if not len(pts):
        return None
    return np.column_stack([pts.min(axis=0), pts.max(axis=0)]).ravel()


def needs_fresh_interpreter() -> bool:
    """Whether pictures must be drawn in a fresh interpreter (dolfinx already imported, VTK
    not: see the module docstring)."""
    return "dolfinx" in sys.modules and "vtkmodules" not in sys.modules


def run_fresh(module: str, args: dict) -> None:
    """``python -m module JSON``: a picture drawn in a fresh interpreter; its exit 2 is the
    SceneError it raised there."""
    p = subprocess.run([sys.executable, "-m", module, json.dumps(args)], capture_output=True, text=True)
    if p.returncode == 2:
        raise SceneError(p.stderr.strip().splitlines()[-1])
    if p.returncode != 0:
        raise RuntimeError(f"gelfem view failed: {p.stderr[-2000:]}")


def fresh_main(argv, call) -> int:
    """The fresh interpreter's side of ``run_fresh``: ``call`` the JSON arguments; a
    SceneError is one line on stderr and exit 2."""
    try:
        call(json.loads(argv[0]))
    except SceneError as err:
        print(err, file=sys.stderr)
        return 2
    return 0


def render(
    run: Path, png: Path, field: str | None = None, time: float | None = None, camera_bounds=None
) -> Path:
    """Draw RUN_DIR's fields into ``png``; returns the path (details in ``png``.json)."""
    run, png = Path(run), Path(png)
    if not run.is_dir():
        raise SceneError(f"RUN_DIR: {run} is not a directory")
    if needs_fresh_interpreter():
        a = {"run": str(run), "png": str(png), "field": field, "time": time, "camera_bounds": camera_bounds}
        run_fresh("gelfem.view", a)
        return png
    info = _draw(run, png, field, time, camera_bounds)
    png.with_suffix(".json").write_text(json.dumps(info, indent=1) + "\n")
    return png


def picture_3d(run: Path, name: str = "view3d.png") -> Path | None:
    """The 3D picture a run adds to its matplotlib ones (cuts and lines): the whole body,
    warped, from a corner. None where pyvista is not installed."""
    import importlib.util

    if importlib.util.find_spec("pyvista") is None:
        return None
    return render(Path(run), Path(run) / name)


def _main(argv) -> int:  # the fresh interpreter of ``render``
    return fresh_main(
        argv, lambda a: render(Path(a["run"]), Path(a["png"]), a["field"], a["time"], a["camera_bounds"])
    )


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
