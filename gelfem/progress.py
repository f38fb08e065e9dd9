"""Progress of a run: simulated time as a fraction of ``time.end`` on a log scale, the slab
(or chemical step), its Newton iterations, its length and an ETA.

In a terminal this is one line that updates in place (tqdm); in a log file or CI (stdout not
a terminal) it is a plain line every ``EVERY`` slabs, after ``SECONDS`` without one, and at
the end. Only rank 0 prints. The command line shows it; the Python API only when asked
(``gelfem.run(..., progress=True)``). A runner uses three calls::

    bar = progress.bar()
    bar.start(scene.time.end, scene.time.dt_initial)
    for st in slabs:
        bar.update(st.t, st.slab, st.iterations, st.dt, f"min c = {st.min_concentration:.4g} mM")
    bar.close()

The log scale: the fraction is log(1 + t/dt0) / log(1 + end/dt0) with dt0 the first slab's
length, so that slabs that grow geometrically advance it evenly (a linear fraction would sit
at 0 % for most of the wall time).
"""

from __future__ import annotations

import math
import sys
import time
from contextlib import contextmanager

EVERY = 10  # plain lines: one every EVERY slabs ...
SECONDS = 30.0  # ... or after this many seconds without one

_SHOWN = [False]  # whether runs in this process show their progress


@contextmanager
def shown(flag: bool | None):
    """Runs inside show their progress (True), stay quiet (False) or keep the setting (None)."""
    before = _SHOWN[0]
    if flag is not None:
        _SHOWN[0] = bool(flag)
    try:
        yield
    finally:
        _SHOWN[0] = before


def show(flag: bool = True) -> None:
    """Set it for the rest of the process (the command line)."""
    _SHOWN[0] = bool(flag)


def is_shown() -> bool:
    """Whether runs show their progress now (runners also keep their other stdout lines, such
    as the mesh and the equilibrium, to such runs; warnings go to stderr always)."""
    return _SHOWN[0]


def bar(stream=None, step: str = "slab", iterations: str = "Newton"):
    """A progress display for one run: ``Bar`` on rank 0 when progress is shown, else a
    ``Quiet`` one whose calls do nothing. ``step`` and ``iterations`` name what a step and
    its iterations are (a dG slab and Newton; a chemical step and its coupling passes)."""
    return Bar(stream, step, iterations) if _SHOWN[0] and _rank() == 0 else Quiet()


def _rank() -> int:
    mpi = sys.modules.get("mpi4py.MPI")  # a run under mpirun has imported it already
    return mpi.COMM_WORLD.rank if mpi is not None else 0


def log_fraction(t: float, end: float, dt0: float) -> float | None:
    """Share of ``end`` reached at ``t`` on the log scale (None for an open end)."""
    if not math.isfinite(end) or end <= 0:
        return None
    dt0 = min(max(dt0, 1e-300), end)
    return min(max(math.log1p(max(t, 0.0) / dt0) / math.log1p(end / dt0), 0.0), 1.0)


class Quiet:
    def start(self, end: float, dt0: float | None = None) -> None:
        pass

    def update(self, t: float, slab: int, newton: int, dt: float, extra: str = "") -> None:
        pass

    def close(self) -> None:
        pass


class Bar(Quiet):
    """tqdm's bar in a terminal, plain lines elsewhere (see the module docstring)."""

    def __init__(self, stream=None, step: str = "slab", iterations: str = "Newton"):
        self.stream = stream or sys.stdout
        self.step, self.iterations = step, iterations
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.tqdm = None

    def start(self, end: float, dt0: float | None = None) -> None:
        self.end, self.dt0 = end, dt0
        self.wall0 = self.printed = time.perf_counter()
        self.first = None  # the fraction where this run (or its resumed part) started
        if self.tty:
            from tqdm import tqdm

            total = 1.0 if log_fraction(0.0, end, 1.0) is not None else None
            fmt = "{desc} {percentage:3.0f}%|{bar}| ETA {remaining}" if total else None
            self.tqdm = tqdm(total=total, file=self.stream, bar_format=fmt, dynamic_ncols=True, leave=True)

    def _fraction(self, t: float, dt: float) -> float | None:
        if self.dt0 is None:
            self.dt0 = dt
        f = log_fraction(t, self.end, self.dt0)
        if self.first is None and f is not None:
            self.first = log_fraction(t - dt, self.end, self.dt0)
        return f

    def eta(self, f: float | None) -> float | None:
        """Seconds left, from the wall time per unit of fraction so far."""
        if f is None or self.first is None or f <= self.first:
            return None
        return (time.perf_counter() - self.wall0) * (1.0 - f) / (f - self.first)

    def update(self, t: float, slab: int, newton: int, dt: float, extra: str = "") -> None:
        f = self._fraction(t, dt)
        width = "" if self.tqdm is not None else "9"  # plain lines: aligned columns
        rest = f"{self.iterations} {newton}  dt = {dt:{width}.3g} s" + (f"  {extra}" if extra else "")
        if self.tqdm is not None:
            of = f" of {self.end:.3g} s" if f is not None else ""
            self.tqdm.set_description_str(f"t = {t:.4g} s{of}  {self.step} {slab}  {rest}", refresh=False)
            self.tqdm.update((f if f is not None else 1) - (self.tqdm.n if f is not None else 0))
            return
        now = time.perf_counter()
        final = t >= self.end * (1 - 1e-12)
        if slab % EVERY and not final and now - self.printed < SECONDS:
            return
        self.printed = now
        share = "" if f is None else f" ({100 * f:.0f}% of {self.end:g} s, log scale)"
        eta = self.eta(f)
        left = "" if eta is None or final else f"  ETA {_interval(eta)}"
        print(f"  {self.step} {slab:4d}  t = {t:10.4g} s{share}  {rest}{left}", file=self.stream)
        self.stream.flush()

    def close(self) -> None:
        if self.tqdm is not None:
            self.tqdm.close()
            self.tqdm = None


def _interval(seconds: float) -> str:
    from tqdm import tqdm

    return tqdm.format_interval(seconds)
