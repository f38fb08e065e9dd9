"""Point values and gel integrals of the chemo-electric state (parallel-safe)."""

from __future__ import annotations

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from ... import compat


class NodePoint:
    """The owned row nearest a point among node coordinates ``x`` (rows: nodes, the first
    ``n_own`` owned), and the rank that owns it (collective)."""

    def __init__(self, comm, x, n_own: int, point):
        p = np.zeros(3)
        p[: len(point)] = point
        d = np.linalg.norm(x[:n_own] - p, axis=1) if n_own else np.array([np.inf])
        i = int(np.argmin(d))
        best = comm.allreduce((float(d[i]), comm.rank), op=MPI.MINLOC)
        self.distance, self.owner, self.comm = best[0], best[1], comm
        self.index = i if comm.rank == self.owner else -1

    @property
    def mine(self) -> bool:
        return self.comm.rank == self.owner

    def broadcast(self, local, n: int, dtype=float) -> np.ndarray:
        """The owner's ``n`` values on every rank (a buffer broadcast, no pickling)."""
        if self.comm.size == 1:
            return np.array(local, dtype=dtype).reshape(n)
        v = np.array(local, dtype=dtype).reshape(n) if self.mine else np.empty(n, dtype)
        self.comm.Bcast(v, root=self.owner)
        return v


class NodeProbe(NodePoint):
    """Value of a P1/P2 blocked function at a mesh node (the node nearest a point)."""

    def __init__(self, space, point):
        super().__init__(
            space.mesh.comm, compat.dof_coordinates(space), space.dofmap.index_map.size_local, point
        )

    def values(self, function, bs: int) -> np.ndarray:
        """The ``bs`` components at the node, on every rank."""
        arr = function.x.array.reshape(-1, bs)
        return self.broadcast(arr[self.index] if self.mine else None, bs, arr.dtype)


class FieldProbe:
    """The state's fields at the node (of each field's element) nearest a point."""

    def __init__(self, prob, point):
        self.prob = prob
        self.points = {}
        for f in prob.layout.fields:
            key = (f.family, f.degree)
            if key not in self.points:
                x, n_own = prob.one.coordinates(f.name), prob.one.owned_nodes(f.name)
                self.points[key] = NodePoint(prob.comm, x, n_own, point)

    @property
    def distance(self) -> float:
        return max(p.distance for p in self.points.values())

    def values(self, w=None) -> dict:
        """{field: value (shape () or (components,))} of one copy of ``w`` (default w1)."""
        prob = self.prob
        w = prob.w1 if w is None else w
        space = prob.space_of(w)
        out = {}
        for f in prob.layout.fields:
            point = self.points[f.family, f.degree]
            local = w.x.array[space.dofs(f.name)[point.index]] if point.mine else None
            v = point.broadcast(local, f.components, w.x.array.dtype)
            out[f.name] = v if f.shape else v[0]
        return out


def gel_forms(prob):
    """Compiled forms of the state w1: per-species amount (J c) in the gel and in the whole
    domain, the gel's (current) volume and the fixed charge."""
    from ..blocks.base import GEL
    from ..forms import npp

    mesh = prob.smesh.mesh
    dx, dxl, _ = npp.measures(
        mesh, prob.smesh.cell_tags, prob.data, prob.scene.numerics.lumped, prob.scene.numerics.degree
    )
    U = prob.split(prob.w1)
    pb = prob.pullback(U)
    cs = prob.concentrations(U)
    J = 1 if pb.J is None else pb.J
    one = fem.Constant(mesh, 1.0)
    return {
        "gel": [compat.form(pb.amount(c) * dxl(GEL)) for c in cs],
        "total": [compat.form(pb.amount(c) * dxl) for c in cs],
        "fixed_total": compat.form(prob.fixed * dx),
        "gel_volume": compat.form(J * one * dxl(GEL)),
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
