"""SIGINT/SIGTERM during a run: a flag that the time loops check at slab (or chemistry-step)
boundaries, so that a run stops between steps with every file closed and a summary written.
A second signal stops at once (:func:`_abort`)."""

from __future__ import annotations

import os
import signal
import sys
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
        _abort(signum)
    _STATE["signal"] = signum
    if signum == signal.SIGINT:
        _acknowledge()


def _acknowledge() -> None:
    """Ctrl-C at a terminal: say at once that the run stops at the end of its slab (rank 0;
    where stderr is a log file or a pipe the one line at the end says it all)."""
    from .faults import env_rank

    try:
        if env_rank() == 0 and os.isatty(2):
            t = _STATE.get("t", 0.0)
            os.write(
                2,
                f"gelfem: stopping at the end of this slab (t = {t:.6g} s); Ctrl-C again to abort\n".encode(),
            )
    except OSError:
        pass


def install() -> None:
    """Catch SIGINT/SIGTERM from now on (main thread only; a no-op elsewhere)."""
    try:
        for s in EXIT:
            signal.signal(s, _handler)
        _STATE["installed"] = True
    except ValueError:  # not the main thread
        pass


def uninstall() -> None:
    """Back to the handlers outside a run: the start-up ones of the command line
    (:func:`early`), else Python's defaults."""
    if _STATE["installed"]:
        for s in EXIT:
            if _STATE.get("early"):
                signal.signal(s, _at_once)
            else:
                signal.signal(s, signal.SIG_DFL if s == signal.SIGTERM else signal.default_int_handler)
        _STATE["installed"] = False
    _STATE["signal"] = 0
    _STATE["t"] = 0.0


def _abort(signum) -> None:
    """Stop at once: one line (rank 0), exit 130/143 without unwinding the stack. An exception
    raised in a handler lands in whatever frame runs: in a ``__del__`` Python prints it as
    "Exception ignored" with a traceback and goes on (a held-down Ctrl-C in the Debian 13
    image), and an extension module that checks signals itself may swallow it (mpi4py 3.1's
    import did: 4 of 30 SIGINTs sent while libmpi loaded let the run go on to exit 0, Debian
    12, 2026-12-24). The files are left as a SIGKILL leaves them, which every writer allows
    for: files replaced atomically, a cut XDMF read back to its last good step, a lock of a
    dead process replaced."""
    from .faults import env_rank

    if env_rank() == 0:
        try:
            os.write(2, f"gelfem: interrupted by {signal.Signals(signum).name} (stopped at once)\n".encode())
        except OSError:
            pass
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # (a flush the signal interrupted: what it held is lost, as on a kill)
            pass
    os._exit(EXIT.get(signum, 128 + signum))


def _at_once(signum, frame):
    _abort(signum)


def quiet_exit(code: int) -> None:
    """The program ends on a signal (``code`` 130/143): further SIGINT/SIGTERM are ignored
    while it exits. Python resets its handlers to the default action when it finalises, so a
    second Ctrl-C while MPI finalises would kill the process (status -2) instead of letting it
    end with ``code``; an ignored signal stays ignored."""
    if code in EXIT.values():
        for s in EXIT:
            try:
                signal.signal(s, signal.SIG_IGN)
            except ValueError:  # not the main thread
                pass


def early() -> dict:
    """The command line, from its first line on: SIGINT/SIGTERM before the run's time loop
    (importing mpi4py, meshing, compiling) or after it end the program at once with exit
    130/143 and one line, not a KeyboardInterrupt traceback. Returns the handlers it
    replaced (for :func:`restore`)."""
    saved = {}
    try:
        for s in EXIT:
            saved[s] = signal.signal(s, _at_once)
        _STATE["early"] = True
    except ValueError:  # not the main thread
        pass
    return saved


def restore(saved: dict) -> None:
    """The handlers from before :func:`early`."""
    _STATE["early"] = False
    for s, h in saved.items():
        if h is not None:
            signal.signal(s, h)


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


def requested(comm=None, t: float | None = None) -> int:
    """The signal received on any rank (0: none). Collective when ``comm`` has several ranks:
    call it at the same point on every rank. ``t``: the time the run has reached (s), said
    when Ctrl-C is pressed. A write failure kept by ``outfile.defer`` on any rank is raised
    here on every rank (``outfile.OutputFailure``)."""
    from . import outfile
    from .collective import allreduce_max

    if t is not None:
        _STATE["t"] = t
    both = allreduce_max(comm, _STATE["signal"] + (256 if outfile.pending() else 0), "stop.requested")
    if both >= 256:  # a write only one rank made failed (history rows): every rank stops
        outfile.raise_pending(comm)
    return both % 256


def check(comm, t: float, steps: int) -> None:
    """Raise :class:`Interrupted` when a signal arrived (on any rank)."""
    sig = requested(comm)
    if sig:
        raise Interrupted(sig, t, steps)
