"""`gelfem view RUN --animate --out FILE.gif` and `gelfem view RUN --out FILE.png --times
T1,T2,...`: the gel at several saved times, warped by its displacement and coloured by one
field on one colour scale and in one camera frame, so that frames and panels compare.

The animation is a GIF (Pillow, which matplotlib brings), with an MP4 beside it when
imageio and imageio-ffmpeg are installed; FILE.json says what was drawn and whether the MP4
was written. The panel picture is one row of off-screen pyvista images composed by
matplotlib, each titled with its time, under one colour bar. Off-screen rendering and the
pyvista-before-dolfinx order: see ``gelfem.view``."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np

from .scene import SceneError
from .view import (
    DISPLACEMENT,
    _read,
    default_field,
    find_output,
    fresh_main,
    gelfem_fields,
    nearest,
    needs_fresh_interpreter,
    pick_field,
    pyvista_module,
    run_fresh,
)

CMAP = "viridis"
FRAME_MS = 250  # GIF: a quarter second a frame


def _states(run: Path, field: str | None, times=None):
    """(field, [(t, warped grid)]) at ``times`` (saved times nearest them; None: every saved
    time), the grids in mm."""
    pv = pyvista_module()
    src = find_output(run)
    grid, _, saved, _ = _read(src, None, pv)
    names = list(grid.point_data.keys())
    scalars = gelfem_fields([n for n in names if grid.point_data[n].ndim == 1])
    field = pick_field(field, scalars, src.name) if field else default_field(scalars)
    picked = sorted(set(saved)) if times is None else sorted({nearest(saved, t) for t in times})
    warped = DISPLACEMENT in names
    states = []
    for t in picked:
        g, t_read, _, _ = _read(src, t, pv)
        if warped:
            g = g.warp_by_vector(DISPLACEMENT, factor=1.0)
        states.append((t_read, g.scale(1e3, inplace=False)))
    return field, states, warped


def _frame_of(states) -> tuple[list, int]:
    """The bounds (mm) that hold the body at every time, and its dimension."""
    b = np.array([g.bounds for _, g in states])
    bounds = [b[:, 0].min(), b[:, 1].max(), b[:, 2].min(), b[:, 3].max(), b[:, 4].min(), b[:, 5].max()]
    dim = 3 if bounds[5] - bounds[4] > 0 else 2
    if bounds[3] - bounds[2] <= 0:
        raise SceneError("gelfem view --animate/--times: a 1D run has no shape to draw; use --out FILE.png")
    return bounds, dim


def _clim(states, field: str) -> tuple[float, float]:
    lo = min(float(np.nanmin(g.point_data[field])) for _, g in states)
    hi = max(float(np.nanmax(g.point_data[field])) for _, g in states)
    return (lo, hi) if hi > lo else (lo - abs(lo) * 0.05 - 1e-30, hi + abs(hi) * 0.05 + 1e-30)


def _image(pv, grid, field, clim, bounds, dim, size, text=None) -> np.ndarray:
    """One off-screen picture (RGB array) of the body in the shared frame."""
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    pl.set_background("white")
    bar = {"title": field, "vertical": False, "position_x": 0.2, "position_y": 0.03, "width": 0.6}
    pl.add_mesh(
        grid,
        scalars=field,
        clim=clim,
        cmap=CMAP,
        show_scalar_bar=text is not None,
        scalar_bar_args={**bar, "color": "black"},
    )
    if text is not None:
        pl.add_text(text, font_size=10, color="black")
    if dim == 3:
        pl.view_isometric()
    else:
        pl.view_xy()
    pl.reset_camera(bounds=bounds)
    if dim == 2:  # fill the window: a parallel view that just holds the frame
        pl.enable_parallel_projection()
        half = max(bounds[3] - bounds[2], (bounds[1] - bounds[0]) * size[1] / size[0]) / 2
        pl.camera.parallel_scale = 1.15 * half
    img = pl.screenshot(return_img=True)
    pl.close()
    return np.asarray(img)[..., :3]


def animate(run: Path, out: Path, field: str | None = None, size=(640, 520)) -> dict:
    """Every saved time of RUN as one frame of ``out`` (.gif; .mp4 beside it when
    imageio-ffmpeg is installed)."""
    from PIL import Image

    pv = pyvista_module()
    field, states, warped = _states(Path(run), field)
    bounds, dim = _frame_of(states)
    clim = _clim(states, field)
    title = f"{Path(run).name}: {field}" + (", warped by the displacement" if warped else "")
    frames = [
        _image(pv, g, field, clim, bounds, dim, size, text=f"{title}\nt = {t:.4g} s") for t, g in states
    ]
    out.parent.mkdir(parents=True, exist_ok=True)
    imgs = [Image.fromarray(f) for f in frames]
    imgs[0].save(out, save_all=True, append_images=imgs[1:], duration=FRAME_MS, loop=0)
    mp4 = _mp4(frames, out.with_suffix(".mp4"))
    return {
        "gif": str(out),
        "mp4": mp4["path"],
        "mp4_note": mp4["note"],
        "field": field,
        "warped": warped,
        "frames": len(frames),
        "times": [t for t, _ in states],
        "range": list(clim),
        "bounds_mm": [float(b) for b in bounds],
    }


def _mp4(frames, path: Path) -> dict:
    if importlib.util.find_spec("imageio") is None or importlib.util.find_spec("imageio_ffmpeg") is None:
        return {"path": None, "note": "no MP4: needs imageio and imageio-ffmpeg (pip install imageio-ffmpeg)"}
    import imageio.v2 as imageio

    even = [f[: f.shape[0] // 2 * 2, : f.shape[1] // 2 * 2] for f in frames]  # H.264: even sizes
    with imageio.get_writer(str(path), fps=1000 // FRAME_MS, macro_block_size=2) as w:
        for f in even:
            w.append_data(f)
    return {"path": str(path), "note": ""}


def _layout(bounds, dim: int, n: int) -> tuple[tuple, tuple, tuple]:
    """(rows, columns), the figure's inches and each image's pixels: side by side, or one
    above the other for a body much wider than tall (a strip)."""
    aspect = (bounds[3] - bounds[2]) / max(bounds[1] - bounds[0], 1e-300)
    if dim == 2 and aspect < 0.4:
        px = (900, int(900 * max(min(3 * aspect, 0.6), 0.12)))
        return (n, 1), (8.0, 1.2 + n * (0.35 + 7.6 * px[1] / px[0])), px
    return (1, n), (3.0 * n + 0.6, 3.6), (520, 460)


def panels(run: Path, png: Path, times, field: str | None = None) -> dict:
    """The body at the saved times nearest ``times`` on one colour scale, in one frame."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors

    pv = pyvista_module()
    field, states, warped = _states(Path(run), field, times)
    bounds, dim = _frame_of(states)
    clim = _clim(states, field)
    grid, inches, px = _layout(bounds, dim, len(states))
    fig, axes = plt.subplots(*grid, figsize=inches, squeeze=False, layout="constrained")
    for ax, (t, g) in zip(axes.ravel(), states):
        ax.imshow(_image(pv, g, field, clim, bounds, dim, px))
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"t = {t:.3g} s", fontsize=10)
    sm = cm.ScalarMappable(norm=colors.Normalize(*clim), cmap=CMAP)
    bar = fig.colorbar(sm, ax=list(axes.ravel()), orientation="horizontal", fraction=0.08, aspect=40)
    bar.set_label(field)
    how = ", warped by the displacement" if warped else ""
    fig.suptitle(f"{Path(run).name}: {field.split(' [')[0]}{how}", fontsize=10)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100)
    plt.close(fig)
    times = [t for t, _ in states]
    return {"png": str(png), "field": field, "warped": warped, "times": times, "range": list(clim)}


