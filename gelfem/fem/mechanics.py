"""The displacement part of the chemo-electro-mechanical model: material data, boundary
conditions, the residual of one temporal copy, and gel integrals (swelling ratio, fixed charge).

Transport is Lagrangian: ions move with the mesh (the network in the gel; in the bath the
mesh motion is a smooth extension, and ions carried by it are conserved too), so the
pulled-back Nernst-Planck equations have no convective term and every amount J c is exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .. import compat
from ..geometry.box import GROUPS
from ..theory.donnan import bath_concentrations
from ..theory.swelling import BathIons, Material, prestretch
from . import mech_forms, probes
from .mesh import facets_at
from .npp_forms import concentration

# bath mesh-motion stiffness relative to the gel's shear modulus, for the largest cells;
# smaller cells are stiffer by (V_max/V)^STIFFENING (Jacobian-based stiffening, Tezduyar), so
# the tiny cells at the gel's corners move almost rigidly instead of taking the corner
# singularity of a harmonic extension (which inverts them: Newton then diverges). Exponent 1
# also makes the thin Debye-layer cells a stiff skin (the gel's corner then deviates 1e-3 from
# a homogeneous stretch); 0.5 keeps that below 2e-5 and still converges.
KAPPA_RELATIVE = 1e-6
STIFFENING = 0.5


@dataclass
class MechData:
    material: Material
    prestretch: float
    p_ref: float  # Pa, R T c_ref
    kappa: object  # DG0: nondimensional bath extension stiffness per cell
    bath: list  # Constants: nondimensional bath concentration per species
    couple_ions: bool
    eigen_pressure: object  # Constant: prescribed pi / p_ref (couple_ions = false)
    boundary: str


def setup(scene, mesh, scales) -> MechData:
    mat = Material.from_scene(scene)
    l0 = prestretch(mat, scene.gel.fixed_charge, BathIons.from_scene(scene))
    p_ref = scales.pressure
    cb = bath_concentrations(scene.species, scene.bath.salt_initial)
    bath = [fem.Constant(mesh, PETSc.ScalarType(c / scales.concentration)) for c in cb]
    m = scene.mechanics
    eigen = fem.Constant(mesh, PETSc.ScalarType(m.eigen_pressure / p_ref))
    kappa = cell_volumes(mesh)
    largest = mesh.comm.allreduce(float(kappa.x.array.max(initial=0.0)), op=MPI.MAX)
    kappa.x.array[:] = KAPPA_RELATIVE * mat.shear_modulus / p_ref * (largest / kappa.x.array) ** STIFFENING
    kappa.x.scatter_forward()
    return MechData(mat, l0, p_ref, kappa, bath, m.couple_ions, eigen, m.boundary)


def cell_volumes(mesh):
    """DG0 function holding each cell's volume (m^dim)."""
    V0 = compat.function_space(mesh, compat.element("DG", compat.cell_name(mesh), 0))
    vol = fem.Function(V0)
    vol.x.array[:] = probes.assembled_array(compat.form(ufl.TestFunction(V0) * ufl.dx(domain=mesh)))
    return vol


def set_bath(md: MechData, species, salt: float, c_ref: float) -> None:
    for const, c in zip(md.bath, bath_concentrations(species, salt)):
        const.value = c / c_ref


def pullback(U, prob):
    """Pull-back of one copy: ``U`` split by name (dict) or a Function of the layout."""
    return prob.pullback(U if isinstance(U, dict) else prob.split(U))


def residual(U, V, prob, dx):
    """Balance of the gel and mesh motion of the bath for one copy split by name (not yet
    scaled)."""
    from .blocks import ion_fields

    md, L, dim = prob.mech, prob.data.length, prob.nd
    d, v = U["d"], V["d"]
    F = mech_forms.deformation_gradient(d, L, dim)
    P_net = mech_forms.network_stress(F, md.material, md.prestretch, md.p_ref, dim)
    if md.couple_ions:
        cs = [concentration(U[f], prob.data.variable) for f in ion_fields(prob.scene)]
        pressure = mech_forms.osmotic_pressure(cs, md.bath)
    else:
        pressure = md.eigen_pressure
    return mech_forms.gel_balance(F, P_net, pressure, v, L, dx(GROUPS["gel"])) + mech_forms.mesh_motion(
        d, v, md.kappa, L, dx(GROUPS["bath"])
    )


def dirichlet(prob, space, copies: int) -> list:
    """d = 0 on `outer`; normal component 0 on each symmetry plane; on the gel faces normal to
    x (x = +-gel/2, the one in the domain): boundary = "walls" fixes the normal component
    (frictionless walls), "clamped" every component (glued)."""
    smesh = prob.smesh
    fdim = smesh.mesh.topology.dim - 1
    zero = PETSc.ScalarType(0.0)
    every = range(prob.nd)
    groups = [(smesh.facet_tags.find(GROUPS["outer"]), every)]
    groups += [(facets_at(smesh, GROUPS["symmetry"], i, 0.0), [i]) for i in every]
    if prob.mech.boundary in ("walls", "clamped"):
        half = prob.scene.geometry.gel[0] / 2
        faces = np.concatenate([facets_at(smesh, GROUPS["interface"], 0, s * half) for s in (1, -1)])
        groups.append((faces, every if prob.mech.boundary == "clamped" else [0]))
    bcs = []
    for j in range(copies):
        for facets, comps in groups:
            for i in comps:
                sub = compat.sub(space, j * prob.nf + prob.layout.offset("d") + i)
                # on every rank, also with no local facets: locating dofs is collective
                dofs = compat.locate_dofs_topological(sub, fdim, np.asarray(facets, np.int32))
                bcs.append(fem.dirichletbc(zero, dofs, sub))
    return bcs


def gel_forms(prob, dx):
    """Compiled forms of one state w1: gel volume now and in the reference, fixed charge in
    the deformed gel (int c_A dv = int (c_A0/J) J dV)."""
    gel = dx(GROUPS["gel"])
    J = pullback(prob.w1, prob).J
    one = fem.Constant(prob.smesh.mesh, PETSc.ScalarType(1.0))
    c_fix = prob.fixed / J
    return {
        "volume": compat.form(J * gel),
        "volume0": compat.form(one * gel),
        "fixed_charge": compat.form(c_fix * J * gel),
        "fixed_charge0": compat.form(prob.fixed * gel),
    }


def homogeneous_guess(prob, stretch: float) -> None:
    """Displacement of a homogeneous isotropic stretch of the gel, extended into the bath by
    factors that fall linearly to zero at the outer boundary: the statistical theory's state
    as Newton's start (exact in the gel, zero on `outer`)."""
    x = compat.dof_coordinates(prob.W1)[:, : prob.nd]
    a = np.array(prob.scene.geometry.gel) / 2
    b = np.array(prob.scene.geometry.bath) / 2
    fall = np.clip((b - np.abs(x)) / (b - a), 0.0, 1.0)  # 1 over the gel's span
    arr = prob.w1.x.array.reshape(-1, prob.nf)
    for i in range(prob.nd):
        own = (stretch - 1.0) * np.clip(x[:, i], -a[i], a[i])
        others = np.prod(np.delete(fall, i, axis=1), axis=1) if prob.nd > 1 else 1.0
        arr[:, prob.layout.offset("d") + i] = own * fall[:, i] * others / prob.data.length
    prob.w1.x.scatter_forward()
