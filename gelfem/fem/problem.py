"""One FE level on one mesh: the level's blocks laid out in one mixed space (``fem.layout``),
their data, the state, and the residuals (the sums of the blocks' terms).

Data flow: Scene -> Problem (scene untouched) -> solvers (``solvers.build``) -> the slab
stepper (``stepping.march``) -> output hooks (``output.hooks``), driven by ``fem.driver``.
Fields are found by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from .. import compat
from ..theory.donnan import bath_concentrations, donnan_state
from ..units import VACUUM_PERMITTIVITY, Scales
from .blocks.base import BATH, GEL
from .forms import npp
from .layout import FieldSpace, Layout
from .stepping.dg_time import scheme_degree, slab
from .stepping.slab_retry import SolverFailure as SolverFailure  # noqa: F401 (ce.SolverFailure)

if TYPE_CHECKING:
    from ..levels import Level
    from ..scene import Scene
    from .mesh import SceneMesh


def scales_of(scene: Scene) -> Scales:
    p = scene.physics
    return Scales(
        length=min(scene.geometry.gel) / 2,
        concentration=scene.bath.salt_initial,
        diffusivity=max(sp.D for sp in scene.species),
        temperature=p.temperature,
        permittivity=p.relative_permittivity * p.permittivity_scaling * VACUUM_PERMITTIVITY,
    )


@dataclass
class SlabResult:
    t: float  # s, slab end
    dt: float  # s
    iterations: int
    linear_solves: int
    retries: int
    min_concentration: float  # mol/m^3, smallest nodal concentration at the slab end
    slab: int
    next_dt: float = 0.0  # s, the length the next slab will try (checkpoints)
    krylov: tuple = ()  # Krylov iterations per Newton step (every attempt of the slab)

    @classmethod
    def accepted(cls, t: float, done, c_min: float, n: int, next_dt: float) -> SlabResult:
        """The slab ending at t, solved as ``done`` (``slab_retry.Solved``) says."""
        its, lin, krylov = done.result.iterations, done.linear_solves, done.krylov
        return cls(t, done.step, its, lin, done.retries, c_min, n, next_dt, krylov)


@dataclass(frozen=True)
class Measures:
    dx: object  # gradient terms (quadrature degree 2p)
    dxl: object  # mass and charge terms (vertex quadrature when lumped)
    scale: float  # L^-d: the nondimensional measure


@dataclass(frozen=True)
class Start:
    """The flat start of the equilibrium solve, handed to every block's ``initial``."""

    c_bath: tuple  # mol/m^3 per species
    c_gel: tuple  # mol/m^3 per species (Donnan when the level is charged)
    y: float  # Donnan potential (RT/F), 0 without a potential
    stretch: float  # homogeneous stretch of the gel (deforming levels)


