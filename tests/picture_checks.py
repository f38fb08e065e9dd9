"""What makes a matplotlib picture unreadable, found from the drawn figure: text boxes that
overlap (titles, axis labels, tick labels, offset texts, legends, colourbar labels, the
figure title), text cut off at the figure's edge, a legend over the data, empty axes, and
colourbar ticks that all read the same. ``Recorder`` hooks ``Figure.savefig`` so that every
picture gelfem writes is checked as it is saved."""

from __future__ import annotations

import itertools

import numpy as np


def _texts(fig, renderer) -> list[tuple[str, object]]:
    """(what, window extent) of every visible, non-empty text of the figure."""
    found = []

    def add(what, artist):
        if artist is None or not artist.get_visible():
            return
        if hasattr(artist, "get_text") and not artist.get_text().strip():
            return
        found.append((what, artist.get_window_extent(renderer)))

    if fig._suptitle is not None:
        add("figure title", fig._suptitle)
    for t in fig.texts:
        if t is not fig._suptitle:
            add(f"figure text {t.get_text()[:20]!r}", t)
    for lg in fig.legends:
        add("figure legend", lg)
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible() or not ax.axison:
            continue
        name = f"axes {k} ({ax.get_title()[:30] or ax.get_label()})"
        for t in (ax.title, ax._left_title, ax._right_title):
            add(f"{name} title", t)
        for axis, letter in ((ax.xaxis, "x"), (ax.yaxis, "y")):
            add(f"{name} {letter}-label", axis.label)
            add(f"{name} {letter} offset text", axis.get_offset_text())
            for j, tick in enumerate(_drawn_ticks(axis)):
                add(f"{name} {letter} tick {j} {tick.get_text()!r}", tick)
        if ax.get_legend() is not None:
            add(f"{name} legend", ax.get_legend())
        for t in ax.texts:
            add(f"{name} text {t.get_text()[:20]!r}", t)
    return found


def _drawn_ticks(axis) -> list:
    """The tick labels matplotlib draws: those of the ticks inside the axis' view
    (``Axis._update_ticks``, what ``Axis.draw`` uses)."""
    ticks = axis._update_ticks()
    labels = [t.label1 for t in ticks] + [t.label2 for t in ticks]
    return [lb for lb in labels if lb.get_visible() and lb.get_text().strip()]


def overlaps(fig, renderer) -> list[str]:
    items = _texts(fig, renderer)
    bad = []
    for (wa, ba), (wb, bb) in itertools.combinations(items, 2):
        inter = min(ba.x1, bb.x1) - max(ba.x0, bb.x0), min(ba.y1, bb.y1) - max(ba.y0, bb.y0)
        if inter[0] > 1 and inter[1] > 1:  # more than a pixel each way
            bad.append(f"{wa} overlaps {wb}")
    return bad


def cut_off(fig, renderer) -> list[str]:
    W, H = fig.bbox.width, fig.bbox.height
    return [
        f"{what} runs off the figure"
        for what, b in _texts(fig, renderer)
        if b.x0 < -1 or b.y0 < -1 or b.x1 > W + 1 or b.y1 > H + 1
    ]


def _is_colorbar(ax) -> bool:
    return hasattr(ax, "_colorbar") or ax.get_label() == "<colorbar>"


def empty_axes(fig) -> list[str]:
    bad = []
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible() or not ax.axison or _is_colorbar(ax):
            continue
        drawn = [a for a in ax.lines + ax.collections + ax.images + ax.patches if a.get_visible()]
        drawn = [a for a in drawn if not (hasattr(a, "get_xydata") and len(a.get_xydata()) == 0)]
        if not drawn:
            bad.append(f"axes {k} ({ax.get_title()[:30]}) is empty")
    return bad


def legend_over_data(fig, renderer) -> list[str]:
    """A legend box with data points of its axes' lines (not the helper lines at constant
    x or y) inside it."""
    bad = []
    for k, ax in enumerate(fig.axes):
        lg = ax.get_legend()
        if lg is None or not lg.get_visible():
            continue
        box = lg.get_window_extent(renderer)
        for line in ax.lines:
            xy = np.asarray(line.get_xydata(), float)
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            if len(xy) < 3 or np.ptp(xy[:, 0]) == 0 or np.ptp(xy[:, 1]) == 0:
                continue
            pts = line.get_transform().transform(xy)
            inside = (pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) & (pts[:, 1] > box.y0) & (pts[:, 1] < box.y1)
            if inside.any():
                bad.append(f"axes {k} ({ax.get_title()[:30]}): legend over the data of {line.get_label()!r}")
                break
    return bad


def same_ticks(fig) -> list[str]:
    """Colourbar (or any axis) tick labels that all read the same ("2.29 2.29 2.29")."""
    bad = []
    for k, ax in enumerate(fig.axes):
        if not ax.get_visible() or not ax.axison:
            continue
        for axis, letter in ((ax.xaxis, "x"), (ax.yaxis, "y")):
            labels = [t.get_text() for t in _drawn_ticks(axis)]
            if len(labels) >= 3 and len(set(labels)) < len(labels):
                bad.append(f"axes {k} ({ax.get_title()[:30]}) {letter} ticks repeat: {labels}")
    return bad


def problems(fig) -> list[str]:
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    return (
        overlaps(fig, renderer)
        + cut_off(fig, renderer)
        + empty_axes(fig)
        + legend_over_data(fig, renderer)
        + same_ticks(fig)
    )


class Recorder:
    """Checks every figure saved while it is installed: ``found[file name] = problems``."""

    def __init__(self, monkeypatch):
        from matplotlib.figure import Figure

        self.found: dict = {}
        self.figures: dict = {}  # file name -> the figure (closed after saving; still readable)
        original = Figure.savefig
        recorder = self

        def savefig(fig, fname, *args, **kw):
            name = getattr(fname, "name", str(fname)).rsplit("/", 1)[-1]
            recorder.found[name] = problems(fig)
            recorder.figures[name] = fig
            return original(fig, fname, *args, **kw)

        monkeypatch.setattr(Figure, "savefig", savefig)
