"""A strip's bending (``geometry.shape = "strip"``), an output of the network-mechanics block:
history columns and summary values of its tip deflection and curvature.

The strip lies along x (length L, from the clamp at x = -L/2 to its free end x = +L/2), its
thickness h along y, its mid-plane y = 0 (reference coordinates). With d_y the displacement
normal to that plane:
- ``tip_deflection`` (m): d_y at the free end's mid-thickness (x = L/2, y = 0), from a
  least-squares line d_y = a + b y through the free end's nodes, evaluated at y = 0;
- ``curvature`` (1/m): the mid-line's w''(x), from the least-squares fit
  d_y = a + b x + (kappa/2) x^2 + c y + e x y + f y^2 over the gel's nodes of the half of
  the strip away from the clamp (Saint-Venant: a few thicknesses from the clamp the strip
  bends as a free beam; the y terms take the faces' different thickening); positive when
  the strip curves towards +y (its mid-line concave towards +y);
- ``mean_curvature`` (1/m): 2 w_tip / L^2, the uniform curvature of a clamped cantilever
  with that tip deflection.
Small slopes: w' << 1 (the linear theory's regime; no correction for large rotation).
"""

from __future__ import annotations

import numpy as np

from ...drive import Output

COLUMNS = ("tip_deflection [m]", "curvature [1/m]", "mean_curvature [1/m]")
KEYS = ("tip_deflection", "curvature", "mean_curvature")


def shape_outputs(prob) -> tuple:
    """The outputs of the gel's shape: a strip's bending, none for the others."""
    return (StripBending(),) if prob.scene.geometry.shape == "strip" else ()


def bending(x: np.ndarray, d: np.ndarray, length: float, thickness: float) -> tuple[float, float, float]:
    """(tip deflection, fitted curvature, 2 w_tip / L^2) of the gel nodes at reference
    coordinates ``x`` (n, 2) with displacements ``d`` (n, 2)."""
    tol = 1e-6 * thickness
    end = np.abs(x[:, 0] - length / 2) < tol
    a = np.polyfit(x[end, 1], d[end, 1], 1) if end.sum() > 1 else [0.0, d[end, 1].mean()]
    tip = float(a[-1])
    far = x[:, 0] >= -tol
    X, Y = x[far, 0], x[far, 1]
    basis = np.column_stack([np.ones_like(X), X, X**2 / 2, Y, X * Y, Y**2])
    coef = np.linalg.lstsq(basis, d[far, 1], rcond=None)[0]
    return tip, float(coef[2]), 2.0 * tip / length**2


class StripBending(Output):
    order = 45

    def columns(self, run):
        return list(COLUMNS)

    def start(self, run):
        from ..blocks.network import gel_extents

        prob = run.prob
        self.prob, self.comm = prob, run.comm
        self.length, self.thickness = gel_extents(prob.scene.geometry)[:2]
        x = prob.one.coordinates("d")[: prob.one.owned_nodes("d"), :2]
        half = np.array([self.length, self.thickness]) / 2 * (1 + 1e-9)
        self.mine = np.flatnonzero(np.all(np.abs(x) <= half, axis=1))  # the gel's owned nodes
        self.x = np.concatenate(self.comm.allgather(x[self.mine]))
        self.extreme = 0.0

    def now(self) -> tuple[float, float, float]:
        p = self.prob
        d = p.one.values(p.w1, "d", owned=True).reshape(-1, p.nd)[self.mine, :2] * p.data.length
        return bending(self.x, np.concatenate(self.comm.allgather(d)), self.length, self.thickness)

    def values(self, run):
        row = self.now()
        if abs(row[0]) > abs(self.extreme):
            self.extreme = row[0]
        return list(row)

    def summary(self, run):
        out = dict(zip(KEYS, self.now()))
        out["largest_tip_deflection"] = self.extreme
        return {"strip": out}