@dataclass(frozen=True)
class Problem:
    """One FE level on one mesh: spaces, functions and the blocks' data. The record itself
    is never rebound (the Functions hold the state); the scene is never changed."""

    scene: object
    level: object  # gelfem.levels.Level (composed for the scene)
    smesh: object
    scales: Scales
    data: npp.NPPData
    layout: Layout  # named fields of one copy
    one: FieldSpace  # one copy (the steady problem, the slab-start state)
    slabs: FieldSpace  # q + 1 copies (a dG(q) slab)
    w: object  # slab unknown
    w1: object  # steady / slab-start state (one copy)
    fixed: object  # DG0 nondimensional fixed charge
    D_field: object  # DG0 diffusivity multiplier (bath mixing)
    in_gel: object  # DG0: 1 in the gel's cells, 0 in the bath's
    q: int
    closed: bool = False  # no bath values on `outer` (conservation tests)
    parts: dict = field(default_factory=dict)  # block name -> what its setup returned
    node_sets: dict = field(default_factory=dict)  # (field, cell tag) -> its nodes (``nodes_of``)
    face_tags: dict = field(default_factory=dict)  # face -> its facets tagged 1 (``face_measure``)

    @property
    def W1(self):
        return self.one.V

    @property
    def W(self):
        return self.slabs.V

    @property
    def comm(self):
        return self.smesh.mesh.comm

    @property
    def ns(self) -> int:
        return len(self.data.z)

    @property
    def nf(self) -> int:
        return self.layout.size

    @property
    def nd(self) -> int:
        return self.layout.components("d") if "d" in self.layout else 0

    @property
    def mech(self):
        return self.parts.get("mechanics")

    @property
    def bc_values(self) -> list:
        return self.parts["ions"]

    @property
    def transport(self):
        """The block that says what the concentrations are (its fields are the species')."""
        return next(b for b in self.level.blocks if b.provides_concentrations)

    @property
    def transport_fields(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.transport.fields(self.scene))

    @property
    def slab_dofs(self) -> int:
        return self.slabs.global_size

    def space_of(self, w) -> FieldSpace:
        """The FieldSpace a Function lives on (one copy or the slab)."""
        return self.one if w is self.w1 or w.function_space == self.W1 else self.slabs

    def split(self, w, copy: int = 0) -> dict:
        """Field name -> UFL component(s) of temporal copy ``copy`` of a Function."""
        return self.space_of(w).split(w, copy)

    def pullback(self, U: dict) -> npp.Pullback:
        """Pull-back of the transport terms (identity without a displacement field); made
        once per split copy (kept in ``U["pullback"]``), so that every block's terms share
        one J and J C^-1 in the form."""
        if "d" not in U:
            return npp.FIXED
        if "pullback" not in U:
            from .forms import mech

            F = mech.deformation_gradient(U["d"], self.data.length, self.nd)
            U["pullback"] = mech.pullback(F)
        return U["pullback"]

    def concentrations(self, U: dict) -> list:
        """UFL concentrations of every species in the copy ``U`` (the transport block's)."""
        if "concentrations" not in U:
            U["concentrations"] = self.transport.concentrations(self, U)
        return U["concentrations"]

    def values(self, w=None, copy: int = 0, owned: bool = False) -> dict:
        """Nodal values {field: array} of one copy of ``w`` (default: the state w1)."""
        w = self.w1 if w is None else w
        space = self.space_of(w)
        return {n: space.values(w, n, copy, owned) for n in self.layout.names}

    def log_concentrations(self, values: dict) -> np.ndarray:
        return self.transport.log_concentrations(self, values)

    def inside(self, name: str) -> np.ndarray:
        """Nodes of field ``name`` (rows of ``one.dofs``) of the closed gel: the nodes of its
        cells, whatever its shape (the closed gel box's nodes on a box)."""
        return self.nodes_of(name, GEL)

    def nodes_of(self, name: str, tag: int) -> np.ndarray:
        """Nodes of field ``name`` (rows of ``one.dofs``, incl. ghosts) of the cells ``tag``."""
        if (name, tag) not in self.node_sets:
            self.node_sets[name, tag] = self._cell_nodes(name, tag)
        return self.node_sets[name, tag]

    def _cell_nodes(self, name: str, tag: int) -> np.ndarray:
        from .output.probes import assembled_array

        V, parent = compat.sub_space_collapse(self.one.sub(name))
        _, dxl, _ = npp.measures(self.smesh.mesh, self.smesh.cell_tags, self.data, True, 1)
        chi = assembled_array(compat.form(ufl.TestFunction(V) * dxl(tag)))
        parent = np.asarray(parent)
        blocked = self.one.layout.blocked
        node = parent // self.one.V.dofmap.index_map_bs if blocked else np.arange(len(parent))
        mask = np.zeros(len(self.one.coordinates(name)), dtype=bool)
        mask[node] = chi[: len(parent)] > 0
        return mask

    def towards_other(self, name: str) -> np.ndarray:
        """Where each node of ``name`` lies between the gel's face towards the first bath (0)
        and its face towards the second bath's face ``bath.other_face`` (1), along that
        face's axis; > 1 between the gel and the second bath's face."""
        from ..geometry.shapes import extents

        g = self.scene.geometry
        axis, side = FACES[self.scene.bath.other_face]
        half = extents(g.shape, g.dim, g.gel)[axis] / 2
        x = np.asarray(self.one.coordinates(name))[:, axis]
        return (side * x + half) / (2 * half)

    def first_bath(self, name: str) -> np.ndarray:
        """Nodes of ``name`` in the (first) bath: outside the gel, farther from it than the
        unstirred layer (``unstirred_layer``), and with a second bath not between the gel
        and its face (the bath exchanged at t = 0)."""
        outside = ~self.inside(name)
        layer = unstirred_layer(self.scene, self.level)
        if layer > 0:
            outside &= self.gel_distance(name) > layer
        if self.scene.bath.other_face is None:
            return outside
        return outside & ~(self.towards_other(name) > 1 + 1e-9)

    def gel_distance(self, name: str) -> np.ndarray:
        """m: a lower bound of each node's distance to the gel, exact normal to its faces: a
        built-in shape's (centred at the origin; a box's largest distance along an axis); a
        user's mesh or script: the distance to the nearest node of the gel's surface, gathered
        from every rank (a tangentially coarse surface overestimates it between its nodes)."""
        g = self.scene.geometry
        x = np.asarray(self.one.coordinates(name))[:, : g.dim]
        if g.mesh is None and g.geo is None:
            return _shape_distance(g.shape, g.dim, g.gel, x)
        from scipy.spatial import cKDTree

        surface = self.inside(name) & self.nodes_of(name, BATH)
        points = np.vstack(self.comm.allgather(x[surface]))
        if len(points) == 0:
            return np.full(len(x), np.inf)
        return cKDTree(points).query(x)[0]

    def dofs_off(self, sub, tag: int) -> np.ndarray:
        """Dofs of the sub-space ``sub`` (parent numbering) at nodes that touch no cell of
        ``tag`` on any rank (a lumped indicator assembled with its ghosts)."""
        from .output.probes import assembled_array

        V, parent = compat.sub_space_collapse(sub)
        _, dxl, _ = npp.measures(self.smesh.mesh, self.smesh.cell_tags, self.data, True, 1)
        chi = assembled_array(compat.form(ufl.TestFunction(V) * dxl(tag)))
        parent = np.asarray(parent)
        return parent[chi[: len(parent)] == 0].astype(np.int32)

    def outer_dofs(self, sub) -> np.ndarray:
        fdim = self.smesh.mesh.topology.dim - 1
        return compat.locate_dofs_topological(
            sub, fdim, self.smesh.facet_tags.find(self.smesh.groups["outer"])
        )

    def bath_dofs(self, sub, name: str | None = None, steady: bool = False) -> np.ndarray:
        """Dofs of ``sub`` where the (first) bath's far values hold: `outer`, without the
        second bath's face (``bath.other_face``) when there is one, and, given the field's
        ``name``, without the boundaries a block sets that field on itself
        (``Block.boundaries``: an electrode)."""
        fdim = self.smesh.mesh.topology.dim - 1
        facets = self.smesh.facet_tags.find(self.smesh.groups["outer"])
        other = self.scene.bath.other_face
        if other is not None:
            facets = np.setdiff1d(facets, self.face_facets(other)).astype(np.int32)
        dofs = compat.locate_dofs_topological(sub, fdim, facets)
        taken = (
            [] if name is None else [f for b in self.level.blocks for f in b.boundaries(self, name, steady)]
        )
        if not taken:
            return dofs
        off = np.concatenate([self.face_dofs(sub, f) for f in taken])
        return np.setdiff1d(dofs, off).astype(dofs.dtype)

    def face_measure(self, face: str):
        """The surface measure ``ds`` of the boundary ``face`` alone (``face_facets``)."""
        from dolfinx.mesh import meshtags

        mesh = self.smesh.mesh
        if face not in self.face_tags:  # one tag object: a form's integrals share it
            facets = np.sort(self.face_facets(face)).astype(np.int32)
            ones = np.ones(len(facets), dtype=np.int32)
            self.face_tags[face] = meshtags(mesh, mesh.topology.dim - 1, facets, ones)
        return ufl.Measure("ds", domain=mesh, subdomain_data=self.face_tags[face])(1)

    def face_facets(self, face: str) -> np.ndarray:
        """Local facets of a boundary by name: a named group of the mesh (``gel``,
        ``outer``, a ``.geo`` group such as an electrode), or an outer face of the bath's
        box, "x-", "x+", "y-", "y+", "z-", "z+" (the `outer` facets on the domain's
        lowest/highest coordinate along that axis, over every rank)."""
        if face in self.smesh.groups:
            return self.smesh.facet_tags.find(self.smesh.groups[face])
        from mpi4py import MPI

        axis, side = FACES[face]
        outer = self.smesh.facet_tags.find(self.smesh.groups["outer"])
        x = self.smesh.mesh.geometry.x[:, axis]
        lo = self.comm.allreduce(float(x.min(initial=np.inf)), op=MPI.MIN)
        hi = self.comm.allreduce(float(x.max(initial=-np.inf)), op=MPI.MAX)
        mid = _midpoints(self.smesh.mesh, outer)[:, axis]
        target = hi if side > 0 else lo
        return outer[np.abs(mid - target) <= 1e-9 * max(hi - lo, 1e-300)].astype(np.int32)

    def face_dofs(self, sub, face: str) -> np.ndarray:
        """Dofs of the sub-space ``sub`` on the boundary ``face`` (``face_facets``)."""
        fdim = self.smesh.mesh.topology.dim - 1
        return compat.locate_dofs_topological(sub, fdim, self.face_facets(face))

    def measures(self) -> Measures:
        n = self.scene.numerics
        highest = max(f.degree for f in self.layout.fields)
        return Measures(
            *npp.measures(self.smesh.mesh, self.smesh.cell_tags, self.data, n.lumped, n.degree, highest)
        )


