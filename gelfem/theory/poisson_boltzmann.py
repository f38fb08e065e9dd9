"""Poisson-Boltzmann structure of a planar gel/bath interface.

Nondimensional with x in units of the bath Debye length and c in units of the bath ionic
strength I (so that the 1:1 bath reads y'' = sinh y):
    2 y'' = -rho(y),   rho = sum z_a c_a,b exp(-z_a y) / I + z_fix c_fix / I (gel side only)
The first integral through the interface gives the interface (surface) potential in closed form:
    y0 = yD - sum_a (c_a,gel - c_a,bath) / (z_fix c_fix)     (1:1: y0 = yD - tanh(yD/2)).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_bvp

from .donnan import donnan_potential_y


def interface_potential(z, c_bath, fixed_charge: float, z_fixed: int = -1) -> tuple[float, float]:
    """(yD, y0): Donnan and interface potential, both in units of RT/F, relative to the bath."""
    yD = donnan_potential_y(z, c_bath, z_fixed * fixed_charge)
    if fixed_charge == 0.0:
        return 0.0, 0.0
    excess = sum(cb * (np.exp(-zi * yD) - 1.0) for zi, cb in zip(z, c_bath))
    return yD, yD - excess / (z_fixed * fixed_charge)


def space_charge(z, c_bath, fixed_charge: float, y, in_gel, z_fixed: int = -1):
    """Charge density sum z c + z_fix c_fix (mol/m^3) for potentials y (RT/F)."""
    z = np.asarray(z, float)
    cb = np.asarray(c_bath, float)
    y = np.asarray(y, float)
    rho = np.sum((z * cb)[:, None] * np.exp(-np.outer(z, y)), axis=0)
    return rho + np.where(in_gel, z_fixed * fixed_charge, 0.0)


def pb_profile(
    z,
    c_bath,
    fixed_charge: float,
    gel_depth: float = 25.0,
    bath_depth: float = 25.0,
    z_fixed: int = -1,
    n: int = 400,
):
    """Poisson-Boltzmann profile across the interface x = 0 (gel at x < 0), lengths in bath
    Debye lengths. Gel and bath are two sub-intervals joined by continuity of y and y'.
    Returns a dict with x, y, dy (arrays, gel then bath), y0 and the scipy solution."""
    z = np.asarray(z, float)
    cb = np.asarray(c_bath, float)
    strength = 0.5 * float(np.sum(z**2 * cb))
    yD, y0 = interface_potential(z, c_bath, fixed_charge, z_fixed)

    def rho(y, gel):
        return space_charge(z, cb, fixed_charge, y, np.full(np.shape(y), gel), z_fixed) / strength

    def rhs(s, u):  # u = [y_gel, y_gel', y_bath, y_bath'] as functions of s in [0, 1]
        # gel: x = -gel_depth (1 - s); bath: x = bath_depth s;  d/ds = depth d/dx
        return np.vstack(
            [
                gel_depth * u[1],
                -gel_depth * rho(u[0], True) / 2.0,
                bath_depth * u[3],
                -bath_depth * rho(u[2], False) / 2.0,
            ]
        )

    def bc(ua, ub):
        return np.array([ua[0] - yD, ub[2], ub[0] - ua[2], ub[1] - ua[3]])

    s = np.linspace(0.0, 1.0, n)  # uniform in s; solve_bvp refines where needed
    xg, xb = -gel_depth * (1 - s), bath_depth * s
    guess = np.vstack(
        [yD + (y0 - yD) * np.exp(xg), (y0 - yD) * np.exp(xg), y0 * np.exp(-xb), -y0 * np.exp(-xb)]
    )
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=500000)
    if not sol.success:
        raise RuntimeError(f"Poisson-Boltzmann profile: solve_bvp failed ({sol.message})")
    sg = sol.x
    x = np.concatenate([-gel_depth * (1 - sg), bath_depth * sg[1:]])
    y = np.concatenate([sol.y[0], sol.y[2][1:]])
    dy = np.concatenate([sol.y[1], sol.y[3][1:]])
    return {
        "x": x,
        "y": y,
        "dy": dy,
        "y0": float(sol.y[0][-1]),
        "yD": yD,
        "solution": sol,
        "strength": strength,
    }
