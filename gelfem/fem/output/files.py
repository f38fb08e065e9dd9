"""Output files: XDMF time series (ParaView) of the nodal fields, history.csv. Rank 0 writes
text. The hooks that use them are in ``fem.outputs``."""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from dolfinx import fem
from dolfinx.io import VTKFile, XDMFFile

from ... import compat
from ...units import FARADAY


@dataclass(frozen=True)
class NodalField:
    """One output field of a block: its name (with the unit), its value shape (() or
    (dim,)) and how its P1 nodal values follow from the state (``values(writer)``)."""

    name: str
    values: Callable
    shape: tuple[int, ...] = ()


def concentration_fields(prob) -> tuple:
    """c per species (mol/m^3), from the transport block's variables."""
    return tuple(
        NodalField(f"c_{sp.name} [mol/m^3]", lambda w, a=a: w.concentrations()[a])
        for a, sp in enumerate(prob.scene.species)
    )


def potential_fields(prob) -> tuple:
    """psi (V) and the net charge density F (sum z c + z_fix c_A) (C/m^3)."""

    def charge(w):
        rho = sum(z * c for z, c in zip(w.prob.data.z, w.concentrations()))
        return FARADAY * (rho + w.prob.data.z_fixed * w.fixed_charge() * w.prob.scales.concentration)

    return (
        NodalField("psi [V]", lambda w: w.nodal("phi") * w.prob.scales.potential),
        NodalField("charge density [C/m^3]", charge),
    )


def deformation_fields(prob) -> tuple:
    """The displacement (m, for ParaView's "Warp By Vector") and the fixed charge c_A =
    c_A0/J (mol/m^3, nodal: the moles of a node's gel share over its deformed volume)."""

    def displacement(w):
        return np.column_stack([w.nodal("d", i) for i in range(w.prob.nd)]) * w.prob.data.length

    return (
        NodalField("displacement [m]", displacement, (prob.nd,)),
        NodalField("c_A [mol/m^3]", lambda w: w.fixed_charge() * w.prob.scales.concentration),
    )


def solvent_fields(prob) -> tuple:
    """The solvent's chemical potential mu_w - mu_w,bath (Pa) and the pore pressure relative
    to the bath, p - p_bath = mu_w - mu_w,bath + the osmotic pressure (Pa)."""
    network = prob.level.block("mechanics")

    def pressure(w):
        p = w.prob
        md = p.mech
        if md.couple_ions:
            excess = sum(
                c / p.scales.concentration - float(cb.value) for c, cb in zip(w.concentrations(), md.bath)
            )
        else:
            excess = float(md.eigen_pressure.value)
        return (w.nodal("m") + excess) * md.p_ref

    fields = [NodalField("solvent potential [Pa]", lambda w: w.nodal("m") * w.prob.scales.pressure)]
    if network is not None:
        fields.append(NodalField("pressure [Pa]", pressure))
    return tuple(fields)


