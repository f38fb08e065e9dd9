"""The one summary builder: every level's summary.json has the same fixed keys (SI units).

No dolfinx here. A runner passes what it knows; keys it does not know stay None (e.g.
``mesh`` of the statistical theory, ``donnan_potential`` of a level without a potential).
"""

from __future__ import annotations

import time

FIXED_KEYS = (
    "model",
    "dolfinx_version",
    "wall_time",
    "timings",
    "final_time",
    "gel_center",
    "donnan_potential",
    "interface_potential",
    "swelling_ratio",
    "mesh",
    "steps",
    "newton_iterations",
)
TIMING_KEYS = ("mesh", "setup", "solve", "output")


def build(model: str, timings: dict | None = None, **values) -> dict:
    """A summary with every fixed key (None where the level has no value) and the level's
    further values after them."""
    s: dict = {k: None for k in FIXED_KEYS}
    s["model"] = model
    t = {k: 0.0 for k in TIMING_KEYS}
    t.update(timings or {})
    s["timings"] = t
    s.update(values)
    return s


def finish(summary: dict, t_start: float) -> dict:
    """Stamp the dolfinx version and the wall time since ``t_start`` (perf_counter)."""
    summary["dolfinx_version"] = dolfinx_version()
    summary["wall_time"] = time.perf_counter() - t_start
    return summary


def dolfinx_version() -> str | None:
    """The installed dolfinx's version, without importing it where no run did: importing
    dolfinx initialises PETSc, a collective call under mpirun that hung a serial level's
    (DE's) interrupted run when rank 0 alone stamped its summary."""
    import sys

    mod = sys.modules.get("dolfinx")
    if mod is not None:
        return mod.__version__
    from importlib import metadata

    try:
        return metadata.version("fenics-dolfinx")
    except metadata.PackageNotFoundError:
        return None


class Stopwatch:
    """Adds the seconds spent in ``with watch("solve"):`` blocks to ``watch.timings``."""

    def __init__(self) -> None:
        self.timings = {k: 0.0 for k in TIMING_KEYS}

    def __call__(self, key: str):
        return _Lap(self.timings, key)


class _Lap:
    def __init__(self, timings: dict, key: str) -> None:
        self.timings, self.key = timings, key

    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        self.timings[self.key] += time.perf_counter() - self.t0
