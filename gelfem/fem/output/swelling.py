"""Outputs of the network-mechanics block, as an output hook (``fem.output.hooks``): swelling ratio
V/V0 and fixed-charge conservation per slab (history columns), x-axis profiles, the figure-7
PNG, the swelling history PNG, and the summary values compared with the statistical theory."""

from __future__ import annotations

import numpy as np
from mpi4py import MPI

from ...theory.donnan import donnan_state
from ...theory.swelling import BathIons, Material, swelling_ratio
from . import probes
from .hooks import Output
from .profiles import AxisProfile, figure7_png, pick_times
from ... import outfile


class Recorder(Output):
    order = 40
    needs_fields = True  # the x-axis profiles sample the nodal fields

    def columns(self, run):
        return ["swelling_ratio", "fixed_charge_change"]

    def start(self, run):
        prob = run.prob
        self.prob, self.out, self.comm = prob, run.out, run.comm
        from ..blocks.network import gel_forms

        self.forms = run.cached("gel_forms_mechanics", lambda: gel_forms(prob, prob.measures().dx))
        self.volume0 = self._integral("volume0")
        self.fixed0 = self._integral("fixed_charge0")
        self.axis = None
        self.d0 = self._displacement().copy()  # the t < 0 equilibrium (double-layer stress)

    def _integral(self, key: str) -> float:
        return probes.integrate(self.forms[key], self.comm)

    def swelling_ratio(self) -> float:
        return self._integral("volume") / self.volume0

    def fixed_charge_change(self) -> float:
        change = abs(self._integral("fixed_charge") - self.fixed0)
        return change / abs(self.fixed0) if self.fixed0 else change  # (0 for an uncharged gel)

    def values(self, run) -> list[float]:
        return [self.swelling_ratio(), self.fixed_charge_change()]

    def snapshot(self, run, writer, t: float) -> None:
        if self.axis is None:
            self.axis = AxisProfile(writer, run.path("profiles.csv"), self.comm)
        self.axis.add(t)

    def checkpoint(self, run) -> dict:
        snaps = self.axis.snapshots if self.axis is not None else []
        out = {f"profile_{i}": arr for i, (_, arr) in enumerate(snaps)}
        out["profile_times"] = np.array([t for t, _ in snaps])
        return out

    def resume(self, run, arrays) -> None:
        """The profiles recorded up to the checkpoint (profiles.csv rewritten)."""
        times = arrays.get("profile_times", np.zeros(0))
        if len(times) == 0:
            return
        self.axis = AxisProfile(run.writer, run.path("profiles.csv"), self.comm)
        self.axis.restore([(float(t), arrays[f"profile_{i}"]) for i, t in enumerate(times)])

    def _displacement(self) -> np.ndarray:
        p = self.prob
        return p.one.values(p.w1, "d", owned=True).reshape(-1, p.nd) * p.data.length

    def _max_norm(self, d) -> float:
        local = float(np.linalg.norm(d, axis=1).max(initial=0.0))
        return self.comm.allreduce(local, op=MPI.MAX)

    def reference(self) -> dict:
        """Statistical theory and the fixed-domain Donnan state for the same bath change."""
        s = self.prob.scene
        mat = Material.from_scene(s)
        ions = BathIons.from_scene(s)
        # gel faces held in x: it swells in the other directions only (not at all in 1D)
        free = s.geometry.dim - (1 if s.mechanics.boundary in ("walls", "clamped") else 0)
        Q = swelling_ratio(mat, s.gel.fixed_charge, ions, dim=free) if free else 1.0
        z, cb = ions.z, ions.final
        T = s.physics.temperature
        fixed = donnan_state(z, cb, s.gel.fixed_charge, temperature=T)
        swollen = donnan_state(z, cb, s.gel.fixed_charge / Q, temperature=T)
        names = [sp.name for sp in s.species]
        return {
            "swelling_ratio": Q,
            "fixed_domain": dict(zip(names, map(float, fixed.c_gel)), fixed=s.gel.fixed_charge),
            "swollen": dict(zip(names, map(float, swollen.c_gel)), fixed=s.gel.fixed_charge / Q),
        }

    def summary(self, run) -> dict:
        q = run.column("swelling_ratio")
        centre = None
        if self.axis is not None and self.axis.snapshots:
            arr = self.axis.snapshots[-1][1]
            centre = float(arr[np.argmin(np.abs(arr[:, 0])), 2])
        centre = self.comm.bcast(centre, root=0)
        # monotone up to the slabs' time error: measured dips of 6.7e-7 of the swelling at
        # tolerance 1e-3, 1.4e-5 at 1e-2 (1D paper gel)
        slack = 0.1 * self.prob.scene.time.tolerance * max(float(np.abs(q - 1).max()), 1e-300)
        return {
            "swelling_ratio": float(q[-1]),
            "swelling_ratio_max": float(max(q)),
            "swelling_monotone": bool(np.all(np.diff(q) >= -slack)),
            "fixed_charge_change": float(run.column("fixed_charge_change").max()),
            "max_displacement": self._max_norm(self._displacement()),
            "initial_max_displacement": self._max_norm(self.d0),
            "max_displacement_change": self._max_norm(self._displacement() - self.d0),
            "gel_center_fixed_charge": centre,
            "statistical": self.reference(),
            "mechanics": {
                "boundary": self.prob.scene.mechanics.boundary,
                "couple_ions": self.prob.scene.mechanics.couple_ions,
                "eigen_pressure": self.prob.scene.mechanics.eigen_pressure,
                "prestretch": self.prob.mech.prestretch,
            },
        }

    def pictures(self, run) -> None:
        if self.comm.rank != 0:
            return
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        s = self.prob.scene
        ref = self.reference()
        if self.axis is not None and self.axis.snapshots:
            names = [sp.name for sp in s.species]
            picks = pick_times(
                self.axis.snapshots, run.column("t [s]"), run.column(f"gel_mean_{names[-1]} [mol/m^3]")
            )
            figure7_png(
                self.axis.snapshots,
                picks,
                names,
                s.geometry.gel[0] / 2,
                ref["fixed_domain"],
                self.out / "profiles.png",
            )
        t, q = run.column("t [s]"), run.column("swelling_ratio")
        fig, ax = plt.subplots(figsize=(5.5, 3.6))
        ax.semilogx(t[1:], q[1:], "o-", ms=3, label="field model")
        ax.axhline(ref["swelling_ratio"], color="k", ls="--", lw=0.8, label="statistical theory")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("V/V0 of the gel")
        ax.legend(fontsize=8)
        fig.tight_layout()
        outfile.savefig(fig, self.out / "swelling.png")
        plt.close(fig)

    def finish(self, run) -> None:
        if self.axis is not None:
            self.axis.close()


