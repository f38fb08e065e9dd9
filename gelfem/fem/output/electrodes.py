"""History and summary of the electrodes (``blocks.electrodes``): per electrode its current
density (A/m^2, the mean over its face), its current (A in 3D; per unit depth, A/m, in 2D;
per unit area, A/m^2, in 1D), its potential (V) and the charge passed into the cell since
t = 0 (C; C/m in 2D; C/m^2 in 1D).

Blocking electrode: the charge on it is the consistent (reaction) flux of Poisson's equation
at its nodes, Q = F c_ref L^d [ell^2 (Grad phi~, Grad w~) - (rho~, w~)] with w~ = 1 at the
electrode's nodes and 0 elsewhere (= the integral of eps d psi/dn over the face); its current
is the slab's mean, (Q_n - Q_(n-1)) / dt. Reversible electrode: the current is the
programme's i(t), the charge its exact time integral, the potential the face's mean. The
summary adds the net charge in the domain (mobile ions and the fixed charge), which Gauss's
law balances against the charges on the boundary.
"""

from __future__ import annotations

import numpy as np

from ...drive import Output
from ...units import FARADAY


class ElectrodeHistory(Output):
    """``field``: the potential at the electrodes (the bath's, "phi_bath", on the stagnant
    electroneutral rung, whose electrodes are reversible: no Poisson charge forms)."""

    order = 40

    def __init__(self, field: str = "phi") -> None:
        self.field = field

    def _setup(self, run):
        from dolfinx import fem

        from ... import compat
        from ...electrodes import label
        from ..blocks.electrodes import electrode_measure
        from ..forms import npp

        prob = run.prob
        self.prob, self.comm = prob, run.comm
        ds = electrode_measure(prob)
        m = prob.measures()
        U = prob.one.split(prob.w1)
        V, _ = compat.sub_space_collapse(prob.one.sub(self.field))
        self.electrodes = prob.scene.electrodes
        self.labels = [label(e, k) for k, e in enumerate(self.electrodes)]
        self.area = [self._integrate(compat.form(1.0 * ds(k + 1))) for k in range(len(self.electrodes))]
        self.phi_mean = [compat.form(U[self.field] * ds(k + 1)) for k in range(len(self.electrodes))]
        self.charge_forms = []
        for e in self.electrodes:
            if e.kind != "blocking":
                self.charge_forms.append(None)
                continue
            w = fem.Function(V)
            w.x.array[prob.face_dofs(V, e.boundary)] = 1.0
            w.x.scatter_forward()
            cs = prob.concentrations(U)
            form = npp.poisson(U["phi"], cs, prob.fixed, w, prob.data, m.dx, m.dxl, pb=prob.pullback(U))
            self.charge_forms.append(compat.form(m.scale * form))
        rho = npp.charge(prob.concentrations(U), prob.fixed, prob.data, prob.pullback(U))
        self.rho_form = compat.form(m.scale * rho * m.dxl)
        sc = prob.scales
        self.coulomb = FARADAY * sc.concentration * sc.length**prob.data.dim  # C per nondim charge

    def _integrate(self, form) -> float:
        from dolfinx import fem
        from mpi4py import MPI

        return self.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    def _charge(self, k: int) -> float:
        if self.charge_forms[k] is None:
            return 0.0
        return self.coulomb * self._integrate(self.charge_forms[k])

    def start(self, run):
        self._setup(run)
        self.q0 = [self._charge(k) for k in range(len(self.electrodes))]
        self.q_last = list(self.q0)
        self.t_last = 0.0
        self.rows = self._now(run.t)

    def _now(self, t: float) -> list[tuple]:
        """(current density, current, potential, charge passed) of every electrode at t."""
        from ...waveforms import waveform_of

        out = []
        for k, e in enumerate(self.electrodes):
            w, area = waveform_of(e), self.area[k]
            if e.kind == "blocking":
                q = self._charge(k)
                dt = t - self.t_last
                current = (q - self.q_last[k]) / dt if dt > 0 else 0.0
                out.append((current / area, current, w.value(t), q - self.q0[k]))
                self.q_last[k] = q
            else:
                psi = self._integrate(self.phi_mean[k]) / area * self.prob.scales.potential
                i = w.value(t)
                out.append((i, i * area, psi, w.integral(0.0, t) * area))
        self.t_last = t
        return out

    def columns(self, run):
        units = {1: ("A/m^2", "C/m^2"), 2: ("A/m", "C/m"), 3: ("A", "C")}[run.prob.data.dim]
        cols = []
        for name in self.labels:
            cols += [
                f"{name}_current_density [A/m^2]",
                f"{name}_current [{units[0]}]",
                f"{name}_potential [V]",
                f"{name}_charge [{units[1]}]",
            ]
        return cols

    def slab(self, run, st):
        self.rows = self._now(st.t)

    def values(self, run):
        return [v for row in self.rows for v in row]

    def summary(self, run):
        keys = ("current_density", "current", "potential", "charge")
        out = {
            name: dict(zip(keys, row), boundary=e.boundary, kind=e.kind)
            for name, e, row in zip(self.labels, self.electrodes, self.rows)
        }
        return {"electrodes": out, "domain_charge": self.coulomb * self._integrate(self.rho_form)}

    def checkpoint(self, run):
        return {"electrode_charges": np.array([self.q0, self.q_last]), "electrode_t": np.array([self.t_last])}

    def resume(self, run, arrays):
        if "electrode_charges" in arrays:
            self.q0, self.q_last = (list(r) for r in arrays["electrode_charges"])
            self.t_last = float(arrays["electrode_t"][0])