def write(run: Path, out: Path, field: str | None, times, animated: bool) -> Path:
    """``animate`` or ``panels`` into ``out``, what was drawn in ``out``.json; in a fresh
    interpreter when dolfinx is already imported (see ``gelfem.view``)."""
    run, out = Path(run), Path(out)
    if not run.is_dir():
        raise SceneError(f"RUN_DIR: {run} is not a directory")
    if needs_fresh_interpreter():
        a = {"run": str(run), "out": str(out), "field": field, "times": times, "animated": animated}
        run_fresh("gelfem.animate", a)
        return out
    info = animate(run, out, field) if animated else panels(run, out, times, field)
    out.with_suffix(".json").write_text(json.dumps(info, indent=1) + "\n")
    return out


def parse_times(text: str | None):
    """``--times 0,100,1e4``: finite times in s."""
    if text is None:
        return None
    try:
        times = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise SceneError(f"--times: {text!r} is not a comma-separated list of times in s") from None
    if not times or not all(np.isfinite(times)):
        raise SceneError(f"--times: {text!r} must list finite times in s, e.g. 0,100,1e4")
    return times


def _main(argv) -> int:  # the fresh interpreter of ``write``
    return fresh_main(
        argv, lambda a: write(Path(a["run"]), Path(a["out"]), a["field"], a["times"], a["animated"])
    )


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
