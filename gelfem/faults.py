"""Fault injection, for tests: the environment variable ``GELFEM_FAULTS`` makes the n-th file
write fail, the n-th MPI collective raise or the n-th Newton solve diverge, so that the
handling of each failure can be driven through every output path without a full disk, a
broken network or a hard problem. Unset, every call here is one dictionary lookup.

    GELFEM_FAULTS="write:5:ENOSPC"   the 5th file write fails with ENOSPC (or EIO, EACCES ...)
    GELFEM_FAULTS="write:5:EIO@1"    ... on rank 1 only (default: every rank that gets there)
    GELFEM_FAULTS="collective:7"     the 7th collective operation raises (an MPI error)
    GELFEM_FAULTS="newton:2"         the 2nd Newton solve and every later one diverge
    GELFEM_FAULTS="newton:2:once"    only the 2nd diverges (the slab control retries it)

Several faults are separated by commas. ``GELFEM_FAULTS_TRACE=FILE`` appends every point
reached to FILE (FILE.rank<r> on ranks above 0) as ``kind n label``: a test reads it to
aim a fault at each point in turn. The write points are the calls of
``gelfem.outfile`` (every file gelfem writes goes through them), the collective points
those of ``gelfem.collective`` and ``gelfem.stop``, the Newton points
``fem.solvers.newton.NewtonSolver.solve``.
"""

from __future__ import annotations

import errno
import os
from dataclasses import dataclass

ENV, TRACE = "GELFEM_FAULTS", "GELFEM_FAULTS_TRACE"
KINDS = ("write", "collective", "newton")


class InjectedMPIError(RuntimeError):
    """What an injected collective fault raises (as mpi4py's MPI.Exception would)."""


@dataclass(frozen=True)
class Fault:
    kind: str
    n: int
    how: str = ""  # write: the errno name; newton: "once" or ""
    rank: int | None = None


_STATE: dict = {"spec": None, "faults": (), "counts": {}}


def parse(text: str) -> tuple[Fault, ...]:
    """The faults of a ``GELFEM_FAULTS`` value; ValueError on a malformed one."""
    out = []
    for item in filter(None, (s.strip() for s in text.split(","))):
        body, _, rank = item.partition("@")
        kind, _, rest = body.partition(":")
        n, _, how = rest.partition(":")
        if kind not in KINDS or not n.isdigit() or int(n) < 1 or (rank and not rank.isdigit()):
            raise ValueError(f"{ENV}: {item!r} is not kind:n[:how][@rank] with kind in {', '.join(KINDS)}")
        if kind == "newton" and rank:  # (SNES decides on all ranks together)
            raise ValueError(f"{ENV}: {item!r}: a Newton solve diverges on every rank alike, no @rank")
        if kind == "write" and not hasattr(errno, how or "ENOSPC"):
            raise ValueError(f"{ENV}: {how!r} is not an errno name (ENOSPC, EIO, ...)")
        out.append(
            Fault(kind, int(n), how or ("ENOSPC" if kind == "write" else ""), int(rank) if rank else None)
        )
    return tuple(out)


def _faults() -> tuple[Fault, ...]:
    spec = os.environ.get(ENV, "")
    if spec != _STATE["spec"]:  # (re)read when the variable changes (tests set it per run)
        _STATE.update(spec=spec, faults=parse(spec), counts={})
    return _STATE["faults"]


def env_rank() -> int:
    """This process's MPI rank from the launcher's environment (0 without one; no MPI import)."""
    for var in ("OMPI_COMM_WORLD_RANK", "PMI_RANK", "PMIX_RANK"):
        if os.environ.get(var, "").isdigit():
            return int(os.environ[var])
    return 0


def _reached(kind: str, label: str) -> Fault | None:
    """Count a point of ``kind``; the fault aimed at it, if any."""
    faults = _faults()
    trace = os.environ.get(TRACE)
    if not faults and not trace:
        return None
    n = _STATE["counts"][kind] = _STATE["counts"].get(kind, 0) + 1
    if trace:
        suffix = f".rank{env_rank()}" if env_rank() else ""
        with open(trace + suffix, "a") as fh:
            fh.write(f"{kind} {n} {label}\n")
    for f in faults:
        once = f.kind != "newton" or f.how == "once"
        hit = n == f.n if once else n >= f.n
        if f.kind == kind and hit and (f.rank is None or f.rank == env_rank()):
            return f
    return None


def active() -> bool:
    """Whether faults are aimed or traced (the same on every rank: one environment)."""
    return bool(_faults()) or bool(os.environ.get(TRACE))


def write(label: str) -> None:
    """A file write is about to happen: raise the OSError aimed at it."""
    f = _reached("write", label)
    if f is not None:
        code = getattr(errno, f.how)
        raise OSError(code, f"{os.strerror(code)} (injected by {ENV})", label)


def collective(label: str) -> None:
    """A collective operation is about to happen: raise the MPI error aimed at it."""
    if _reached("collective", label) is not None:
        raise InjectedMPIError(f"MPI error in {label} (injected by {ENV})")


def newton(label: str = "newton") -> bool:
    """A Newton solve is about to start: whether it is to diverge."""
    return _reached("newton", label) is not None


def reset() -> None:
    """Start counting again (a new run in the same process); ValueError when the variable is
    malformed."""
    _STATE.update(spec=None, faults=(), counts={})
    _faults()