class FieldWriter:
    """The blocks' nodal fields (``Block.field_outputs``: concentrations, potential, charge
    density, displacement, c_A, solvent) as P1 functions in one XDMF file, and on a
    deforming level also in a .pvd (one grid per time, for "Warp By Vector" coloured by any
    field). ``path = None`` computes the nodal fields (``update``) without writing."""

    def __init__(self, prob, path: Path | None, append: bool = False, pvd_name: str | None = None):
        self.prob = prob
        mesh = prob.smesh.mesh
        cell = compat.cell_name(mesh)
        self.V = compat.function_space(mesh, compat.element("Lagrange", cell, 1))
        self.outputs = [f for b in prob.level.blocks for f in b.field_outputs(prob)]
        self.functions = []
        for out in self.outputs:
            V = (
                self.V
                if not out.shape
                else compat.function_space(mesh, compat.element("Lagrange", cell, 1, out.shape))
            )
            f = fem.Function(V)
            f.name = out.name
            self.functions.append(f)
        self._sub = {}
        self._cache: dict = {}
        self._fix_forms = _fixed_charge_forms(prob, self.V)
        self.path = None if path is None else Path(path).resolve()
        self.file = self.pvd = None
        self._pvd_count = 0
        self.t_done = -np.inf
        if self.path is not None:
            self._open(mesh, append, pvd_name)

    def _open(self, mesh, append: bool, pvd_name: str | None) -> None:
        # append: a resumed run continues the series (mesh already written); times the
        # killed run had already written after its checkpoint are not written again
        append = append and self.path.is_file()
        if append:
            self.t_done = series_time(self.path, mesh.comm)
        self.file = XDMFFile(mesh.comm, str(self.path), "a" if append else "w")
        if not append:
            self.file.write_mesh(mesh)
        if self.prob.level.is_deforming:
            # dolfinx's XDMF puts every function in its own grid (a ParaView block), so
            # "Warp By Vector" there cannot colour by a concentration: the .pvd has all
            # fields on one grid per time (a resumed run starts a second .pvd series)
            self.pvd_path = self.path.with_name(pvd_name or self.path.stem + ".pvd")
            self.pvd = VTKFile(mesh.comm, str(self.pvd_path), "w")

    def function(self, name: str):
        """The output function called ``name`` (e.g. "displacement [m]"), or None."""
        return next((f for f in self.functions if f.name == name), None)

    def nodal(self, name: str, i: int = 0) -> np.ndarray:
        """P1 nodal values of component ``i`` of the state's field ``name``."""
        key = (name, i)
        if key not in self._cache:
            if key not in self._sub:
                self._sub[key] = compat.sub_space_collapse(
                    self.prob.one.sub(name, 0, i if self.prob.layout.is_vector(name) else None)
                )
            Vk, dofs = self._sub[key]
            fk = fem.Function(Vk)
            fk.x.array[:] = self.prob.w1.x.array[dofs]
            if Vk.element.space_dimension != self.V.element.space_dimension:
                g = fem.Function(self.V)
                g.interpolate(fk)
                self._cache[key] = g.x.array
            else:
                self._cache[key] = fk.x.array
        return self._cache[key]

    def concentrations(self) -> list:
        """P1 nodal c per species (mol/m^3)."""
        if "c" not in self._cache:
            values = {n: self.nodal(n) for n in self.prob.layout.names if not self.prob.layout.is_vector(n)}
            lnc = self.prob.log_concentrations(values)
            self._cache["c"] = list(np.exp(lnc).T * self.prob.scales.concentration)
        return self._cache["c"]

    def fixed_charge(self) -> np.ndarray:
        """Nodal c_A / c_ref (c_A0/J on a deforming gel, 0 in the bath)."""
        if "fix" not in self._cache:
            self._cache["fix"] = _nodal_ratio(*self._fix_forms)
        return self._cache["fix"]

    def update(self) -> None:
        self._cache = {}
        for out, f in zip(self.outputs, self.functions):
            vals = out.values(self)
            if out.shape:
                f.x.array.reshape(-1, out.shape[0])[:] = vals
            else:
                f.x.array[:] = vals

    def write(self, t: float) -> None:
        self.update()
        if self.file is not None and t > self.t_done:
            for f in self.functions:
                self.file.write_function(f, t)
            if self.pvd is not None:
                compat.write_vtk_functions(
                    self.pvd, self.functions, t, self.pvd_path.with_suffix(""), self._pvd_count
                )
                self._pvd_count += 1
            self.flush()

    def flush(self) -> None:
        """Close and reopen the XDMF file (append): its HDF5 data and XML are complete on
        disk after every output step, so a killed run leaves readable fields."""
        if self.file is not None:
            self.file = reopen(self.file, self.path, self.prob.smesh.mesh.comm)

    def close(self) -> None:
        for f in (self.file, self.pvd):
            if f is not None:
                f.close()


def series_time(path: Path, comm) -> float:
    """The last time of the XDMF series a resumed run appends to (its XML restored first if
    a kill cut it), on every rank."""
    err = t = None
    if comm.rank == 0:
        err = _restore_if_broken(path)
        t = None if err else _last_time(path)
    err, t = comm.bcast((err, t), root=0)  # every rank raises, none waits
    if err:
        from ...errors import RunFailure

        raise RunFailure(err)
    return t


