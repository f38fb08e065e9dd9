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

import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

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


def default_field(names) -> str:
    """The first cation concentration, else the first concentration, else the first field."""
    conc = [n for n in names if n.startswith("c_") and "fixed" not in n and not n.startswith("c_A ")]
    for n in conc:
        if n.split()[0][2:] in ("Na", "K", "Ca", "Mg", "Li", "H"):
            return n
    return conc[0] if conc else sorted(names)[0]


# ------------------------------------------------------------------ drawing
def _draw(
    run: Path, png: Path, field: str | None, time: float | None, camera_bounds=None, size=(900, 700)
) -> dict:
    pv = pyvista_module()
    src = find_output(run)
    try:
        if src.suffix == ".pvd":
            grid, t, times = read_pvd(src, time, pv)
            particles = False
        else:
            snap = read_xdmf(src, time)
            grid, t, times, particles = _grid(snap, pv), snap.time, snap.times, snap.particles
    except SceneError:
        raise
    except Exception as err:  # a truncated or garbage file (a run killed while writing it)
        first = (str(err).splitlines() or [type(err).__name__])[0][:120]
        raise SceneError(
            f"RUN_DIR: {src} (or the data it points to) cannot be read ({type(err).__name__}: {first}); "
            "was its run killed while writing it?"
        ) from None
    names = list(grid.point_data.keys())
    scalars = [n for n in names if grid.point_data[n].ndim == 1]
    field = field or default_field(scalars)
    if field not in scalars:
        raise SceneError(f"--field: {field!r} is not in {src.name}; allowed: {', '.join(scalars)}")
    warped = DISPLACEMENT in names
    shown = grid.warp_by_vector(DISPLACEMENT, factor=1.0) if warped else grid
    dim = 3 if np.ptp(grid.points[:, 2]) > 0 else 2 if np.ptp(grid.points[:, 1]) > 0 else 1
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    bar = {"title": field, "vertical": False, "position_x": 0.2, "position_y": 0.03, "width": 0.6}
    if dim == 1:  # a profile: the field drawn as the height of the line, coloured by it
        v = np.asarray(shown.point_data[field], float)
        span = float(np.ptp(v)) or 1.0
        shown = shown.copy()
        shown.points[:, 1] = (v - v.min()) / span * 0.4 * float(np.ptp(shown.points[:, 0]))
        pl.add_mesh(shown, scalars=field, line_width=5, scalar_bar_args=bar)
    else:
        pl.add_mesh(
            shown,
            scalars=field,
            show_edges=particles,
            edge_color="grey",
            scalar_bar_args=bar,
            opacity=0.6 if particles else 1.0,
        )
    if particles:
        cloud = pv.PolyData(np.asarray(shown.points))
        cloud.point_data[field] = np.asarray(shown.point_data[field])
        pl.add_mesh(
            cloud,
            scalars=field,
            render_points_as_spheres=True,
            point_size=int(np.clip(300 / np.sqrt(cloud.n_points), 4, 16)),
            show_scalar_bar=False,
        )
    pl.add_text(
        f"{run.name}: {field}, t = {t:.4g} s" + (" (warped by displacement)" if warped else ""), font_size=9
    )
    if dim == 3:
        pl.view_isometric()
    else:
        pl.view_xy()
    if camera_bounds is not None:
        pl.reset_camera(bounds=camera_bounds)
    png.parent.mkdir(parents=True, exist_ok=True)
    pl.screenshot(str(png))
    pl.close()
    gel = _gel_bounds(shown)
    return {
        "png": str(png),
        "source": src.name,
        "field": field,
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


def render(
    run: Path, png: Path, field: str | None = None, time: float | None = None, camera_bounds=None
) -> Path:
    """Draw RUN_DIR's fields into ``png``; returns the path (details in ``png``.json)."""
    run, png = Path(run), Path(png)
    if not run.is_dir():
        raise SceneError(f"RUN_DIR: {run} is not a directory")
    if "dolfinx" in sys.modules and "vtkmodules" not in sys.modules:
        args = json.dumps(
            {"run": str(run), "png": str(png), "field": field, "time": time, "camera_bounds": camera_bounds}
        )
        p = subprocess.run([sys.executable, "-m", "gelfem.view", args], capture_output=True, text=True)
        if p.returncode == 2:
            raise SceneError(p.stderr.strip().splitlines()[-1])
        if p.returncode != 0:
            raise RuntimeError(f"gelfem view failed: {p.stderr[-2000:]}")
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
    a = json.loads(argv[0])
    try:
        render(Path(a["run"]), Path(a["png"]), a["field"], a["time"], a["camera_bounds"])
    except SceneError as err:
        print(err, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
