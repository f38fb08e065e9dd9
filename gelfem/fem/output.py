"""Output hooks: XDMF time series (ParaView), history.csv, pictures. Rank 0 writes text."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from dolfinx import fem
from dolfinx.io import XDMFFile

from .. import compat
from ..units import FARADAY


class FieldWriter:
    """Per-species concentrations (mol/m^3), potential (V) and charge density (C/m^3) as
    collapsed P1 functions in one XDMF file."""

    def __init__(self, prob, path: Path):
        self.prob = prob
        mesh = prob.smesh.mesh
        self.path = Path(path).resolve()
        cell = compat.cell_name(mesh)
        self.V = compat.function_space(mesh, compat.element("Lagrange", cell, 1))
        self.funcs = []
        for sp in prob.scene.species:
            f = fem.Function(self.V)
            f.name = f"c_{sp.name} [mol/m^3]"
            self.funcs.append(f)
        self.psi = fem.Function(self.V)
        self.psi.name = "psi [V]"
        self.rho = fem.Function(self.V)
        self.rho.name = "charge density [C/m^3]"
        self.file = XDMFFile(mesh.comm, str(self.path), "w")
        self.file.write_mesh(mesh)
        # map P1 output nodes to the solution's nodes (same mesh, P1 or P2 solution)
        self._sub = [compat.sub_space_collapse(prob.W1.sub(k)) for k in range(prob.nf)]

    def _nodal(self, k):
        Vk, dofs = self._sub[k]
        fk = fem.Function(Vk)
        fk.x.array[:] = self.prob.w1.x.array[dofs]
        if Vk.element.space_dimension != self.V.element.space_dimension:
            g = fem.Function(self.V)
            g.interpolate(fk)
            return g.x.array
        return fk.x.array

    def write(self, t: float) -> None:
        prob = self.prob
        sc = prob.scales
        rho = np.zeros_like(self.psi.x.array)
        for a, f in enumerate(self.funcs):
            v = self._nodal(a)
            f.x.array[:] = (np.exp(v) if prob.data.variable == "log" else v) * sc.concentration
            rho += prob.data.z[a] * f.x.array
        self.psi.x.array[:] = self._nodal(prob.ns) * sc.potential
        # fixed charge: nodal value from gel membership (the DG0 field is discontinuous)
        self.rho.x.array[:] = FARADAY * rho
        for f in (*self.funcs, self.psi, self.rho):
            self.file.write_function(f, t)

    def close(self) -> None:
        self.file.close()


class History:
    """history.csv: one row per slab (rank 0 writes; flushed each row so a stopped run leaves
    a readable file)."""

    def __init__(self, path: Path, names, comm):
        self.rank0 = comm.rank == 0
        self.names = list(names)
        if self.rank0:
            self.fh = open(path, "w", newline="")
            self.w = csv.writer(self.fh)
            self.w.writerow(["t [s]", "dt [s]", "newton_iterations"]
                            + [f"gel_mean_{n} [mol/m^3]" for n in self.names]
                            + [f"gel_centre_{n} [mol/m^3]" for n in self.names]
                            + ["gel_centre_psi [V]", "min_concentration [mol/m^3]"])
        self.rows = []

    def add(self, t, dt, its, mean, centre, psi_c, cmin) -> None:
        row = [t, dt, its, *mean, *centre, psi_c, cmin]
        self.rows.append(row)
        if self.rank0:
            self.w.writerow([f"{v:.10g}" if isinstance(v, float) else v for v in row])
            self.fh.flush()

    def close(self) -> None:
        if self.rank0:
            self.fh.close()
