"""Output files: XDMF time series (ParaView) of the nodal fields, history.csv. Rank 0 writes
text. The hooks that use them are in ``fem.outputs``."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import numpy as np
from dolfinx import fem
from dolfinx.io import VTKFile, XDMFFile

from .. import compat, outfile
from ..units import FARADAY


class FieldWriter:
    """Per-species concentrations (mol/m^3), potential (V) and charge density (C/m^3) as
    collapsed P1 functions in one XDMF file; on a deforming domain also the displacement (m,
    for ParaView's "Warp By Vector") and the fixed charge c_A = c_A0/J (mol/m^3, nodal:
    the moles of a node's gel share over its deformed volume). ``path = None`` computes the
    nodal fields (``update``) without writing."""

    def __init__(self, prob, path: Path | None, append: bool = False, pvd_name: str | None = None):
        self.prob = prob
        mesh = prob.smesh.mesh
        cell = compat.cell_name(mesh)
        self.V = compat.function_space(mesh, compat.element("Lagrange", cell, 1))
        from .blocks import ion_fields

        self.ions = ion_fields(prob.scene)
        self.funcs = []
        for sp in prob.scene.species:
            f = fem.Function(self.V)
            f.name = f"c_{sp.name} [mol/m^3]"
            self.funcs.append(f)
        self.psi = None
        if "phi" in prob.layout:
            self.psi = fem.Function(self.V)
            self.psi.name = "psi [V]"
        self.rho = fem.Function(self.V)
        self.rho.name = "charge density [C/m^3]"
        self.extra = []
        if "d" in prob.layout:
            self.u = fem.Function(
                compat.function_space(mesh, compat.element("Lagrange", cell, 1, (prob.nd,)))
            )
            self.u.name = "displacement [m]"
            self.c_fix = fem.Function(self.V)
            self.c_fix.name = "c_A [mol/m^3]"
            self.extra = [self.u, self.c_fix]
            self._fix_forms = _fixed_charge_forms(prob, self.V)
        if "m" in prob.layout:  # Darcy solvent: mu_w - mu_w,bath (Pa), 0 in the bath
            self.mu_w = fem.Function(self.V)
            self.mu_w.name = "solvent potential [Pa]"
            self.extra.append(self.mu_w)
        # map P1 output nodes to the solution's nodes (same mesh, P1 or P2 solution)
        self._sub = [compat.sub_space_collapse(compat.sub(prob.W1, k)) for k in range(prob.nf)]
        self.path = None if path is None else Path(path).resolve()
        self.file = self.pvd = None
        self._pvd_count = 0
        self.t_done = -np.inf
        self.broken = False  # a write failed (on every rank alike): no more writes
        if self.path is not None:
            # append: a resumed run continues the series (mesh already written); times the
            # killed run had already written after its checkpoint are not written again
            append = append and self.path.is_file()
            if append:
                self.t_done = series_time(self.path, mesh.comm)
            with self._writing(self.path):
                self.file = XDMFFile(mesh.comm, str(self.path), "a" if append else "w")
            if not append:
                with self._writing(self.path):
                    self.file.write_mesh(mesh)
            if "d" in prob.layout:
                # dolfinx's XDMF puts every function in its own grid (a ParaView block), so
                # "Warp By Vector" there cannot colour by a concentration: the .pvd has all
                # fields on one grid per time (a resumed run starts a second .pvd series)
                self.pvd_path = self.path.with_name(pvd_name or self.path.stem + ".pvd")
                with self._writing(self.pvd_path):
                    self.pvd = VTKFile(mesh.comm, str(self.pvd_path), "w")

    def _writing(self, path):
        return guarded(self, path, self.prob.smesh.mesh.comm)

    def _nodal(self, name: str, i: int = 0):
        Vk, dofs = self._sub[self.prob.layout.offset(name) + i]
        fk = fem.Function(Vk)
        fk.x.array[:] = self.prob.w1.x.array[dofs]
        if Vk.element.space_dimension != self.V.element.space_dimension:
            g = fem.Function(self.V)
            g.interpolate(fk)
            return g.x.array
        return fk.x.array

    def update(self) -> None:
        prob = self.prob
        sc = prob.scales
        rho = np.zeros_like(self.rho.x.array)
        for a, (f, name) in enumerate(zip(self.funcs, self.ions)):
            v = self._nodal(name)
            f.x.array[:] = (np.exp(v) if prob.data.variable == "log" else v) * sc.concentration
            rho += prob.data.z[a] * f.x.array
        if self.psi is not None:
            self.psi.x.array[:] = self._nodal("phi") * sc.potential
        self.rho.x.array[:] = FARADAY * rho
        if "d" in prob.layout:
            arr = self.u.x.array.reshape(-1, prob.nd)
            for i in range(prob.nd):
                arr[:, i] = self._nodal("d", i) * prob.data.length
            self.c_fix.x.array[:] = _nodal_ratio(*self._fix_forms) * sc.concentration
        if "m" in prob.layout:
            self.mu_w.x.array[:] = self._nodal("m") * sc.pressure

    def write(self, t: float) -> None:
        self.update()
        if self.file is not None and t > self.t_done and not self.broken:
            fields = [*self.funcs, *([self.psi] if self.psi is not None else []), self.rho, *self.extra]
            for f in fields:  # one collective HDF5 write at a time, each agreed
                with self._writing(self.path):
                    self.file.write_function(f, t)
            if self.pvd is not None:
                with self._writing(self.pvd_path):
                    compat.write_vtk_functions(
                        self.pvd, fields, t, self.pvd_path.with_suffix(""), self._pvd_count
                    )
                self._pvd_count += 1
            self.flush()

    def flush(self) -> None:
        """Close and reopen the XDMF file (append): its HDF5 data and XML are complete on
        disk after every output step, so a killed run leaves readable fields."""
        if self.file is not None and not self.broken:
            comm = self.prob.smesh.mesh.comm
            self.file = reopen(self.file, self.path, comm, lambda p: self._writing(p))

    def close(self) -> None:
        close_series(self, (self.file, self.pvd))


def series_time(path: Path, comm) -> float:
    """The last time of the XDMF series a resumed run appends to (its XML restored first if
    a kill cut it), on every rank."""
    err = t = None
    if comm.rank == 0:
        err = _restore_if_broken(path)
        t = None if err else _last_time(path)
    err, t = comm.bcast((err, t), root=0)  # every rank raises, none waits
    if err:
        from ..errors import RunFailure

        raise RunFailure(err)
    return t


def reopen(file, path: Path, comm, writing=None):
    """Close the XDMF file (HDF5 data and XML complete on disk), keep a good copy of its XML,
    and open it again to append. ``writing(path)``: the guard of each step (default
    ``outfile.writing(path, comm)``: a failure ends every rank together)."""
    writing = writing or (lambda p: outfile.writing(p, comm))
    with writing(path):
        file.close()
    with writing(_good_copy(path)):
        if comm.rank == 0:
            _keep_good_copy(path)
    with writing(path):
        return XDMFFile(comm, str(path), "a")


@contextmanager
def guarded(writer, path: Path, comm):
    """``outfile.writing(path, comm)`` that marks ``writer`` broken when it fails."""
    try:
        with outfile.writing(path, comm):
            yield
    except outfile.OutputFailure:
        writer.broken = True
        raise


def close_series(writer, files) -> None:
    """Close a field writer's files; after a failed write (the XML then names what was
    written whole: dolfinx writes it after each function's data) errors on closing are left
    unsaid. A resumed run appends after the last time the XML names."""
    for f in files:
        if f is None:
            continue
        try:
            f.close()
        except RuntimeError:
            if not writer.broken:
                raise


def _good_copy(path: Path) -> Path:
    return path.with_name(path.name + ".good")


def _keep_good_copy(path: Path) -> None:
    """A copy of the complete XML beside it (written whole, then renamed): dolfinx rewrites
    the XML in place, so a run killed during that leaves it empty or cut."""
    outfile.copy_whole(path, _good_copy(path))


def _restore_if_broken(path: Path) -> str | None:
    """Before a resumed run appends: an XML that does not parse is replaced by its last good
    copy, and the HDF5 datasets of later times (a step cut short) are removed, so that step
    is written again whole. Returns why it cannot be, or None."""
    import shutil
    import xml.etree.ElementTree as ET

    h5 = path.with_suffix(".h5")
    if h5.is_file() and outfile.hdf5_cut_short(h5):
        return (
            f"--resume: {h5} is cut short (killed or out of space while it was written); run "
            "again without --resume, or move fields.xdmf and fields.h5 away to go on without them"
        )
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
    import ufl

    from ..geometry.box import GROUPS
    from . import mechanics, npp_forms

    _, dxl, _ = npp_forms.measures(prob.smesh.mesh, prob.smesh.cell_tags, prob.data, True, 1)
    v = ufl.TestFunction(V)
    J = mechanics.pullback(prob.w1, prob).J
    gel = dxl(GROUPS["gel"])
    return compat.form(prob.fixed * v * gel), compat.form(J * v * gel)


def _nodal_ratio(num_form, den_form) -> np.ndarray:
    """Nodal num/den of two lumped vectors (0 where den vanishes: bath nodes)."""
    from .probes import assembled_array

    num, den = assembled_array(num_form), assembled_array(den_form)
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0)


# history.csv's first columns, the same on every FE level (gel-only ones too): per slab
# its end, length, Newton iterations and Jacobians (each an LU factorisation)
SLAB_COLUMNS = ("t [s]", "dt [s]", "newton_iterations", "jacobians")


class HistoryFile(outfile.CsvLog):
    """history.csv: one row per slab, written by rank 0 and flushed each row so that a
    stopped run leaves a readable file; ``path = None`` writes nothing; a row that cannot be
    written (full disk) ends every rank together (``outfile.CsvLog``)."""
