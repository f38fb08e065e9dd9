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