def _midpoints(mesh, facets):
    from dolfinx.mesh import compute_midpoints

    fdim = mesh.topology.dim - 1
    mesh.topology.create_connectivity(fdim, 0)
    return compute_midpoints(mesh, fdim, np.asarray(facets, dtype=np.int32))


FACES = {f"{a}{s}": (i, 1 if s == "+" else -1) for i, a in enumerate("xyz") for s in "-+"}


def _dg0(mesh, cell_tags, gel_value: float, other_value: float):
    V0 = compat.function_space(mesh, compat.element("DG", compat.cell_name(mesh), 0))
    f = fem.Function(V0)
    f.x.array[:] = other_value
    f.x.array[cell_tags.find(GEL)] = gel_value
    f.x.scatter_forward()
    return f


def build(
    scene: Scene, smesh: SceneMesh, bath_mixing: float = 1.0, closed: bool = False, level: Level | None = None
) -> Problem:
    """Spaces, fixed charge and the blocks' data of the scene's level on a loaded mesh
    (``level``: a level of one's own instead of the scene's, composed for the scene)."""
    from .. import levels

    level = levels.compose(scene) if level is None else level.composed(scene)
    sc = scales_of(scene)
    mesh = smesh.mesh
    data = npp.NPPData(
        z=tuple(sp.z for sp in scene.species),
        D=tuple(sp.D / sc.diffusivity for sp in scene.species),
        ell2=sc.ell2,
        length=sc.length,
        dim=scene.geometry.dim,
        variable=scene.numerics.variable,
    )
    q = scheme_degree(scene.time.scheme)
    deg = scene.numerics.degree
    layout = Layout(tuple(f.resolved(deg) for b in level.blocks for f in b.fields(scene)))
    one, slabs = FieldSpace(mesh, layout, 1), FieldSpace(mesh, layout, q + 1)
    fixed = _dg0(mesh, smesh.cell_tags, scene.gel.fixed_charge / sc.concentration, 0.0)
    D_field = _dg0(mesh, smesh.cell_tags, 1.0, bath_mixing)
    in_gel = _dg0(mesh, smesh.cell_tags, 1.0, 0.0)
    parts = {b.name: b.setup(scene, mesh, sc) for b in level.blocks}
    w, w1 = fem.Function(slabs.V), fem.Function(one.V)
    return Problem(
        scene, level, smesh, sc, data, layout, one, slabs, w, w1, fixed, D_field, in_gel, q, closed, parts
    )


