"""Errors that end a run cleanly (no dolfinx import needed to recognise them)."""


class RunFailure(RuntimeError):
    """A run that cannot go on; the message says why."""


def is_run_failure(err: BaseException) -> bool:
    return isinstance(err, RunFailure)
