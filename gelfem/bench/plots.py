"""Pictures of the benchmark data (matplotlib, Agg): the work-precision chart (one panel per
error kind, one curve per method, log-log) and the stability map (one heat map per method)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

OUTCOMES = ("converged", "wrong", "diverged", "refused")
COLOURS = ("#2ca02c", "#ff7f0e", "#d62728", "#7f7f7f")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def work_precision_png(rows, path: Path) -> Path:
    plt = _plt()
    kinds = [k for k in dict.fromkeys(r.error_kind for r in rows) if k not in ("skipped", "failed")]
    n = max(len(kinds), 1)
    cols = min(n, 3)
    nrow = -(-n // cols)
    fig, axes = plt.subplots(nrow, cols, figsize=(5.2 * cols, 4.2 * nrow), squeeze=False)
    for ax, kind in zip(axes.flat, kinds):
        for method in dict.fromkeys(r.method for r in rows if r.error_kind == kind):
            pts = sorted(
                (r.wall_time, r.error)
                for r in rows
                if r.method == method and r.error_kind == kind and r.error and r.error > 0
            )
            if pts:
                w, e = zip(*pts)
                ax.loglog(w, e, "o-", label=method, ms=4)
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("relative error")
        ax.set_title(kind.replace("_", " "), fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # every run of this kind failed: no curve
            ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(kinds) :]:
        ax.axis("off")
    skipped = [f"{r.method}: {r.note}" for r in rows if r.error_kind == "skipped"]
    if skipped:
        fig.text(0.01, 0.005, "skipped: " + "; ".join(skipped)[:300], fontsize=6)
    fig.suptitle("work-precision (error against wall time)")
    fig.tight_layout(rect=(0, 0.03, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _edges(values) -> np.ndarray:
    """Cell edges around sorted positive values on a log axis."""
    v = np.log(np.asarray(values, float))
    if len(v) == 1:
        return np.exp([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.exp(np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]]))


def stability_png(rows, path: Path) -> Path:
    plt = _plt()
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    methods = list(dict.fromkeys(r["method"] for r in rows))
    cols = min(len(methods), 4)
    nrow = -(-len(methods) // cols)
    fig, axes = plt.subplots(nrow, cols, figsize=(4.0 * cols, 3.4 * nrow), squeeze=False)
    cmap = ListedColormap(COLOURS)
    for ax, method in zip(axes.flat, methods):
        sel = [r for r in rows if r["method"] == method]
        xs = sorted({r["dt_over_tau"] for r in sel})
        ys = sorted({r["h_over_debye"] for r in sel})
        img = np.full((len(ys), len(xs)), np.nan)
        for r in sel:
            img[ys.index(r["h_over_debye"]), xs.index(r["dt_over_tau"])] = OUTCOMES.index(r["outcome"])
        # cells centred on the values on log axes (edges at the geometric midpoints)
        ax.pcolormesh(_edges(xs), _edges(ys), img, cmap=cmap, vmin=-0.5, vmax=len(OUTCOMES) - 0.5)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.tick_params(labelsize=7)
        xl, yl = sel[0]["axes"].split(", ", 1)
        ax.set_xlabel(xl, fontsize=8)
        ax.set_ylabel(yl, fontsize=8)
        ax.set_title(method, fontsize=9)
    for ax in list(axes.flat)[len(methods) :]:
        ax.axis("off")
    fig.legend(
        handles=[Patch(color=c, label=o) for o, c in zip(OUTCOMES, COLOURS)],
        loc="lower center",
        ncol=len(OUTCOMES),
        fontsize=8,
    )
    fig.suptitle(
        "stability map; tau = lambda_D^2 / D, the charge-relaxation time (lambda_D the Debye length)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.06, 1, 0.96))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
