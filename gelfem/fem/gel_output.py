"""Output of the gel-only levels: nodal fields in XDMF (and one-grid VTK for the deforming gel),
history.csv with the chemo-electric level's columns, a history picture. Rank 0 writes text."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from dolfinx import fem
from dolfinx.io import VTKFile, XDMFFile

from .. import compat, outfile
from ..units import FARADAY
from . import electroneutral as en
from .output import SLAB_COLUMNS


def history_header(names, extra=()) -> list[str]:
    return (
        list(SLAB_COLUMNS)
        + [f"gel_mean_{n} [mol/m^3]" for n in names]
        + [f"gel_centre_{n} [mol/m^3]" for n in names]
        + ["gel_centre_psi [V]", "min_concentration [mol/m^3]"]
        + list(extra)
    )


class History:
    def __init__(self, path: Path | None, header, comm):
        self.header, self.rows = list(header), []
        self.log = outfile.CsvLog(path, self.header, comm)

    def add(self, row) -> None:
        self.rows.append(list(row))
        self.log.add(row)

    def column(self, name: str) -> np.ndarray:
        k = self.header.index(name)
        return np.array([r[k] for r in self.rows], dtype=float)

    def close(self) -> None:
        self.log.close()


class GelFields:
    """c per species (mol/m^3), psi (V), charge density (C/m^3); for the porous medium also
    the displacement (m, "Warp By Vector"), the pore pressure relative to the bath (Pa) and
    the fixed charge c_A0/J (mol/m^3), as P1 functions."""

    def __init__(self, prob, path: Path, pressure=None, append: bool = False, pvd_name: str | None = None):
        mesh = prob.smesh.mesh
        cell = compat.cell_name(mesh)
        self.prob, self.pressure_of = prob, pressure
        self.V = compat.function_space(mesh, compat.element("Lagrange", cell, 1))
        self._sub = [compat.sub_space_collapse(compat.sub(prob.W1, k)) for k in range(prob.nf)]
        self.c = [self._function(f"c_{sp.name} [mol/m^3]") for sp in prob.scene.species]
        self.psi = self._function("psi [V]")
        self.rho = self._function("charge density [C/m^3]")
        self.fields = [*self.c, self.psi, self.rho]
        self.u = None
        if prob.mech is not None:
            self.u = fem.Function(
                compat.function_space(mesh, compat.element("Lagrange", cell, 1, (prob.nd,)))
            )
            self.u.name = "displacement [m]"
            self.p = self._function("pressure [Pa]")
            self.c_fix = self._function("c_A [mol/m^3]")
            self.fields += [self.u, self.p, self.c_fix]
        self.path = Path(path).resolve()
        # append (--resume): the series goes on; times the stopped run had written after its
        # checkpoint are not written again (HDF5 refuses a second dataset at one time)
        append = append and self.path.is_file()
        self.t_done = -np.inf
        self.broken = False  # a write failed (on every rank alike): no more writes
        if append:
            from .output import series_time

            self.t_done = series_time(self.path, mesh.comm)
        with self._writing(self.path):
            self.file = XDMFFile(mesh.comm, str(self.path), "a" if append else "w")
        if not append:
            with self._writing(self.path):
                self.file.write_mesh(mesh)
        self.pvd_path = self.path.with_name(pvd_name or self.path.stem + ".pvd")
        self.pvd = None
        if self.u:
            with self._writing(self.pvd_path):
                self.pvd = VTKFile(mesh.comm, str(self.pvd_path), "w")
        self._count = 0

    def _writing(self, path):
        from .output import guarded

        return guarded(self, path, self.prob.smesh.mesh.comm)

    def _function(self, name):
        f = fem.Function(self.V)
        f.name = name
        return f

    def _nodal(self, k) -> np.ndarray:
        Vk, dofs = self._sub[k]
        fk = fem.Function(Vk)
        fk.x.array[:] = self.prob.w1.x.array[dofs]
        g = fem.Function(self.V)
        g.interpolate(fk)
        return g.x.array

    def write(self, t: float) -> None:
        if t <= self.t_done or self.broken:
            return
        p, sc = self.prob, self.prob.scales
        ix = p.index
        phi = self._nodal(ix["phi"])
        rho = np.zeros_like(phi)
        for sp, f in zip(p.scene.species, self.c):
            f.x.array[:] = np.exp(self._nodal(ix[f"mu_{sp.name}"]) - sp.z * phi) * sc.concentration
            rho += sp.z * f.x.array
        self.psi.x.array[:] = phi * sc.potential
        fixed = p.scene.gel.fixed_charge
        if self.u is not None:
            arr = self.u.x.array.reshape(-1, p.nd)
            for i in range(p.nd):
                arr[:, i] = self._nodal(ix[f"d{i}"]) * p.data.length
            # the electroneutrality row holds at the nodes: sum z c there is c_A0/J
            self.c_fix.x.array[:] = rho
            fixed = self.c_fix.x.array
            self.p.x.array[:] = self.pressure_of(self)
        self.rho.x.array[:] = FARADAY * (rho - fixed)
        for f in self.fields:  # one collective HDF5 write at a time, each agreed
            with self._writing(self.path):
                self.file.write_function(f, t)
        if self.pvd is not None:
            with self._writing(self.pvd_path):
                compat.write_vtk_functions(
                    self.pvd, self.fields, t, self.pvd_path.with_suffix(""), self._count
                )
            self._count += 1
        # close and reopen (append): HDF5 data and XML complete on disk after every output
        # step, so a killed run leaves readable fields
        from .output import reopen

        self.file = reopen(self.file, self.path, self.prob.smesh.mesh.comm, self._writing)

    def close(self) -> None:
        from .output import close_series

        close_series(self, (self.file, self.pvd))


def pore_pressure(fields: GelFields) -> np.ndarray:
    """Nodal pore pressure (Pa, relative to the bath): p_ref (m + sum (c~ - c~_bath)), or
    p_ref m + the prescribed osmotic pressure when the ions are decoupled."""
    p, md = fields.prob, fields.prob.mech
    m = fields._nodal(p.index["m"])
    if md.couple_ions:
        excess = sum(
            f.x.array / p.scales.concentration - float(cb.value) for f, cb in zip(fields.c, p.bath_c)
        )
        return (m + excess) * md.p_ref
    return (m + float(md.eigen_pressure.value)) * md.p_ref


def history_png(history: History, names, path, swelling: bool) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.maximum(history.column("t [s]"), 1e-4)
    fig, axes = plt.subplots(1, 2 if swelling else 1, figsize=(11 if swelling else 6, 4))
    ax = axes[0] if swelling else axes
    for n in names:
        ax.plot(t, history.column(f"gel_centre_{n} [mol/m^3]"), "o-", ms=3, label=f"{n} gel centre")
        ax.plot(t, history.column(f"gel_mean_{n} [mol/m^3]"), "--", label=f"{n} gel mean")
    ax.set_xscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("concentration [mM]")
    ax.legend(fontsize=8)
    if swelling:
        axes[1].semilogx(t, history.column("swelling_ratio"), "o-", ms=3)
        axes[1].set_xlabel("t [s]")
        axes[1].set_ylabel("V/V0 of the gel")
    fig.tight_layout()
    outfile.savefig(fig, path)
    plt.close(fig)


def centre_values(prob, probe) -> tuple[np.ndarray, float]:
    """(c per species in mol/m^3, psi in V) at a NodeProbe of prob.W1."""
    v = probe.values(prob.w1, prob.nf)
    c = np.exp(en.log_concentrations(prob, v[None, :])[0]) * prob.scales.concentration
    return c, float(v[prob.index["phi"]] * prob.scales.potential)


def final_fields_png(prob, path) -> None:
    """Final concentrations and potential on the nodes (reference configuration): lines in 1D,
    the z = 0 plane in 2D/3D. Rank 0 draws."""
    comm = prob.smesh.mesh.comm
    n_own = prob.W1.dofmap.index_map.size_local
    x = prob.W1.tabulate_dof_coordinates()[:n_own]
    arr = prob.w1.x.array.reshape(-1, prob.nf)[:n_own]
    c = np.exp(en.log_concentrations(prob, arr)) * prob.scales.concentration
    vals = np.column_stack([c, arr[:, prob.index["phi"]] * prob.scales.potential * 1e3])
    xs, vs = comm.gather(x, root=0), comm.gather(vals, root=0)
    if comm.rank != 0:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, v = np.concatenate(xs), np.concatenate(vs)
    names = [f"c {sp.name} [mM]" for sp in prob.scene.species] + ["psi [mV]"]
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6))
    if prob.scene.geometry.dim == 1:
        order = np.argsort(x[:, 0])
        for ax, k, name in zip(axes, range(len(names)), names):
            ax.plot(x[order, 0] * 1e3, v[order, k], lw=1.5)
            ax.set_xlabel("x [mm]")
            ax.set_title(name)
    else:
        plane = np.abs(x[:, 2]) < 1e-12 * max(np.abs(x).max(), 1e-300)
        for ax, k, name in zip(axes, range(len(names)), names):
            tc = ax.tricontourf(x[plane, 0] * 1e3, x[plane, 1] * 1e3, v[plane, k], 20)
            fig.colorbar(tc, ax=ax)
            ax.set_aspect("equal")
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
            ax.set_title(name)
    fig.suptitle(f"{prob.scene.model}: final state (gel only, reference configuration)")
    fig.tight_layout()
    outfile.savefig(fig, path)
    plt.close(fig)
