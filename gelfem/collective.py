"""Checks made on every rank together: a SceneError on any rank ends all of them with one
message (no rank left waiting at a later barrier); ``Serial`` stands in for a communicator
where mpi4py is missing or no communicator is given."""

from __future__ import annotations

from .scene import SceneError


class Serial:
    rank, size = 0, 1

    def allgather(self, value):
        return [value]

    def bcast(self, value, root=0):
        return value

    def Abort(self, code):  # pragma: no cover
        raise SystemExit(code)


def agree(comm, func):
    """Run ``func`` on every rank; a SceneError on any rank is raised on all of them (the
    first rank's message), so that no rank is left waiting at a later barrier."""
    result, err = None, None
    try:
        result = func()
    except SceneError as e:
        err = str(e)
    if comm.size > 1:
        errors = comm.allgather(err)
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
