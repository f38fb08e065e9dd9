"""Errors that end a run cleanly (no dolfinx import needed to recognise them)."""


class RunFailure(RuntimeError):
    """A run that cannot go on; the message says why."""


def is_run_failure(err: BaseException) -> bool:
    """A RunFailure, or the form compiler's cache holding a half-written entry (FFCx waits
    for a compile that a killed process left unfinished, then times out; its message names
    the file to remove): the run cannot go on, and the user can fix it."""
    # under mpirun dolfinx re-raises it as a RuntimeError on every rank, naming it on rank 0
    msg = str(err)
    stale_cache = isinstance(err, (TimeoutError, RuntimeError)) and (
        "JIT compilation timed out" in msg or msg.endswith("Compilation failed on root node.")
    )
    return isinstance(err, RunFailure) or stale_cache


def one_line(err: BaseException) -> str:
    """The error's message on one line (FFCx's spans several)."""
    return " ".join(str(err).split())
