"""What a scene file may say: every section and key with its default, meaning, unit and
allowed values, in one place. ``gelfem.scene`` parses and validates against it (its bounds
and choices), ``gelfem.reference`` prints it as the scene reference (`gelfem
scene-reference`). No dolfinx here.

Each key is a frozen-dataclass field whose ``metadata`` holds ``doc`` (what it means),
``unit``, and where they apply ``bounds`` (lo, hi: finite and inside; a lower bound of 0
allows 0), ``note`` (said after the unit when a value is out of bounds), ``choices`` (the
values allowed) or ``allowed`` (the rule in words, checked by a validator of ``scene``),
``default_text`` (the default in words where it is not a value).
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields
from typing import Any

from .waveforms import WAVEFORMS


class SceneError(ValueError):
    """A scene value that is not allowed; the message names the key."""


def key(default=MISSING, doc: str = "", unit: str = "", **meta):
    """A scene key: its default, meaning and unit (``meta``: bounds, note, choices, allowed)."""
    return field(default=default, metadata={"doc": doc, "unit": unit, **meta})


@dataclass(frozen=True)
class Species:
    name: str = key(doc="name of the mobile ion (1-16 letters, digits, _ + -), e.g. Na", allowed="a name")
    z: int = key(doc="valence", bounds=(-8, 8))
    D: float = key(doc="diffusivity", unit="m^2/s", bounds=(1e-30, 1.0))
    stoichiometry: float | None = key(
        None,
        "ions per formula unit of the bath salt; needed for every species unless they are one "
        "binary salt (the formula unit must be electroneutral)",
        bounds=(1e-6, 100.0),
        note="(ions per formula unit of the bath salt)",
    )


SHAPES = ("box", "sphere", "cylinder", "strip")
SYMMETRIES = {1: ("none", "half"), 2: ("none", "half", "quarter"), 3: ("none", "half", "quarter", "eighth")}


@dataclass(frozen=True)
class Geometry:
    dim: int = key(2, "space dimension", choices=(1, 2, 3))
    bath: tuple[float, ...] = key(
        (0.015, 0.015), "bath side lengths, one per dimension", "m", bounds=(1e-9, 10.0)
    )
    shape: str = key(
        "box",
        "the gel's shape, centred in the bath: box, sphere (a disk in 2D), cylinder (axis z; its "
        "cross-section, a disk, in 2D) or strip (a thin plate, length along x, thickness along y)",
        choices=SHAPES,
    )
    gel: tuple[float, ...] = key(
        (0.005, 0.005),
        "the gel's extents (each smaller than the bath's side along it): box: side lengths, one per "
        "dimension; sphere: [diameter]; cylinder: [diameter, length] (2D: [diameter] or both); "
        "strip: [length, thickness] (2D) or [length, thickness, width] (3D)",
        "m",
        bounds=(1e-9, 10.0),
        default_text="box [0.005, 0.005]; sphere [0.005]; cylinder [0.005, 0.005]; strip [0.005, "
        "0.0005] (3D [0.005, 0.0005, 0.0025])",
    )
    symmetry: str = key(
        "quarter",
        "the part of the domain that is meshed (symmetry planes x = 0, then y = 0, then z = 0)",
        choices=("none", "half", "quarter", "eighth"),
        allowed="none, half (every dim), quarter (dim 2, 3), eighth (dim 3)",
    )
    interface_size: float | None = key(
        None,
        "first cell at the gel/bath interface (default: the smallest Debye length / 4)",
        "m",
        bounds=(1e-12, 10.0),
    )
    bulk_size: float | None = key(
        None,
        "largest cell (default: the smallest gel side / 25; gel-only mesh / 50)",
        "m",
        bounds=(1e-12, 10.0),
    )
    growth: float = key(1.15, "geometric growth of the cells away from the interface", allowed="(1, 3]")
    cells: str = key(
        "quad",
        "quad (hex in 3D; tensor product) or simplex cells of the box; the other shapes are "
        "meshed with simplices (quad: Gmsh recombines them in 2D, splits each tetrahedron into "
        "four hexahedra in 3D), a geometry.geo script chooses its own",
        choices=("simplex", "quad", "hex"),
    )
    mesh: str | None = key(
        None,
        "an existing Gmsh .msh file instead of building the shape (its physical groups named or "
        "numbered as in the mesh physical groups below; at least gel and bath); relative to the "
        "scene file",
        allowed="a .msh file",
        default_text="(none: the shape is built)",
    )
    geo: str | None = key(
        None,
        "the user's own Gmsh script (.geo) instead of the shape, meshed by gelfem: physical groups "
        "named gel, bath, interface, outer (and symmetry where it has symmetry planes; further names "
        "are kept); the Debye grading (interface_size, bulk_size, growth) is added as its background "
        "field unless the script sets its own; geometry.gel are then the sides of the box around "
        "the script's gel (probe points, length scale); relative to the scene file",
        allowed="a .geo file",
        default_text="(none: the shape is built)",
    )


# Physical groups of the meshes: name -> (tag, meaning). `gelfem mesh` writes them with both;
# geometry.mesh files may carry either (a name wins), geometry.geo scripts name them.
MESH_GROUPS = {
    "gel": (1, "cells of the gel"),
    "bath": (2, "cells of the bath"),
    "interface": (11, "facets between gel and bath"),
    "outer": (12, "facets of the bath's outer boundary (the far bath values are held there)"),
    "symmetry": (13, "facets on the symmetry planes (geometry.symmetry)"),
}
GEL_ONLY_GROUPS = {
    "gel": MESH_GROUPS["gel"],
    "surface": (12, "facets of the gel in contact with the bath (its Donnan values are held there)"),
    "symmetry": MESH_GROUPS["symmetry"],
}
REQUIRED_GROUPS = ("gel", "bath", "interface", "outer")  # a geometry.geo script's (symmetry if cut)
FURTHER_GROUPS_FROM = 101  # tags given to a script's further named groups (electrodes, ...)


@dataclass(frozen=True)
class Gel:
    fixed_charge: float = key(
        2.0,
        "bound anions (valence -1) of the gel equilibrated in the initial bath; 0: an uncharged gel",
        "mol/m^3",
        bounds=(0.0, 1e5),
        note="(pure water is 5.5e4 mol/m^3)",
    )
    shear_modulus: float = key(
        1.0e4, "network shear modulus G of the prepared state", "Pa", bounds=(1e-6, 1e11)
    )
    network: str = key(
        "neo-hookean",
        "network energy: neo-hookean G/2 (I1 - 3 - 2 ln J) or flory-rehner G/2 (I1 - 3 - ln J)",
        choices=("neo-hookean", "flory-rehner"),
    )
    chi: float = key(
        0.5, "Flory-Huggins interaction parameter", bounds=(-10.0, 10.0), note="(Flory-Huggins parameter)"
    )
    polymer_fraction: float = key(
        0.02, "polymer volume fraction of the prepared (stress-free) state", allowed="(0, 1)"
    )
    solvent_molar_volume: float = key(
        1.8e-5, "molar volume of the solvent (water)", "m^3/mol", bounds=(1e-7, 1e-1)
    )
    poisson_ratio: float = key(
        0.3, "small-strain Poisson ratio of the drained network (DE lattice, mechanics)", allowed="(-1, 0.5)"
    )
    permeability: float = key(
        1.0e-14,
        "Darcy permeability k of the solvent in the gel (porous-media level, mechanics.solvent = darcy)",
        "m^4/(N s)",
        bounds=(1e-30, 1.0),
        note="(Darcy k = intrinsic permeability / viscosity)",
    )


@dataclass(frozen=True)
class Bath:
    salt_initial: float = key(
        2.0,
        "salt before t = 0, per formula unit (1 mM CaCl2 = 1 mM Ca2+ + 2 mM Cl-)",
        "mol/m^3",
        bounds=(1e-6, 1e5),
    )
    salt: float = key(1.0, "salt after t = 0, per formula unit", "mol/m^3", bounds=(1e-6, 1e5))
    transport: str | None = key(
        None,
        "stirred (the far bath's composition up to the gel's surface: Donnan values there) or "
        "diffusion (the bath at rest on the mesh, its ions diffusing)",
        choices=("stirred", "diffusion"),
        default_text="the level's own: stirred on the gel-only levels, diffusion on the gel + bath ones",
    )
    unstirred_layer: float | None = key(
        None,
        "a bath on the mesh: the old bath left at the gel's surface when the bath is exchanged "
        "at t = 0 (nodes closer to the gel than this keep their state); beyond it the new bath",
        "m",
        bounds=(0.0, 10.0),
        default_text="1e-6 on the Debye-resolved levels with a Darcy solvent (an exchange up to "
        "the surface drives an electro-osmotic flash in the double layer), 0 otherwise",
    )
    other_face: str | None = key(
        None,
        "a second bath on this outer face of the bath's box (geometry.symmetry = none): a "
        "membrane between two baths; the bath's far values (salt_initial, salt) hold on the "
        "other outer faces, this face holds other_salt at zero net current (its potential "
        "floats: the membrane potential)",
        choices=("x-", "x+", "y-", "y+", "z-", "z+"),
        default_text="none (one bath)",
    )
    other_salt: float | None = key(
        None,
        "salt of the second bath (on other_face), per formula unit, before and after t = 0",
        "mol/m^3",
        bounds=(1e-6, 1e5),
        default_text="none (one bath)",
    )
    other_pressure: float = key(
        0.0,
        "hydrostatic pressure of the second bath (on other_face) above the first's, held in the "
        'solvent\'s chemical potential on that face (mechanics.solvent = "darcy"): it drives '
        "the solvent through the membrane (before and after t = 0)",
        "Pa",
        bounds=(-1e9, 1e9),
    )
    other_current: float = key(
        0.0,
        "current density through the membrane towards the second bath, leaving the cell through "
        "other_face, before and after t = 0 (the Debye-resolved levels; 0: the open-circuit "
        "membrane potential)",
        "A/m^2",
        bounds=(-1e6, 1e6),
    )


@dataclass(frozen=True)
class Physics:
    temperature: float = key(293.0, "temperature", "K", bounds=(1.0, 1e4))
    relative_permittivity: float = key(80.0, "relative permittivity of the solvent", bounds=(1.0, 1e4))
    permittivity_scaling: float = key(
        1.0,
        "> 1 widens the Debye layer by its square root on purpose (reported, never silent)",
        bounds=(1e-6, 1e20),
        note="(Debye length widened by its square root)",
    )
    swell_fixed_charge: bool = key(True, "statistical model: dilute c_A by swelling (false: hold c_A0)")


STEADY_LIMIT = 1e7  # s: time.end = "steady" runs at most this long by default


@dataclass(frozen=True)
class Time:
    end: float = key(
        500.0,
        'end time; "steady": until every history quantity of the gel changes by less than '
        "steady_tolerance per e-folding of time (at most steady_limit)",
        "s",
        bounds=(1e-15, 1e12),
    )
    scheme: str = key(
        "dG1",
        "space-time scheme: dG0 (backward Euler), dG1 (3rd order at slab ends), dG2",
        choices=("dG0", "dG1", "dG2"),
    )
    dt_initial: float = key(
        1e-3, "first slab length (every slab's with adaptive = false)", "s", bounds=(1e-18, 1e12)
    )
    dt_max: float | None = key(
        None, "longest slab", "s", bounds=(1e-18, 1e12), default_text="the larger of 100 s and time.end / 10"
    )
    tolerance: float = key(
        2e-3, "target jump of ln c (or c~) at a slab start: the local error indicator", bounds=(1e-12, 10.0)
    )
    max_slabs: int = key(
        2000, "most slabs of a run: a guard (a run stopped there exits 3)", bounds=(1, 10**7)
    )
    adaptive: bool = key(True, "false: equal slabs of dt_initial (reproducible sequences)")
    # every new slab length costs an LU factorisation: a larger factor means fewer of them and
    # more slabs shorter than the ideal length (measured, 2D Darcy swelling gel: 4 against 2,
    # 20 against 35 factorisations, 97 against 70 slabs, 12 % less time; the runs' histories
    # agree to 7.5e-4 of their change)
    dt_ratio: int = key(
        2, "slab lengths are dt_initial * dt_ratio^k (4 suits long consolidations)", bounds=(2, 16)
    )
    steady: bool = key(False, 'run until the steady state (what end = "steady" sets), at most to end')
    steady_tolerance: float = key(
        1e-3,
        'end = "steady": the largest change per e-folding of time, relative to its change so far, '
        "of every gel quantity in history.csv",
        bounds=(1e-9, 0.5),
    )
    steady_limit: float = key(STEADY_LIMIT, 'end = "steady": the time cap', "s", bounds=(1e-15, 1e12))

    @property
    def longest(self) -> float:
        """The longest slab: ``dt_max``, or by default the larger of 100 s and end / 10."""
        return self.dt_max if self.dt_max is not None else max(100.0, self.end / 10)


@dataclass(frozen=True)
class Numerics:
    variable: str = key(
        "log",
        "unknown of the ions: log (positive by construction) or concentration",
        choices=("log", "concentration"),
    )
    degree: int = key(1, "polynomial degree of the fields (P1 or P2)", choices=(1, 2))
    displacement_degree: int | None = key(
        None,
        "the displacement's degree on a deforming level; 2 with P1 elsewhere is the stable "
        "(Taylor-Hood-like) pair for a Darcy solvent, no stabilisation needed",
        choices=(1, 2),
        default_text="numerics.degree",
    )
    solver: str = key(
        "lu",
        "lu (MUMPS), iterative (FGMRES + fieldsplit) or kronecker (dG1 Debye-resolved levels: "
        "GMRES + one spatial LU); each level lists those it takes",
        choices=("lu", "iterative", "kronecker"),
    )
    coupling: str = key(
        "monolithic",
        "monolithic, or staggered (chemo-electric only: Poisson then Nernst-Planck, a demonstration "
        "of failure)",
        choices=("monolithic", "staggered"),
    )
    lumped: bool = key(True, "vertex quadrature for the mass and charge terms")
    reuse_factorisation: bool = key(True, "modified Newton: keep the LU factors (slabs and the equilibrium)")
    predictor: bool = key(True, "gel + bath levels: Newton starts from the last slab continued")
    # Newton stops (PETSc SNES: any one suffices). The residual norm is not uniform across the
    # Debye-layer rows (tiny cells): for slabs far below 1 ms (the double layer relaxing right
    # after the bath exchange) 1e-11 stops far from the solution; use 1e-14 / 1e-12 / 1e-12
    # there (the runner warns). Adaptive runs from 1 ms on are converged with the defaults. A
    # level without the double layer keeps them: its round-off floor is ~1e-11 (runner warns).
    newton_rtol: float = key(1e-10, "Newton stop: relative residual", bounds=(1e-300, 1.0))
    newton_atol: float = key(1e-11, "Newton stop: absolute residual", bounds=(1e-300, 1.0))
    newton_stol: float = key(1e-9, "Newton stop: relative size of the last update", bounds=(1e-300, 1.0))
    newton_max_it: int = key(25, "most Newton iterations of one solve", bounds=(1, 1000))
    # porous-media level: c of the pressure stabilisation d_t (c h^2/M Grad m) . Grad q of its
    # P1-P1 pair (1/4 is Aguilar et al.'s monotone value in 1D). It bounds the iterative
    # solver's counts under refinement and costs the early transient an O(c h) solvent volume
    pressure_stabilisation: float = key(
        0.0,
        "porous-media: c of the pressure stabilisation d_t (c h^2/M Grad m) (0: off)",
        bounds=(0.0, 100.0),
        note="(c of c h^2 / M; 1/4 is the monotone value)",
    )
    petsc: tuple[tuple[str, Any], ...] = key(
        (), "table [numerics.petsc] of extra PETSc options (no dash, no prefix), merged over the defaults"
    )

    @property
    def factor_package(self) -> str:
        """The LU package asked of PETSc: MUMPS unless ``petsc`` names another (in lower case:
        the parser writes it so)."""
        return str(dict(self.petsc).get("pc_factor_mat_solver_type", "mumps"))


SOLVENT_MODELS = ("instant", "darcy")


@dataclass(frozen=True)
class Mechanics:
    boundary: str = key(
        "free",
        "free (symmetry planes only), walls (gel faces x = +-gel/2 on frictionless walls), clamped "
        "(both glued) or clamped-end (the face x = -gel/2 glued, e.g. a strip's end; geometry.symmetry "
        "none)",
        choices=("free", "walls", "clamped", "clamped-end"),
    )
    couple_ions: bool = key(True, "false: only eigen_pressure loads the gel (verification)")
    eigen_pressure: float = key(
        0.0, "prescribed pressure, with couple_ions = false", "Pa", bounds=(-1e9, 1e9)
    )
    solvent: str = key(
        "instant",
        "instant (quasi-static: trapped ions swell the gel at t = 0+) or darcy (the solvent permeates "
        "the gel with gel.permeability)",
        choices=SOLVENT_MODELS,
    )
    maxwell_stress: bool = key(
        False,
        "true: the electric (Maxwell) stress eps (E E - |E|^2 I / 2) of the resolved potential "
        "joins the momentum balance (chemo-electro-mechanical)",
    )


@dataclass(frozen=True)
class Discrete:
    beam: str = key(
        "euler-bernoulli", "beam theory of the lattice", choices=("euler-bernoulli", "timoshenko")
    )
    damping: float = key(
        0.9,
        "fraction of the lowest mode's critical damping (relaxation)",
        bounds=(1e-6, 10.0),
        note="(fraction of the critical damping; 1 is critical)",
    )
    chem_steps: int = key(40, "chemical steps from t = 0 to time.end (log spaced)", bounds=(1, 10**5))
    coupling_tolerance: float = key(
        1e-9, "relative volume change that ends the chemo-mechanical passes of a step", allowed="> 0"
    )
    coupling_passes: int = key(
        1,
        "most chemo-mechanical passes per step (1: staggered, the geometry lags a step)",
        allowed="1 to 1000",
    )
    dt_factor: float = key(0.5, "mechanical step as a fraction of the critical step", allowed="(0, 1)")


@dataclass(frozen=True)
class Auto:
    tolerance: float = key(1e-2, 'relative error that model = "auto" may leave out', allowed="> 0")
    times: tuple[float, ...] = key(
        (),
        "the times the kinetics are asked about (ask = kinetics, deformation or actuation): the estimates "
        "take their largest error over them; an equilibrium question ignores them",
        "s",
        bounds=(1e-15, 1e12),
        default_text="the scene's run, log spaced from time.dt_initial to time.end",
    )
    verify: bool = key(
        False,
        "after the chosen level runs, run the next level up on a coarse mesh and loose tolerance "
        "and report the measured difference (model_choice.verified_error); warn (exit 0) when it "
        "exceeds auto.tolerance",
    )


@dataclass(frozen=True)
class Output:
    xdmf: bool = key(True, "write the fields (fields.xdmf/.h5; particles.xdmf for the DE level)")
    png: bool = key(True, "write the pictures (fields.png, history.png, ...)")
    every: int = key(
        1, "write the fields every n-th slab (0: only the first and the last)", bounds=(0, 10**9)
    )
    checkpoint_every: int = key(
        25, "checkpoint (for --resume) every n-th slab or step (0: only when stopped)", bounds=(0, 10**9)
    )
    checkpoint_seconds: float = key(
        0.0,
        "also checkpoint after this much wall time (0: off; such a resume repeats the run only to "
        "the Newton tolerance)",
        "s",
        bounds=(0.0, 1e9),
    )


ELECTRODE_KINDS = ("blocking", "reversible")


@dataclass(frozen=True)
class Electrode:
    boundary: str = key(
        doc="where it is: an outer face of the bath's box, x-, x+, y-, y+, z-, z+ (not a symmetry "
        "plane), or a named group of a geometry.geo script / geometry.mesh file; it then takes "
        "none of the far-field bath values that `outer` holds",
        allowed="an outer face or a mesh group",
    )
    kind: str = key(
        doc="blocking: the potential psi = V(t) is held, no ion passes (its double layer forms "
        "in the bath); reversible: the current density i(t) flows in, carried by the ions, the "
        "bath's composition is held there and the potential is free (the only kind on the "
        'electroneutral levels, with bath.transport = "diffusion")',
        choices=ELECTRODE_KINDS,
    )
    waveform: str = key("step", "its programme: step, ramp, sine or table", choices=WAVEFORMS)
    amplitude: float = key(
        0.0,
        "step/ramp: the change, sine: the amplitude; volts (blocking) or A/m^2 into the cell (reversible)",
        "V or A/m^2",
        bounds=(-1e6, 1e6),
    )
    offset: float = key(0.0, "the value before start (and the sine's mean)", "V or A/m^2", bounds=(-1e6, 1e6))
    start: float = key(0.0, "when the step, ramp or sine begins", "s", bounds=(0.0, 1e12))
    ramp_time: float | None = key(
        None,
        "ramp: how long it rises (required with waveform = ramp)",
        "s",
        bounds=(1e-18, 1e12),
        default_text="(none)",
    )
    frequency: float | None = key(
        None,
        "sine: the frequency (required with waveform = sine)",
        "Hz",
        bounds=(1e-12, 1e15),
        default_text="(none)",
    )
    table: tuple[tuple[float, float], ...] = key(
        (),
        "table: [[t, value], ...], times increasing from t >= 0, linear between the points and "
        "constant beyond them (required with waveform = table)",
        "s, V or A/m^2",
        allowed="at least 2 points [t, value]",
        default_text="(none)",
    )
    name: str | None = key(
        None,
        "its name in history.csv and summary.json",
        allowed="1-16 letters, digits, _ or -",
        default_text="electrode<k> (k its place in the list)",
    )


SECTIONS = {
    "geometry": Geometry,
    "gel": Gel,
    "bath": Bath,
    "physics": Physics,
    "time": Time,
    "numerics": Numerics,
    "mechanics": Mechanics,
    "discrete": Discrete,
    "output": Output,
    "auto": Auto,
}
ASK_ITEMS = ("equilibrium", "kinetics", "deformation", "double_layer", "actuation")  # actuation: the
# deformation under [[electrodes]]


def _bounds() -> tuple[dict, dict]:
    """(BOUNDS, INT_BOUNDS) from the keys' metadata: "section.key" -> (lo, hi, unit and note)
    for numbers, (lo, hi) for integers."""
    real, whole = {}, {}
    for section, cls in (*SECTIONS.items(), ("species", Species), ("electrodes", Electrode)):
        for f in fields(cls):
            lo_hi = f.metadata.get("bounds")
            if lo_hi is None:
                continue
            if str(f.type) == "int":
                whole[f"{section}.{f.name}"] = lo_hi
            else:
                text = f"{f.metadata['unit']} {f.metadata.get('note', '')}".strip()
                real[f"{section}.{f.name}"] = (*lo_hi, text)
    return real, whole


# Physical bounds: beyond them the numbers overflow (Debye lengths of 0, infinite cells) or
# describe no gel in water; each message names the key and the allowed range.
BOUNDS, INT_BOUNDS = _bounds()


def choices(dotted: str) -> tuple:
    """The values allowed for "section.key" (its metadata)."""
    section, _, name = dotted.partition(".")
    return next(f.metadata["choices"] for f in fields(SECTIONS[section]) if f.name == name)
