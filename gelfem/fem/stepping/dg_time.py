"""Temporal data of the space-time slabs dG(q) (discontinuous in time, numpy only).

On a slab I_n = (t_{n-1}, t_n], tau = (t - t_{n-1})/dt in (0, 1], the unknown is
U(tau) = sum_j U_j l_j(tau) with Lagrange polynomials l_j at the q+1 right Gauss-Radau points
tau_j (tau_q = 1, so U_q is the slab-end value). Time integrals use the same Radau rule
(exact to degree 2q), which makes dG(q) of a linear problem the (2q+1)-order Radau IIA method
at slab ends. The conservative form of the time derivative (integrated by parts in time),
    int_I d_t c(U) v dt + [c]_{n-1} v(t_{n-1}^+)
      = c(U_q) v_q - c_old v(0) - sum_k w_k c(U_k) d_tau l_i(tau_k),
keeps the total amount of every ion exact for any nonlinear c(U) (log variables included).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

_RADAU = {
    0: (np.array([1.0]), np.array([1.0])),
    1: (np.array([1.0 / 3.0, 1.0]), np.array([0.75, 0.25])),
    2: (
        np.array([(4 - np.sqrt(6)) / 10, (4 + np.sqrt(6)) / 10, 1.0]),
        np.array([(16 - np.sqrt(6)) / 36, (16 + np.sqrt(6)) / 36, 1.0 / 9.0]),
    ),
}


@dataclass(frozen=True)
class Slab:
    q: int
    nodes: np.ndarray  # tau_j, j = 0..q
    weights: np.ndarray  # Radau weights w_j (sum 1)
    start_values: np.ndarray  # l_i(0)
    derivative: np.ndarray  # derivative[i, k] = l_i'(tau_k)

    @property
    def copies(self) -> int:
        return self.q + 1


def _lagrange(tau: np.ndarray) -> list[np.poly1d]:
    """The Lagrange polynomials l_i of the nodes tau (l_i(tau_j) = delta_ij)."""
    basis = []
    for i in range(len(tau)):
        others = [t for m, t in enumerate(tau) if m != i]
        basis.append(
            np.poly1d(others, r=True) / np.prod([tau[i] - t for t in others]) if others else np.poly1d([1.0])
        )
    return basis


def slab(q: int) -> Slab:
    if q not in _RADAU:
        raise ValueError(f"dG(q): q must be one of {sorted(_RADAU)}, got {q}")
    tau, w = _RADAU[q]
    basis = _lagrange(tau)
    start = np.array([li(0.0) for li in basis])
    deriv = np.array([np.polyder(li)(tau) if q else np.zeros(1) for li in basis])
    return Slab(q, tau, w, start, deriv)


def scheme_degree(scheme: str) -> int:
    return {"dG0": 0, "dG1": 1, "dG2": 2}[scheme]


def extrapolation(sl: Slab, ratio: float) -> np.ndarray:
    """E[j, i] = l_i(1 + ratio tau_j): the last slab's polynomial continued to the next slab's
    nodes, ``ratio`` = next length / last length (Newton's first guess: a predictor). Kept per
    (nodes, ratio): the slab lengths take few ratios, and building the polynomials cost ~1 ms a
    slab (read-only array)."""
    return _extrapolation(tuple(float(t) for t in sl.nodes), float(ratio))


@functools.lru_cache(maxsize=256)
def _extrapolation(nodes: tuple, ratio: float) -> np.ndarray:
    tau = np.array(nodes)
    E = np.array([li(1.0 + ratio * tau) for li in _lagrange(tau)]).T
    E.setflags(write=False)
    return E


def next_length(
    step: float, jump: float, tol: float, order: int, dt0: float, dt_max: float, factor: float
) -> float:
    """The next slab length: the ideal step (tol / jump)^(1/order), at most ``factor`` times
    the last and dt_max, rounded down to dt0 factor^k (equal lengths reuse an LU
    factorisation; a larger factor means fewer lengths, so fewer factorisations, at the price
    of slabs up to ``factor`` times shorter than ideal)."""
    ideal = min(step * (tol / max(jump, 1e-300)) ** (1.0 / order), factor * step, dt_max)
    k = math.floor(math.log2(max(ideal, dt0) / dt0) / math.log2(factor) + 1e-9)
    return min(dt0 * factor**k, dt_max)