class SolventSummary(Output):
    """summary.json of a Darcy solvent: ``solvent`` ("darcy"), the permeability, whether
    V/V0 rose monotonically, and the pressure stabilisation's time (``stabilisation_time``,
    said once at the start)."""

    order = 45

    def start(self, run):
        from ..blocks.solvent import stabilisation_time

        self.t_stab = stabilisation_time(run.prob)
        if self.t_stab > 0 and run.resumed is None:
            run.say(
                f"note: numerics.pressure_stabilisation = {run.scene.numerics.pressure_stabilisation:g} lets "
                f"the solvent in as if {self.t_stab:.3g} s had passed (c h_max^2 / (k M)): the swelling "
                "before a few times that is not accurate; refine the mesh or lower c to shorten it",
            )

    def summary(self, run):
        s = run.prob.scene
        out = {"solvent": "darcy", "permeability": s.gel.permeability, "stabilisation_time": self.t_stab}
        out["mechanics_pore_pressure"] = "Pa, relative to the bath"
        return out


class ElectricTraction(Output):
    """``mechanics.maxwell_stress``: the size of the electric stress on the gel (summary):
    ``electric_traction`` (Pa), eps E^2 / 2 at the gel's surface from the bath's side of
    the Poisson-Boltzmann first integral, R T sum_a (c_a - c_a,bath) at the surface node
    (exact in equilibrium); ``electric_stress_integral`` (Pa m^dim), the integral of eps
    |E|^2 / 2 over the gel's current volume (what the momentum balance carries: in 1D the
    network's stress falls by it locally)."""

    order = 45

    def summary(self, run) -> dict:
        import ufl

        from ...theory.donnan import bath_concentrations
        from ..blocks.base import GEL
        from ..forms import mech

        prob = run.prob
        face = run.at("face")
        lnc = prob.log_concentrations({k: np.asarray(v) for k, v in face.items()})
        cb = bath_concentrations(prob.scene.species, prob.scene.bath.salt)
        excess = float(np.sum(np.exp(lnc) * prob.scales.concentration - np.asarray(cb)))
        U, L = prob.split(prob.w1), prob.data.length
        F = mech.deformation_gradient(U["d"], L, prob.nd)
        e = -ufl.dot(ufl.inv(F).T, L * ufl.grad(U["phi"]))
        dx = prob.measures().dx(GEL)

        def integral():
            from ... import compat

            return compat.form(0.5 * prob.data.ell2 * ufl.inner(e, e) * ufl.det(F) * dx)

        form = run.cached("electric_stress_form", integral)
        return {
            "electric_traction": excess * prob.scales.pressure / prob.scales.concentration,
            "electric_stress_integral": probes.integrate(form, run.comm) * prob.scales.pressure,
        }
