"""Point values and gel integrals of the chemo-electric state (parallel-safe)."""

from __future__ import annotations

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from .. import compat
from ..geometry.box import GROUPS


class NodeProbe:
    """Value of a P1/P2 blocked function at a mesh node (the node nearest a point)."""

    def __init__(self, space, point):
        comm = space.mesh.comm
        x = compat.dof_coordinates(space)
        n_own = space.dofmap.index_map.size_local
        p = np.zeros(3)
        p[: len(point)] = point
        d = np.linalg.norm(x[:n_own] - p, axis=1) if n_own else np.array([np.inf])
        i = int(np.argmin(d))
        best = comm.allreduce((float(d[i]), comm.rank), op=MPI.MINLOC)
        self.distance = best[0]
        self.owner = best[1]
        self.index = i if comm.rank == self.owner else -1
        self.comm = comm

    def values(self, function, bs: int) -> np.ndarray:
        """The ``bs`` components at the node, on every rank (a buffer broadcast, no pickling)."""
        arr = function.x.array.reshape(-1, bs)
        if self.comm.size == 1:
            return arr[self.index].copy()
        v = arr[self.index].copy() if self.comm.rank == self.owner else np.empty(bs, arr.dtype)
        self.comm.Bcast(v, root=self.owner)
        return v


def gel_forms(prob):
    """Compiled forms: per-species integral over the gel and over the whole domain, gel volume."""
    mesh = prob.smesh.mesh
    from . import npp_forms

    dx, dxl, _ = npp_forms.measures(
        mesh, prob.smesh.cell_tags, prob.data, prob.scene.numerics.lumped, prob.scene.numerics.degree
    )
    gel = GROUPS["gel"]
    w = compat.components(prob.w1)
    cs = [npp_forms.concentration(w[a], prob.data.variable) for a in prob.species_columns]
    one = fem.Constant(mesh, 1.0)
    return {
        "gel": [compat.form(c * dxl(gel)) for c in cs],
        "total": [compat.form(c * dxl) for c in cs],
        "fixed_total": compat.form(prob.fixed * dx),
        "gel_volume": compat.form(one * dx(gel)),
    }


def assembled_array(form) -> np.ndarray:
    """A linear form assembled, ghosts summed and updated: the local array (owned + ghosts)."""
    from dolfinx.fem import petsc as fpetsc

    vec = fpetsc.assemble_vector(form)
    compat.ghost_update_reverse_add(vec)
    compat.ghost_update_forward(vec)
    with vec.localForm() as loc:
        out = loc.array.copy()
    vec.destroy()
    return out


def integrate(form, comm) -> float:
    return comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)


def gel_average(prob, forms) -> list[float]:
    comm = prob.smesh.mesh.comm
    vol = integrate(forms["gel_volume"], comm)
    return [integrate(f, comm) / vol * prob.scales.concentration for f in forms["gel"]]


def totals(prob, forms) -> list[float]:
    """Amount of every species in the whole domain (nondimensional, per L^0 measure)."""
    comm = prob.smesh.mesh.comm
    return [integrate(f, comm) for f in forms["total"]]
