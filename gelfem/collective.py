"""Checks made on every rank together: a SceneError on any rank ends all of them with one
message (no rank left waiting at a later barrier); ``Serial`` stands in for a communicator
where mpi4py is missing or no communicator is given. The collectives of gelfem's own
agreements go through :func:`allgather` / :func:`allreduce_max`: an MPI error there (or one
injected by ``gelfem.faults``) becomes a :class:`CollectiveFailure`, a run failure (exit 3)."""

from __future__ import annotations

from . import faults
from .errors import RunFailure
from .scene import SceneError


class CollectiveFailure(RunFailure):
    """An MPI collective operation failed (the run cannot go on)."""


class Serial:
    rank, size = 0, 1

    def allgather(self, value):
        return [value]

    def allreduce(self, value, op=None):
        return value

    def bcast(self, value, root=0):
        return value

    def barrier(self):
        pass

    def Abort(self, code):  # pragma: no cover
        raise SystemExit(code)


def _mpi_errors() -> tuple:
    try:
        from mpi4py import MPI

        return (MPI.Exception, faults.InjectedMPIError)
    except ImportError:  # pragma: no cover
        return (faults.InjectedMPIError,)


def _collective(label: str, call):
    try:
        faults.collective(label)
        return call()
    except _mpi_errors() as err:
        raise CollectiveFailure(f"{label}: {err}") from None


def allgather(comm, value, label: str = "allgather"):
    """``comm.allgather(value)``; an MPI error becomes CollectiveFailure."""
    return _collective(label, lambda: comm.allgather(value))


def allreduce_max(comm, value, label: str = "allreduce"):
    """The largest ``value`` of every rank of ``comm`` (None or one rank: ``value``, the
    point still counted by ``gelfem.faults``); an MPI error becomes CollectiveFailure."""
    if comm is None or comm.size == 1:
        return _collective(label, lambda: value)
    from mpi4py import MPI

    return _collective(label, lambda: comm.allreduce(value, op=MPI.MAX))


def agree(comm, func):
    """Run ``func`` on every rank; a SceneError on any rank is raised on all of them (the
    first rank's message), so that no rank is left waiting at a later barrier."""
    result, err = None, None
    try:
        result = func()
    except SceneError as e:
        err = str(e)
    if comm.size > 1:
        errors = allgather(comm, err, "agree")
        err = next((e for e in errors if e), None)
    if err:
        raise SceneError(err)
    return result


def on_rank0(comm, compute):
    """A serial (numpy-only) computation under mpirun: rank 0 computes, prints and writes;
    the other ranks wait for its result (or its error), so files are written once. ``comm``
    None or of one rank: just compute."""
    if comm is None or comm.size == 1:
        return compute()
    result = error = None
    if comm.rank == 0:
        try:
            result = compute()
        except Exception as err:  # re-raised on every rank below
            error = err
    result, error = comm.bcast((result, error), root=0)
    if error is not None:
        raise error
    return result


def serial_run(comm, out, compute):
    """``compute(out)`` of a serial level on rank 0 (``on_rank0``); ``out = None``: into a
    temporary directory, dropped afterwards."""
    import tempfile
    from pathlib import Path

    def in_dir():
        if out is not None:
            return compute(Path(out))
        with tempfile.TemporaryDirectory(prefix="gelfem_") as tmp:
            return compute(Path(tmp))

    return on_rank0(comm, in_dir)


LEAVE_SECONDS = 10.0  # how long a failed rank waits for the others before ending them all


def leave(comm, code: int, line: str | None = None) -> None:
    """Every rank meets here before the program exits (``comm``: a duplicate of the world
    made for this alone, so that no other collective matches). A rank that failed
    (``code`` != 0) waits up to LEAVE_SECONDS for the others, then says ``line`` (its
    failure, unsaid so far on a rank other than 0) and ends every rank with MPI_Abort(code)
    rather than leave them waiting in a collective it will never join (a failure on one
    rank only); ranks that succeeded wait for all."""
    import sys
    import time

    req = comm.Ibarrier()
    t0 = time.monotonic()
    while not req.Test():
        if code and time.monotonic() - t0 > LEAVE_SECONDS:
            if line:
                print(line, file=sys.stderr, flush=True)
            comm.Abort(code)
        time.sleep(0.01)
