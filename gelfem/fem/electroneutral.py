"""Gel-only levels on the gel's own mesh: ``electroneutral`` (fixed domain) and the set-up they
share with ``porous-media`` (``fem.porous_media`` adds the solvent and the network).

Unknowns per temporal copy, found by name in ``GelProblem.index``: ``mu_<species>``
(electrochemical potentials), ``phi`` (potential from electroneutrality) and, for the porous
medium, ``m`` (solvent chemical potential) and ``d0..`` (displacement / L). The bath enters
only through the surface values mu_a = ln c~_a,bath (and m = 0): see ``en_forms``.

Data flow as in ``chemo_electric``: Scene -> GelProblem -> ``march`` generator of SlabResult.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .. import compat
from ..geometry.gel_only import GROUPS
from ..theory.donnan import bath_concentrations, donnan_state
from . import en_forms, fieldsplit
from .chemo_electric import SlabResult, scales_of, spread_start, take_end
from .dg_time import next_length, scheme_degree, slab
from .newton import NewtonSolver
from .slab_retry import Rules, solve_slab


@dataclass
class GelProblem:
    scene: object
    smesh: object
    scales: object
    data: en_forms.ENData
    names: tuple[str, ...]  # field names of one copy, in layout order
    W1: object
    W: object
    w: object
    w1: object
    fixed: object  # Constant: nondimensional c_A0 (per reference volume)
    bath_mu: list  # Constants: ln c~_a,bath per species
    bath_c: list  # Constants: c~_a,bath per species
    q: int
    mech: object = None  # porous_media.PoroData for the porous-media level
    info: dict = field(default_factory=dict)

    @property
    def index(self) -> dict:
        return {n: i for i, n in enumerate(self.names)}

    @property
    def nf(self) -> int:
        return len(self.names)

    @property
    def ns(self) -> int:
        return len(self.data.z)

    @property
    def nd(self) -> int:
        return sum(1 for n in self.names if n.startswith("d"))

    def copy(self, U, j: int = 0) -> dict:
        """{field name: UFL component} of temporal copy j of a (slab or one-copy) function."""
        parts = compat.components(U)
        return {n: parts[j * self.nf + k] for k, n in enumerate(self.names)}


def field_names(scene, porous: bool) -> tuple[str, ...]:
    names = tuple(f"mu_{sp.name}" for sp in scene.species) + ("phi",)
    if porous:
        names += ("m",) + tuple(f"d{i}" for i in range(scene.geometry.dim))
    return names


def build(scene, smesh, porous: bool = False, carry_ions: bool = True) -> GelProblem:
    sc = scales_of(scene)
    mesh = smesh.mesh
    from ..units import GAS_CONSTANT

    k_nd = 0.0
    if porous:
        p_ref = GAS_CONSTANT * sc.temperature * sc.concentration
        k_nd = scene.gel.permeability * p_ref / sc.diffusivity
    data = en_forms.ENData(
        z=tuple(sp.z for sp in scene.species),
        D=tuple(sp.D / sc.diffusivity for sp in scene.species),
        length=sc.length,
        dim=scene.geometry.dim,
        permeability=k_nd,
        carry_ions=carry_ions,
    )
    q = scheme_degree(scene.time.scheme)
    names = field_names(scene, porous)
    nf = len(names)
    cell = compat.cell_name(mesh)
    deg = scene.numerics.degree
    W1 = compat.function_space(mesh, compat.fields_element(cell, deg, nf))
    W = compat.function_space(mesh, compat.fields_element(cell, deg, nf * (q + 1)))
    fixed = fem.Constant(mesh, PETSc.ScalarType(scene.gel.fixed_charge / sc.concentration))
    cb = bath_concentrations(scene.species, scene.bath.salt_initial)
    bath_mu = [fem.Constant(mesh, PETSc.ScalarType(math.log(c / sc.concentration))) for c in cb]
    bath_c = [fem.Constant(mesh, PETSc.ScalarType(c / sc.concentration)) for c in cb]
    prob = GelProblem(
        scene, smesh, sc, data, names, W1, W, fem.Function(W), fem.Function(W1), fixed, bath_mu, bath_c, q
    )
    if porous:
        from . import porous_media

        prob.mech = porous_media.setup(prob)
    return prob


def set_bath(prob: GelProblem, salt: float) -> None:
    for mu, c, cb in zip(prob.bath_mu, prob.bath_c, bath_concentrations(prob.scene.species, salt)):
        mu.value = math.log(cb / prob.scales.concentration)
        c.value = cb / prob.scales.concentration


def reference_state(prob: GelProblem) -> None:
    """t < 0: the gel equilibrated in the initial bath (Donnan state, exact on any mesh)."""
    s, sc = prob.scene, prob.scales
    cb = bath_concentrations(s.species, s.bath.salt_initial)
    st = donnan_state(prob.data.z, cb, s.gel.fixed_charge, temperature=s.physics.temperature)
    arr = prob.w1.x.array.reshape(-1, prob.nf)
    arr[:] = 0.0
    ix = prob.index
    for sp, c in zip(s.species, cb):
        arr[:, ix[f"mu_{sp.name}"]] = math.log(c / sc.concentration)
    arr[:, ix["phi"]] = st.y
    prob.w1.x.scatter_forward()


def dirichlet(prob: GelProblem, space, copies: int) -> list:
    """Bath electrochemical potentials on `surface` (and m = 0 there; the displacement's
    conditions from ``porous_media``), for every temporal copy."""
    fdim = prob.smesh.mesh.topology.dim - 1
    facets = prob.smesh.facet_tags.find(GROUPS["surface"])
    ix = prob.index
    bcs = []
    for j in range(copies):
        for sp, mu in zip(prob.scene.species, prob.bath_mu):
            sub = compat.sub(space, j * prob.nf + ix[f"mu_{sp.name}"])
            bcs.append(fem.dirichletbc(mu, compat.locate_dofs_topological(sub, fdim, facets), sub))
    if prob.mech is not None:
        from . import porous_media

        bcs += porous_media.dirichlet(prob, space, copies)
    return bcs


def measures(prob: GelProblem):
    mesh = prob.smesh.mesh
    md = (
        compat.lumped_metadata(compat.cell_name(mesh))
        if (prob.scene.numerics.lumped and prob.scene.numerics.degree == 1)
        else {}
    )
    dx = ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": 2 * prob.scene.numerics.degree})
    dxl = ufl.Measure("dx", domain=mesh, metadata=md)
    return dx, dxl, prob.data.length ** (-prob.data.dim)


def copy_parts(prob: GelProblem, U: dict, V: dict, dx, dxl):
    """(conserved quantities, algebraic rows) of one temporal copy (field dicts U, V)."""
    data = prob.data
    mus = [U[f"mu_{sp.name}"] for sp in prob.scene.species]
    tests = [V[f"mu_{sp.name}"] for sp in prob.scene.species]
    phi = U["phi"]
    cs = [en_forms.concentration(mu, phi, z) for mu, z in zip(mus, data.z)]
    if prob.mech is None:
        conserved = en_forms.ion_transport(mus, phi, tests, data)
        return conserved, en_forms.charge_row(cs, prob.fixed, None, data, V["phi"], dxl)
    from . import porous_media

    return porous_media.copy_parts(prob, U, V, mus, tests, cs, dx, dxl)


def old_amounts(prob: GelProblem):
    U = prob.copy(prob.w1)
    data = prob.data
    cs = [
        en_forms.concentration(U[f"mu_{sp.name}"], U["phi"], z) for sp, z in zip(prob.scene.species, data.z)
    ]
    if prob.mech is None:
        return cs
    from . import porous_media

    J = porous_media.kinematics(prob, U)[0]
    return [J * c for c in cs] + [J]


def slab_solver(prob: GelProblem, dt_const) -> NewtonSolver:
    dx, dxl, scale = measures(prob)
    q = prob.q
    V = ufl.TestFunction(prob.W)
    parts = [copy_parts(prob, prob.copy(prob.w, j), prob.copy(V, j), dx, dxl) for j in range(q + 1)]
    r = en_forms.slab_residual(
        [p[0] for p in parts],
        old_amounts(prob),
        [p[1] for p in parts],
        slab(q),
        dt_const,
        dx,
        dxl,
        en_forms.grad_of(prob.data),
    )
    n = prob.scene.numerics
    if prob.mech is not None:
        from . import porous_media

        Us = [prob.copy(prob.w, j) for j in range(q + 1)]
        r += porous_media.stabilisation(
            prob, Us, [prob.copy(V, j) for j in range(q + 1)], prob.copy(prob.w1), slab(q), dx
        )
    return NewtonSolver(
        scale * r,
        prob.w,
        dirichlet(prob, prob.W, q + 1),
        n.solver,
        n.newton_rtol,
        n.newton_atol,
        n.newton_max_it,
        dict(n.petsc),
        stol=n.newton_stol,
        **block_preconditioner(prob, q + 1, scale, V, dxl),
    )


def block_preconditioner(prob: GelProblem, copies: int, scale: float, V, dxl) -> dict:
    """NewtonSolver keywords for numerics.solver = "iterative": the electroneutral level by
    ``fieldsplit.multiplier_split``; the porous medium by ``fieldsplit.porous_split``, its
    Schur matrix the slab Jacobian's chemistry block plus ``porous_media.fixed_stress``
    (``scale``: the residual's factor); empty with LU."""
    if prob.scene.numerics.solver != "iterative":
        return {}
    if prob.mech is not None:
        from . import porous_media

        Us = [prob.copy(prob.w, j) for j in range(copies)]
        Vs = [prob.copy(V, j) for j in range(copies)]
        du = ufl.TrialFunction(prob.W)
        return {
            "splits": fieldsplit.porous_split(prob.names, copies),
            "split_options": fieldsplit.porous_options(prob.names, copies),
            "schur": (scale * porous_media.fixed_stress(prob, Us, Vs, slab(prob.q), dxl, du),),
        }
    splits = fieldsplit.multiplier_split(prob.names, copies)
    if splits is None:
        return {}
    return {"splits": splits, "split_options": fieldsplit.multiplier_options()}


def log_concentrations(prob: GelProblem, arr: np.ndarray) -> np.ndarray:
    """Nodal ln c~ (columns: species) from a (nodes, nf) array of one copy."""
    ix = prob.index
    phi = arr[:, ix["phi"]]
    return np.stack([arr[:, ix[f"mu_{sp.name}"]] - sp.z * phi for sp in prob.scene.species], axis=1)


def min_concentration(prob: GelProblem) -> float:
    n_own = prob.W1.dofmap.index_map.size_local
    lnc = log_concentrations(prob, prob.w1.x.array.reshape(-1, prob.nf)[:n_own])
    local = float(np.exp(lnc).min()) if lnc.size else np.inf
    return prob.smesh.mesh.comm.allreduce(local, op=MPI.MIN) * prob.scales.concentration


def slab_jump(prob: GelProblem, sl) -> float:
    """Jump of ln c at the slab start (max norm, as the chemo-electric level); for the porous
    medium also the jump of the displacement relative to its largest value."""
    nf, q = prob.nf, prob.q
    n_own = prob.W1.dofmap.index_map.size_local
    arr = prob.w.x.array.reshape(-1, nf * (q + 1))[:n_own]
    start = sum(sl.start_values[j] * arr[:, j * nf : (j + 1) * nf] for j in range(q + 1))
    old = prob.w1.x.array.reshape(-1, nf)[:n_own]
    comm = prob.smesh.mesh.comm
    jump = np.abs(log_concentrations(prob, start) - log_concentrations(prob, old))
    out = comm.allreduce(float(jump.max()) if n_own else 0.0, op=MPI.MAX)
    if prob.mech is not None:
        d = [prob.index[f"d{i}"] for i in range(prob.nd)]
        jd = comm.allreduce(float(np.abs(start[:, d] - old[:, d]).max()) if n_own else 0.0, op=MPI.MAX)
        size = comm.allreduce(float(np.abs(old[:, d]).max()) if n_own else 0.0, op=MPI.MAX)
        out = max(out, jd / max(size, jd, 1e-12))
    return out


def march(
    prob: GelProblem,
    t_end: float,
    dt0: float,
    dt_max: float,
    tol: float,
    max_slabs: int,
    fixed_dt: bool = False,
    reuse: bool = True,
    start: tuple[float, float, int] | None = None,
    fresh_every: int = 0,
):
    """Generator of accepted slabs from w1 at t = 0 to t_end (s); slab control as in
    ``chemo_electric.march`` (jump indicator, lengths dt0 f^k, f = ``time.dt_ratio``, so that
    LU factorisations are reused; the retries of ``slab_retry.solve_slab``).
    ``start = (t, dt, n)`` continues a checkpointed run; ``fresh_every = k``: a fresh
    Jacobian after every k-th slab (where checkpoints are written), so that a resumed run
    repeats the uninterrupted one."""
    sc = prob.scales
    sl = slab(prob.q)
    dt_const = fem.Constant(prob.smesh.mesh, PETSc.ScalarType(dt0 / sc.time))
    solver = slab_solver(prob, dt_const)
    solver.reuse = reuse
    prob.info["slab_dofs"] = prob.W.dofmap.index_map.size_global * prob.W.dofmap.index_map_bs
    t, dt, n = start if start is not None else (0.0, dt0, 0)
    jacobian_dt = None
    rules = Rules.of(tol, dt0, reuse, fixed_dt)

    def start_slab(step: float, first: bool) -> None:
        dt_const.value = step / sc.time
        spread_start(prob)

    def jump() -> float:
        return slab_jump(prob, sl)

    try:
        while t < t_end * (1 - 1e-12) and n < max_slabs:
            if fresh_every and n % fresh_every == 0:
                jacobian_dt = None  # a checkpoint was written here: fresh Jacobian
            done = solve_slab(solver, t, min(dt, t_end - t), jacobian_dt, start_slab, jump, rules)
            step, jacobian_dt = done.step, done.jacobian_dt
            take_end(prob)
            t += step
            n += 1
            if not fixed_dt:
                dt = next_length(step, done.jump, tol, prob.q + 1, dt0, dt_max, prob.scene.time.dt_ratio)
            yield SlabResult.accepted(t, done, min_concentration(prob), n, dt)
    finally:
        solver.destroy()
