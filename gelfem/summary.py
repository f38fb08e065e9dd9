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
    "linear_iterations_mean",  # Krylov iterations per Newton step; None with a direct solver
    "linear_iterations_max",
    "memory_peak",  # {"rank0": bytes, "max": bytes}: peak resident memory over the ranks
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


def memory_peak(comm=None) -> dict:
    """Peak resident memory (resource ru_maxrss, KiB on Linux) in bytes of rank 0 and the
    largest over the ranks of ``comm`` (collective; None: this process alone)."""
    import resource

    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    peaks = [rss] if comm is None else comm.allgather(rss)
    return {"rank0": int(peaks[0]), "max": int(max(peaks))}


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
