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


def slab(q: int) -> Slab:
    if q not in _RADAU:
        raise ValueError(f"dG(q): q must be one of {sorted(_RADAU)}, got {q}")
    tau, w = _RADAU[q]
    n = q + 1
    start = np.empty(n)
    deriv = np.empty((n, n))
    for i in range(n):
        others = [tau[m] for m in range(n) if m != i]
        li = np.poly1d(others, r=True) / np.prod([tau[i] - t for t in others]) if others else np.poly1d([1.0])
        start[i] = li(0.0)
        deriv[i] = np.polyder(li)(tau) if others else 0.0
    return Slab(q, tau, w, start, deriv)


def scheme_degree(scheme: str) -> int:
    return {"dG0": 0, "dG1": 1, "dG2": 2}[scheme]
