"""Small helpers that make gelfem's matplotlib pictures read (no dolfinx): uniform fields
drawn as uniform, and t = 0 on a log time axis."""

from __future__ import annotations

import numpy as np


def uniform(values, rtol: float = 1e-7) -> bool:
    """Equal to round-off: a spread below ``rtol`` of the largest magnitude (or all zero)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return not len(v) or float(np.ptp(v)) <= rtol * max(float(np.abs(v).max()), 1e-300)


def panel_title(name: str, values) -> str:
    """The panel's name, with the value when the field is uniform."""
    return f"{name} = {float(np.nanmean(values)):.6g} everywhere" if uniform(values) else name


def zero_time(*times) -> float:
    """Where t = 0 goes on a log axis: one decade below the first positive time."""
    t = np.concatenate([np.asarray(x, float).ravel() for x in times])
    pos = t[t > 0]
    return float(pos.min() / 10) if len(pos) else 1.0


def log_times(t, zero: float | None = None) -> np.ndarray:
    """Times for a log axis, t = 0 drawn at ``zero`` (default ``zero_time(t)``)."""
    t = np.asarray(t, float)
    return np.where(t > 0, t, zero_time(t) if zero is None else zero)


def zero_tick(ax, zero: float) -> None:
    """Mark the place where t = 0 is drawn on a log time axis."""
    ax.axvline(zero, color="0.8", lw=0.6)
    ax.annotate(
        "t = 0",
        (zero, 0),
        xycoords=("data", "axes fraction"),
        xytext=(2, 2),
        textcoords="offset points",
        fontsize=7,
        color="0.4",
    )