def _shape_distance(shape: str, dim: int, gel: tuple, x: np.ndarray) -> np.ndarray:
    """Distance (a lower bound: exact normal to the faces) of points ``x`` outside the
    built-in gel ``shape`` centred at the origin (``geometry.shapes``)."""
    from ..geometry.shapes import extents

    half = np.asarray(extents(shape, dim, gel)) / 2
    if shape == "box" or shape == "strip" or dim == 1:
        return (np.abs(x) - half).max(axis=1)
    if shape == "sphere" or dim == 2:  # a disk in 2D
        return np.linalg.norm(x, axis=1) - half[0]
    return np.maximum(np.linalg.norm(x[:, :2], axis=1) - half[0], np.abs(x[:, 2]) - half[2])


def unstirred_layer(scene, level) -> float:
    """m: ``bath.unstirred_layer``, by default 1 um on a Debye-resolved level with a Darcy
    solvent and 0 otherwise. There an exchange up to the gel's surface puts the new bath's
    composition a Debye length from the old gel: the ions' forces across the double layer
    drive the solvent (electro-osmosis) at ~ k R T c / lambda_D, metres per second at
    k = 1e-8 m^4/(N s), and Newton cannot follow that flash (the paper's gel failed from
    k = 7e-9 in 1D and 5e-9 in 2D with no layer, at 1e-8 with 0.1 or 0.3 um; with 1 um both
    run to 1e-8).
    The layer's old salt is ~1e-4 of a 15 mm bath's and reaches the gel by diffusion
    within ~ layer^2 / D = 1e-5 s."""
    layer = scene.bath.unstirred_layer
    if layer is not None:
        return layer
    flash = level.resolves_debye and any(b.permeates for b in level.blocks)
    return 1e-6 if flash else 0.0


