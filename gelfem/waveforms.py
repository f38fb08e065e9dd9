"""Waveforms of an electrode's programme (``[[electrodes]]``): the value at a time, its time
integral, and where a slab must end (numpy only; no dolfinx).

Every waveform is ``offset`` before its ``start`` (a table: its first value) and then

    step    offset + amplitude                              t > start
    ramp    offset + amplitude min(1, (t - start)/ramp_time)
    sine    offset + amplitude sin(2 pi frequency (t - start))
    table   linear between the points (t_k, v_k), constant beyond them

A step takes its new value just after ``start``: the slab that ends at ``start`` sees the old
value at every temporal node, the next one the new value (the step is not smeared over a
slab). Breakpoints are the times a slab must end at (the step, the ramp's two corners, the
table's points); after a step the slab length starts again from ``time.dt_initial``. A sine
limits the slab length to ``1 / (SLABS_PER_PERIOD frequency)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SLABS_PER_PERIOD = 20  # a sine's period is resolved by at least this many slabs
WAVEFORMS = ("step", "ramp", "sine", "table")


@dataclass(frozen=True)
class Breakpoint:
    t: float  # s, a slab ends here
    restart: bool  # True: the value jumps here (the next slab starts at time.dt_initial)


@dataclass(frozen=True)
class Waveform:
    kind: str = "step"  # one of WAVEFORMS
    amplitude: float = 0.0
    offset: float = 0.0
    start: float = 0.0  # s
    ramp_time: float = 0.0  # s (ramp)
    frequency: float = 0.0  # Hz (sine)
    table: tuple[tuple[float, float], ...] = ()  # (t s, value), t increasing (table)

    def before(self) -> float:
        """The value before the programme starts (the equilibrium's at t < 0)."""
        return self.table[0][1] if self.kind == "table" else self.offset

    def value(self, t: float) -> float:
        if self.kind == "table":
            ts, vs = zip(*self.table)
            return float(np.interp(t, ts, vs))
        if t <= self.start:
            return self.offset
        s = t - self.start
        if self.kind == "step":
            return self.offset + self.amplitude
        if self.kind == "ramp":
            return self.offset + self.amplitude * min(1.0, s / self.ramp_time)
        return self.offset + self.amplitude * math.sin(2 * math.pi * self.frequency * s)

    def _primitive(self, t: float) -> float:
        """int_start^t (value - offset) dt' (0 for t <= start); step, ramp, sine."""
        s = max(t - self.start, 0.0)
        if self.kind == "step":
            return self.amplitude * s
        if self.kind == "ramp":
            T = self.ramp_time
            return self.amplitude * (s * s / (2 * T) if s <= T else s - T / 2)
        w = 2 * math.pi * self.frequency
        return self.amplitude * (1.0 - math.cos(w * s)) / w

    def integral(self, t0: float, t1: float) -> float:
        """int_t0^t1 value dt (exact)."""
        if self.kind != "table":
            return self.offset * (t1 - t0) + self._primitive(t1) - self._primitive(t0)
        inner = [t for t, _ in self.table if t0 < t < t1]
        ts = np.array([t0, *inner, t1])
        vs = np.array([self.value(t) for t in ts])
        return float(np.sum(0.5 * (vs[1:] + vs[:-1]) * np.diff(ts)))

    def breakpoints(self) -> tuple[Breakpoint, ...]:
        if self.kind == "step":
            return (Breakpoint(self.start, True),)
        if self.kind == "ramp":
            return (Breakpoint(self.start, False), Breakpoint(self.start + self.ramp_time, False))
        if self.kind == "sine":
            return (Breakpoint(self.start, False),)
        return tuple(Breakpoint(t, False) for t, _ in self.table)

    def longest_slab(self) -> float:
        """s: the longest slab that resolves the waveform (inf: any)."""
        if self.kind == "sine" and self.amplitude != 0.0:
            return 1.0 / (SLABS_PER_PERIOD * self.frequency)
        return math.inf


def waveform_of(electrode) -> Waveform:
    """The waveform of a scene's electrode (``scene_spec.Electrode``)."""
    e = electrode
    return Waveform(
        e.waveform, e.amplitude, e.offset, e.start, e.ramp_time or 0.0, e.frequency or 0.0, tuple(e.table)
    )
