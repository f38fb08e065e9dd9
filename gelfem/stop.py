"""SIGINT/SIGTERM during a run: a flag that the time loops check at slab (or chemistry-step)
boundaries, so that a run stops between steps with every file closed and a summary written.
A second signal stops at once (KeyboardInterrupt, caught by the command line)."""

from __future__ import annotations

import signal
from contextlib import contextmanager

from .errors import RunFailure

_STATE = {"signal": 0, "installed": False}
EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}


class Interrupted(RunFailure):
    """The run stopped at a step boundary on a signal; ``t`` is the time reached (s)."""

    def __init__(self, signum: int, t: float, steps: int):
        self.signum, self.t, self.steps = signum, t, steps
        super().__init__(f"interrupted by {signal.Signals(signum).name} at t = {t:.6g} s after {steps} steps")

    def __reduce__(self):  # crosses ranks by pickle (serial models under mpirun)
        return (Interrupted, (self.signum, self.t, self.steps))

    @property
    def exit_code(self) -> int:
        return EXIT.get(self.signum, 128 + self.signum)


def _handler(signum, frame):
    if _STATE["signal"]:
        raise KeyboardInterrupt
    _STATE["signal"] = signum


def install() -> None:
    """Catch SIGINT/SIGTERM from now on (main thread only; a no-op elsewhere)."""
    try:
        for s in EXIT:
            signal.signal(s, _handler)
        _STATE["installed"] = True
    except ValueError:  # not the main thread
        pass


def uninstall() -> None:
    if _STATE["installed"]:
        for s in EXIT:
            signal.signal(s, signal.SIG_DFL if s == signal.SIGTERM else signal.default_int_handler)
        _STATE["installed"] = False
    _STATE["signal"] = 0


@contextmanager
def handlers_kept():
    """Put the SIGINT/SIGTERM handlers back after code that replaces them. Gmsh's Python API
    sets SIGINT to the default action: gmsh 4.8 (Debian 12) when imported, restoring the
    handler of import time in finalize(); gmsh 4.13 (Debian 13) in initialize(), never
    restored (its finalize() reads a module global that initialize() only sets locally). That
    was the Debian 13 defect: SIGINT during a run killed it (return code -2) although this
    module's handler had been installed; SIGTERM, which Gmsh leaves alone, was handled
    (measured with /proc/self/status SigCgt in the trixie image)."""
    saved = {s: signal.getsignal(s) for s in EXIT}
    try:
        yield
    finally:
        for s, h in saved.items():
            if h is not None and signal.getsignal(s) is not h:
                try:
                    signal.signal(s, h)
                except ValueError:  # not the main thread: nothing was installed from here
                    pass


def requested(comm=None) -> int:
    """The signal received on any rank (0: none). Collective when ``comm`` has several ranks:
    call it at the same point on every rank."""
    sig = _STATE["signal"]
    if comm is not None and comm.size > 1:
        sig = comm.allreduce(sig, op=_max_op())
    return sig


def _max_op():
    from mpi4py import MPI

    return MPI.MAX


def check(comm, t: float, steps: int) -> None:
    """Raise :class:`Interrupted` when a signal arrived (on any rank)."""
    sig = requested(comm)
    if sig:
        raise Interrupted(sig, t, steps)