def dirichlet(prob: Problem, space: FieldSpace, copies: int) -> list:
    """Every block's Dirichlet conditions, for every temporal copy."""
    return [bc for b in prob.level.blocks for bc in b.dirichlet(prob, space, copies)]


def set_bath(prob: Problem, salt: float) -> None:
    for b in prob.level.blocks:
        b.set_bath(prob, salt)


def exchange_bath(prob: Problem, salt_old: float, salt_new: float) -> None:
    """t = 0: the new bath's boundary values, then every block's exchange."""
    set_bath(prob, salt_new)
    for b in prob.level.blocks:
        b.exchange(prob, salt_old, salt_new)


def donnan_guess(prob: Problem, salt: float, stretch: float = 1.0) -> None:
    """Piecewise start state into w1, written by every block: on a charged level the Donnan
    state (of the fixed charge diluted by a homogeneous ``stretch`` of the gel on a
    deforming level), otherwise the bath's concentrations everywhere."""
    cb = bath_concentrations(prob.scene.species, salt)
    if any(b.sets_potential for b in prob.level.blocks):
        ca = prob.scene.gel.fixed_charge / stretch ** max(prob.nd, 0)
        st = donnan_state(prob.data.z, cb, ca, temperature=prob.scene.physics.temperature)
        start = Start(cb, st.c_gel, st.y, stretch)
    else:
        start = Start(cb, cb, 0.0, stretch)
    for b in prob.level.blocks:
        b.initial(prob, start)
    prob.w1.x.scatter_forward()