def reopen(file, path: Path, comm):
    """Close the XDMF file (HDF5 data and XML complete on disk), keep a good copy of its XML,
    and open it again to append."""
    file.close()
    if comm.rank == 0:
        _keep_good_copy(path)
    comm.barrier()
    return XDMFFile(comm, str(path), "a")


def _good_copy(path: Path) -> Path:
    return path.with_name(path.name + ".good")


def _keep_good_copy(path: Path) -> None:
    """A copy of the complete XML beside it (written whole, then renamed): dolfinx rewrites
    the XML in place, so a run killed during that leaves it empty or cut."""
    import os
    import shutil

    tmp = path.with_name(path.name + ".tmp")
    shutil.copyfile(path, tmp)
    os.replace(tmp, _good_copy(path))


def _restore_if_broken(path: Path) -> str | None:
    """Before a resumed run appends: an XML that does not parse is replaced by its last good
    copy, and the HDF5 datasets of later times (a step cut short) are removed, so that step
    is written again whole. Returns why it cannot be, or None."""
    import shutil
    import xml.etree.ElementTree as ET

    try:
        ok = ET.parse(path).getroot().find("Domain") is not None
    except (ET.ParseError, OSError):
        ok = False
    good = _good_copy(path)
    if ok:
        return None
    if not good.is_file():
        return f"--resume: {path} is cut (not XDMF) and {good.name} is missing; run again without --resume"
    shutil.copyfile(good, path)
    t_good = _last_time(path)
    import h5py

    with h5py.File(path.with_suffix(".h5"), "a") as h5:
        later = []

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and name.startswith("Function/"):
                try:
                    t = float(name.rsplit("/", 1)[1].replace("_", "."))
                except ValueError:
                    return
                if t > t_good:
                    later.append(name)

        h5.visititems(visit)
        for name in later:
            del h5[name]
    return None


def _last_time(path: Path) -> float:
    """The latest time in an XDMF time series (-inf if none)."""
    import re

    times = [float(v) for v in re.findall(r'<Time Value="([^"]+)"', path.read_text())]
    return max(times, default=-np.inf)


def _fixed_charge_forms(prob, V):
    """Lumped vectors of c_A0 and J over the gel's nodes: their ratio is the nodal c_A0/J."""
    import ufl

    from ..blocks.base import GEL
    from ..forms import npp

    _, dxl, _ = npp.measures(prob.smesh.mesh, prob.smesh.cell_tags, prob.data, True, 1)
    v = ufl.TestFunction(V)
    J = prob.pullback(prob.split(prob.w1)).J
    gel = dxl(GEL)
    return compat.form(prob.fixed * v * gel), compat.form((1 if J is None else J) * v * gel)


def _nodal_ratio(num_form, den_form) -> np.ndarray:
    """Nodal num/den of two lumped vectors (0 where den vanishes: bath nodes)."""
    from .probes import assembled_array

    num, den = assembled_array(num_form), assembled_array(den_form)
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0)


# history.csv's first columns, the same on every FE level (gel-only ones too): per slab
# its end, length, Newton iterations and Jacobians (each an LU factorisation)
SLAB_COLUMNS = ("t [s]", "dt [s]", "newton_iterations", "jacobians")


class HistoryFile:
    """history.csv: one row per slab, written by rank 0 and flushed each row so that a
    stopped run leaves a readable file; ``path = None`` writes nothing."""

    def __init__(self, path: Path | None, header, comm):
        self.fh = None
        if comm.rank == 0 and path is not None:
            self.fh = open(path, "w", newline="")
            self.w = csv.writer(self.fh)
            self.w.writerow(header)

    def add(self, row) -> None:
        if self.fh is not None:
            self.w.writerow([f"{v:.10g}" if isinstance(v, float) else v for v in row])
            self.fh.flush()

    def close(self) -> None:
        if self.fh is not None:
            self.fh.close()
            self.fh = None