def steady_residual(prob: Problem) -> ufl.Form:
    m = prob.measures()
    U = prob.one.split(prob.w1)
    V = prob.one.split(ufl.TestFunction(prob.W1))
    return m.scale * sum(b.steady(prob, U, V, m) for b in prob.level.blocks)


def slab_residual(prob: Problem, dt_const: fem.Constant, sources: Callable | None = None) -> ufl.Form:
    m = prob.measures()
    q = prob.q
    Us = [prob.slabs.split(prob.w, j) for j in range(q + 1)]
    v = ufl.TestFunction(prob.W)
    Vs = [prob.slabs.split(v, j) for j in range(q + 1)]
    old = prob.one.split(prob.w1)
    sl = slab(q)
    return m.scale * sum(b.slab(prob, Us, Vs, old, sl, dt_const, m, sources) for b in prob.level.blocks)


def spread_start(prob: Problem) -> None:
    """Every temporal copy of the slab unknown := slab-start state (Newton's first guess)."""
    for j in range(prob.q + 1):
        prob.slabs.copy_values(prob.w1, 0, j, target=prob.w, src_space=prob.one)
    prob.w.x.scatter_forward()


def predict(prob: Problem, sl, last: np.ndarray, ratio: float) -> None:
    """Every temporal copy of the slab unknown := the last slab's polynomial (``last``: its
    local array, ghosts included) continued to this slab's nodes; ``ratio`` = this length
    / last."""
    from .stepping.dg_time import extrapolation

    E = extrapolation(sl, ratio)
    n, S = prob.q + 1, prob.slabs
    for name in prob.layout.names:
        old = [last[S.dofs(name, i)] for i in range(n)]
        for j in range(n):
            S.assign(prob.w, name, sum(E[j, i] * old[i] for i in range(n)), j)
    prob.w.x.scatter_forward()


def take_end(prob: Problem) -> None:
    prob.one.copy_values(prob.w, prob.q, 0, target=prob.w1, src_space=prob.slabs)
    prob.w1.x.scatter_forward()


def min_concentration(prob: Problem) -> float:
    lnc = prob.log_concentrations(prob.values(owned=True))
    local = float(np.exp(lnc).min()) if lnc.size else np.inf
    return prob.comm.allreduce(local, op=MPI.MIN) * prob.scales.concentration


def slab_start_values(prob: Problem, sl) -> dict:
    """U(t_{n-1}^+) of the solved slab (owned nodes), {field: array}."""
    S = prob.slabs
    return {
        n: sum(sl.start_values[j] * S.values(prob.w, n, j, owned=True) for j in range(prob.q + 1))
        for n in prob.layout.names
    }


def breakpoints(prob: Problem) -> tuple:
    """Every block's breakpoints (``waveforms.Breakpoint``), by time."""
    return tuple(sorted((bp for b in prob.level.blocks for bp in b.breakpoints(prob)), key=lambda bp: bp.t))


def longest_slab(prob: Problem) -> float:
    """s: the longest slab every block's boundary programme allows."""
    return min(b.longest_slab(prob) for b in prob.level.blocks)


def slab_start(prob: Problem, t: float, dt: float) -> None:
    """Every block's time-dependent boundary values of the slab (t, t + dt]."""
    for b in prob.level.blocks:
        b.slab_start(prob, t, dt)


def slab_jump(prob: Problem, sl) -> float:
    """The largest of the blocks' jump indicators |U(t_{n-1}^+) - U(t_{n-1}^-)| (each block
    measures its own fields: ion variables, the displacement relative to its size): a local
    error indicator of order dt^(q+1) that dG(q) penalises at the slab start."""
    start, old = slab_start_values(prob, sl), prob.values(owned=True)
    return max(b.jump(prob, start, old) for b in prob.level.blocks)
