"""Scene files: TOML (SI units, 1 mol/m^3 = 1 mM) parsed into frozen, validated dataclasses.

No dolfinx here. Every bad value raises :class:`SceneError` with one line naming the key
and what is allowed; the command line turns it into exit status 2.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

MODELS = ("statistical", "electroneutral", "porous-media", "chemo-electric", "chemo-electro-mechanical",
          "discrete-element", "auto")
# (the built-in levels; ``gelfem.levels`` is the registry that validation reads)
ASK_ITEMS = ("equilibrium", "kinetics", "deformation", "double_layer")
SYMMETRIES = {1: ("none", "half"), 2: ("none", "half", "quarter"), 3: ("none", "half", "quarter", "eighth")}


class SceneError(ValueError):
    """A scene value that is not allowed; the message names the key."""


@dataclass(frozen=True)
class Species:
    name: str
    z: int          # valence
    D: float        # diffusivity, m^2/s
    stoichiometry: float | None = None  # ions per formula unit of the bath salt (None: binary salt)


@dataclass(frozen=True)
class Geometry:
    dim: int = 2
    bath: tuple[float, ...] = (0.015, 0.015)   # side lengths, m
    gel: tuple[float, ...] = (0.005, 0.005)    # side lengths, m, centred in the bath
    symmetry: str = "quarter"
    interface_size: float | None = None        # first cell at the interface, m (None: Debye/4)
    bulk_size: float | None = None             # largest cell, m (None: smallest gel side / 25)
    growth: float = 1.15                       # geometric growth of cells away from the interface
    cells: str = "quad"                        # "quad" (hex in 3D; tensor product) or "simplex"
    mesh: str | None = None                    # an existing .msh file instead of building one


@dataclass(frozen=True)
class Gel:
    fixed_charge: float = 2.0            # mol/m^3 of bound anions (valence -1) in the initial bath state
    shear_modulus: float = 1.0e4         # Pa, network shear modulus G of the prepared state
    network: str = "neo-hookean"         # "neo-hookean" G/2 (I1-3-2 ln J) | "flory-rehner" G/2 (I1-3-ln J)
    chi: float = 0.5                     # Flory-Huggins interaction parameter
    polymer_fraction: float = 0.02       # polymer volume fraction of the prepared (stress-free) state
    solvent_molar_volume: float = 1.8e-5 # m^3/mol (water)
    poisson_ratio: float = 0.3           # small-strain nu of the drained network (DE lattice, mechanics)
    permeability: float = 1.0e-14        # m^4/(N s), Darcy k of the solvent (porous-media level)


@dataclass(frozen=True)
class Bath:
    salt_initial: float = 2.0  # mol/m^3 of the salt's formula unit before t = 0 (1 mM CaCl2 =
    salt: float = 1.0          # 1 mM Ca2+ + 2 mM Cl-); after t = 0


@dataclass(frozen=True)
class Physics:
    temperature: float = 293.0
    relative_permittivity: float = 80.0
    permittivity_scaling: float = 1.0  # >1 widens the Debye layer by sqrt(scaling): reported, never silent
    swell_fixed_charge: bool = True    # statistical model: dilute c_A by swelling (False: hold c_A0)


@dataclass(frozen=True)
class Time:
    end: float = 500.0
    scheme: str = "dG1"
    dt_initial: float = 1e-3
    dt_max: float = 100.0
    tolerance: float = 2e-3           # target jump of log c (or c~) at a slab start (local error)
    max_slabs: int = 400
    adaptive: bool = True             # false: equal slabs of dt_initial (reproducible sequences)


@dataclass(frozen=True)
class Numerics:
    variable: str = "log"             # "log" (positivity) or "concentration"
    degree: int = 1
    solver: str = "lu"                # "lu" (MUMPS) or "iterative" (GMRES + ASM/ILU)
    coupling: str = "monolithic"      # "staggered" only as a demonstration of failure
    lumped: bool = True               # vertex quadrature for mass and charge terms
    reuse_factorisation: bool = True  # modified Newton: keep the slab LU across iterations/slabs
    # Newton stops (PETSc SNES: any one suffices). The residual norm is not uniform across the
    # Debye-layer rows (tiny cells): for slabs far below 1 ms (the double layer relaxing right
    # after the bath exchange) 1e-11 stops far from the solution; use 1e-14 / 1e-12 / 1e-12
    # there (the runner warns). Adaptive runs from 1 ms on are converged with the defaults.
    newton_rtol: float = 1e-10
    newton_atol: float = 1e-11
    newton_stol: float = 1e-9         # relative size of the last Newton update
    newton_max_it: int = 25
    petsc: tuple[tuple[str, Any], ...] = ()   # extra PETSc options, applied after the defaults


@dataclass(frozen=True)
class Mechanics:
    boundary: str = "free"            # "free" (symmetry planes only), "walls" (gel faces x = +-gel/2 on
                                      # frictionless walls) or "clamped" (those faces glued)
    couple_ions: bool = True
    eigen_pressure: float = 0.0       # Pa, prescribed pressure (for verification with couple_ions = false)


@dataclass(frozen=True)
class Discrete:
    beam: str = "euler-bernoulli"
    damping: float = 0.9              # fraction of the lowest mode's critical damping (relaxation)
    chem_steps: int = 40
    coupling_tolerance: float = 1e-9  # relative volume change that ends the chemo-mechanical passes
    coupling_passes: int = 1          # most passes per chemical step (1: staggered, the geometry lags
                                      # a step; more passes converge the coupling, ~0.2 s each)
    dt_factor: float = 0.5            # mechanical step as a fraction of the critical step


@dataclass(frozen=True)
class Auto:
    tolerance: float = 1e-2           # relative error that model = "auto" may leave out


@dataclass(frozen=True)
class Output:
    xdmf: bool = True
    png: bool = True
    every: int = 1                    # write fields every n-th slab (0: only first and last)


@dataclass(frozen=True)
class Scene:
    model: str
    geometry: Geometry = field(default_factory=Geometry)
    gel: Gel = field(default_factory=Gel)
    bath: Bath = field(default_factory=Bath)
    species: tuple[Species, ...] = (Species("Na", 1, 1e-7), Species("Cl", -1, 1e-7))
    physics: Physics = field(default_factory=Physics)
    time: Time = field(default_factory=Time)
    numerics: Numerics = field(default_factory=Numerics)
    mechanics: Mechanics = field(default_factory=Mechanics)
    discrete: Discrete = field(default_factory=Discrete)
    output: Output = field(default_factory=Output)
    auto: Auto = field(default_factory=Auto)
    ask: tuple[str, ...] | None = None   # what the user wants answered (model = "auto")
    source: str = "<scene>"

    def with_(self, **sections) -> "Scene":
        """A copy with whole sections or sub-keys replaced: ``scene.with_(time={"end": 1.0})``."""
        new = {}
        for key, value in sections.items():
            old = getattr(self, key)
            new[key] = replace(old, **value) if isinstance(value, dict) else value
        return validate(replace(self, **new))


# ---------------------------------------------------------------- parsing
_SECTIONS = {"geometry": Geometry, "gel": Gel, "bath": Bath, "physics": Physics, "time": Time,
             "numerics": Numerics, "mechanics": Mechanics, "discrete": Discrete, "output": Output,
             "auto": Auto}


def _type_name(t) -> str:
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(t, str(t))


def _coerce(key: str, value, default, annotation: str):
    """Check one value against the type of its default / annotation."""
    if "tuple[float" in annotation:
        if not isinstance(value, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                   for v in value):
            raise SceneError(f"{key}: must be a list of numbers (m), got {value!r}")
        return tuple(float(v) for v in value)
    if "tuple[tuple" in annotation:
        if not isinstance(value, dict):
            raise SceneError(f"{key}: must be a table of PETSc options, got {value!r}")
        return tuple(sorted((str(k), v) for k, v in value.items()))
    if annotation.startswith("float") or isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"{key}: must be a number, got {value!r}")
        return float(value)
    if annotation.startswith("bool"):
        if not isinstance(value, bool):
            raise SceneError(f"{key}: must be true or false, got {value!r}")
        return value
    if annotation.startswith("int"):
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{key}: must be an integer, got {value!r}")
        return value
    if annotation.startswith("str"):
        if not isinstance(value, str):
            raise SceneError(f"{key}: must be a string, got {value!r}")
        return value
    return value


def _section(name: str, cls, table) -> Any:
    if not isinstance(table, dict):
        raise SceneError(f"[{name}]: must be a table")
    known = {f.name: f for f in fields(cls)}
    kwargs = {}
    for key, value in table.items():
        if key not in known:
            raise SceneError(f"{name}.{key}: unknown key; allowed: {', '.join(known)}")
        f = known[key]
        default = f.default if f.default is not f.default_factory else None
        kwargs[key] = _coerce(f"{name}.{key}", value, default, str(f.type))
    return cls(**kwargs)


def _species(table) -> tuple[Species, ...]:
    if not isinstance(table, list) or not table:
        raise SceneError("species: must be a non-empty array of [[species]] tables")
    out = []
    for i, sp in enumerate(table):
        if not isinstance(sp, dict):
            raise SceneError(f"species[{i}]: must be a table with name, z, D")
        for key in sp:
            if key not in ("name", "z", "D", "stoichiometry"):
                raise SceneError(f"species[{i}].{key}: unknown key; allowed: name, z, D, stoichiometry")
        for key in ("name", "z", "D"):
            if key not in sp:
                raise SceneError(f"species[{i}].{key}: missing; each species needs name, z, D")
        name = _coerce(f"species[{i}].name", sp["name"], "", "str")
        z = _coerce(f"species[{i}].z", sp["z"], 0, "int")
        D = _coerce(f"species[{i}].D", sp["D"], 0.0, "float")
        n = sp.get("stoichiometry")
        n = None if n is None else _coerce(f"species[{i}].stoichiometry", n, 0.0, "float")
        out.append(Species(name, z, D, n))
    return tuple(out)


def parse(data: dict, source: str = "<scene>") -> Scene:
    """Build a validated :class:`Scene` from a TOML dictionary."""
    from . import levels
    if "model" not in data:
        raise SceneError(f"model: missing; allowed: {', '.join(levels.names())}")
    model = data["model"]
    if not isinstance(model, str):
        raise SceneError(f"model: must be a string; allowed: {', '.join(levels.names())}")
    levels.get(model)
    kwargs: dict[str, Any] = {"model": model, "source": source}
    for key, value in data.items():
        if key == "model":
            continue
        if key == "species":
            kwargs["species"] = _species(value)
        elif key == "ask":
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise SceneError(f"ask: must be a list of names from {', '.join(ASK_ITEMS)}, got {value!r}")
            kwargs["ask"] = tuple(value)
        elif key in _SECTIONS:
            kwargs[key] = _section(key, _SECTIONS[key], value)
        else:
            raise SceneError(f"{key}: unknown key; allowed: model, species, ask, {', '.join(_SECTIONS)}")
    geometry = kwargs.get("geometry")
    if geometry is not None and "dim" in data["geometry"]:
        dim = geometry.dim
        g = data["geometry"]
        # paper defaults cut to the dimension when not given
        kwargs["geometry"] = replace(
            geometry,
            bath=geometry.bath if "bath" in g else Geometry.bath[:1] * dim if dim != 2 else Geometry.bath,
            gel=geometry.gel if "gel" in g else Geometry.gel[:1] * dim if dim != 2 else Geometry.gel,
            symmetry=geometry.symmetry if "symmetry" in g else ("half" if dim == 1 else "quarter"))
    return validate(Scene(**kwargs))


def load(path: str | Path) -> Scene:
    """Read and validate a scene file."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"scene file: {path} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"scene file: {path} is not valid TOML ({err})") from None
    scene = parse(data, source=str(path.resolve()))
    if scene.geometry.mesh is not None and not Path(scene.geometry.mesh).is_absolute():
        mesh = (path.parent / scene.geometry.mesh).resolve()
        scene = replace(scene, geometry=replace(scene.geometry, mesh=str(mesh)))
    return scene


# ---------------------------------------------------------------- overrides
def override(scene: Scene, overrides: dict | None) -> Scene:
    """A copy with dotted keys replaced, checked like the file: ``{"bath.salt": 0.5,
    "output.png": False, "model": "statistical", "species": [{...}, ...]}``."""
    if not overrides:
        return scene
    top: dict[str, Any] = {}
    sections: dict[str, dict] = {}
    for key, value in overrides.items():
        head, _, rest = str(key).partition(".")
        if not rest:
            if head == "model":
                if not isinstance(value, str):
                    raise SceneError(f"model: must be a string, got {value!r}")
                top["model"] = value
            elif head == "species":
                top["species"] = _species(value)
            elif head in _SECTIONS and isinstance(value, dict):
                sections.setdefault(head, {}).update(value)
            else:
                raise SceneError(f"{key}: unknown key; allowed: model, species, "
                                 f"{', '.join(f'{s}.<key>' for s in _SECTIONS)}")
        elif head in _SECTIONS:
            sections.setdefault(head, {})[rest] = value
        else:
            raise SceneError(f"{key}: unknown key; allowed: model, species, "
                             f"{', '.join(f'{s}.<key>' for s in _SECTIONS)}")
    new = dict(top)
    if "model" in new:
        from . import levels
        levels.get(new["model"])
    for name, table in sections.items():
        cls = _SECTIONS[name]
        checked = _section(name, cls, table)      # names and types, like the file
        new[name] = replace(getattr(scene, name), **{k: getattr(checked, k) for k in table})
    return validate(replace(scene, **new))


# ---------------------------------------------------------------- validation
def check_charged_species(s: Scene) -> None:
    """Charged mobile species with both signs (Donnan, Poisson, electroneutrality)."""
    for i, sp in enumerate(s.species):
        if sp.z == 0:
            raise SceneError(f"species[{i}].z: mobile species must be charged (z != 0)")
    zs = [sp.z for sp in s.species]
    if not (any(z > 0 for z in zs) and any(z < 0 for z in zs)):
        raise SceneError("species.z: need at least one cation (z > 0) and one anion (z < 0)")
    _bath_ions(s.species)


def check_porous_media(s: Scene) -> None:
    """The porous-media level: symmetry planes hold the gel in place; free or walls."""
    g = s.geometry
    full = {1: "half", 2: "quarter", 3: "eighth"}[g.dim]
    if g.symmetry != full:
        raise SceneError(f"geometry.symmetry: the porous-media level needs {full!r} for dim = {g.dim} "
                         f"(symmetry planes hold the gel in place), got {g.symmetry!r}")
    _choice("mechanics.boundary (porous-media)", s.mechanics.boundary, ("free", "walls"))


def _positive(key: str, value: float, allow_zero: bool = False) -> None:
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise SceneError(f"{key}: must be {'>= 0' if allow_zero else '> 0'} and finite, got {value!r}")


def _choice(key: str, value, allowed) -> None:
    if value not in allowed:
        raise SceneError(f"{key}: {value!r} is not allowed; allowed: {', '.join(map(str, allowed))}")


def validate(s: Scene) -> Scene:
    g = s.geometry
    _choice("geometry.dim", g.dim, (1, 2, 3))
    for key, sides in (("geometry.bath", g.bath), ("geometry.gel", g.gel)):
        if len(sides) != g.dim:
            raise SceneError(f"{key}: needs {g.dim} side lengths for dim = {g.dim}, got {len(sides)}")
        for v in sides:
            _positive(key, v)
    for i, (b, gl) in enumerate(zip(g.bath, g.gel)):
        if not gl < b:
            raise SceneError(f"geometry.gel: side {i} ({gl} m) must be smaller than the bath side ({b} m), "
                             "the gel sits inside the bath")
    _choice("geometry.symmetry", g.symmetry, SYMMETRIES[g.dim])
    _choice("geometry.cells", g.cells, ("simplex", "quad", "hex"))
    if g.interface_size is not None:
        _positive("geometry.interface_size", g.interface_size)
    if g.bulk_size is not None:
        _positive("geometry.bulk_size", g.bulk_size)
    if not (1.0 < g.growth <= 3.0):
        raise SceneError(f"geometry.growth: must be in (1, 3], got {g.growth}")

    gel = s.gel
    _positive("gel.fixed_charge", gel.fixed_charge, allow_zero=True)
    _positive("gel.shear_modulus", gel.shear_modulus)
    _positive("gel.solvent_molar_volume", gel.solvent_molar_volume)
    if not (0.0 < gel.polymer_fraction < 1.0):
        raise SceneError(f"gel.polymer_fraction: must be in (0, 1), got {gel.polymer_fraction}")
    if not math.isfinite(gel.chi):
        raise SceneError(f"gel.chi: must be finite, got {gel.chi}")
    _choice("gel.network", gel.network, ("neo-hookean", "flory-rehner"))
    if not (-1.0 < gel.poisson_ratio < 0.5):
        raise SceneError(f"gel.poisson_ratio: must be in (-1, 0.5), got {gel.poisson_ratio}")
    _positive("gel.permeability", gel.permeability)
    if s.ask is not None:
        for item in s.ask:
            _choice("ask", item, ASK_ITEMS)
        if not s.ask and s.model == "auto":
            raise SceneError(f"ask: model = \"auto\" needs at least one of {', '.join(ASK_ITEMS)}")
    elif s.model == "auto":
        raise SceneError(f"ask: missing; model = \"auto\" needs a list from {', '.join(ASK_ITEMS)}")
    _positive("auto.tolerance", s.auto.tolerance)

    _positive("bath.salt_initial", s.bath.salt_initial)
    _positive("bath.salt", s.bath.salt)

    names = [sp.name for sp in s.species]
    if len(set(names)) != len(names):
        raise SceneError(f"species.name: names must be unique, got {names}")
    for i, sp in enumerate(s.species):
        _positive(f"species[{i}].D", sp.D)
    from . import levels
    level = levels.get(s.model)
    level.validate(s)     # the level's checks and its blocks' (e.g. charged species)

    p = s.physics
    _positive("physics.temperature", p.temperature)
    _positive("physics.relative_permittivity", p.relative_permittivity)
    _positive("physics.permittivity_scaling", p.permittivity_scaling)

    t = s.time
    _positive("time.end", t.end)
    _choice("time.scheme", t.scheme, ("dG0", "dG1", "dG2"))
    _positive("time.dt_initial", t.dt_initial)
    _positive("time.dt_max", t.dt_max)
    _positive("time.tolerance", t.tolerance)
    if t.max_slabs < 1:
        raise SceneError(f"time.max_slabs: must be >= 1, got {t.max_slabs}")

    n = s.numerics
    _choice("numerics.variable", n.variable, ("log", "concentration"))
    _choice("numerics.degree", n.degree, (1, 2))
    _choice("numerics.solver", n.solver, ("lu", "iterative"))
    _choice("numerics.coupling", n.coupling, ("monolithic", "staggered"))
    if n.coupling not in level.couplings:
        raise SceneError(f"numerics.coupling: the {s.model} model is {' or '.join(level.couplings)} "
                         f"only, got {n.coupling!r}")
    _positive("numerics.newton_rtol", n.newton_rtol)
    _positive("numerics.newton_atol", n.newton_atol)
    _positive("numerics.newton_stol", n.newton_stol)
    if n.newton_max_it < 1:
        raise SceneError(f"numerics.newton_max_it: must be >= 1, got {n.newton_max_it}")

    _choice("mechanics.boundary", s.mechanics.boundary, ("free", "walls", "clamped"))
    if s.mechanics.eigen_pressure != 0.0 and s.mechanics.couple_ions:
        raise SceneError("mechanics.eigen_pressure: only used with mechanics.couple_ions = false "
                         f"(got {s.mechanics.eigen_pressure} Pa with the ions coupled)")
    _choice("discrete.beam", s.discrete.beam, ("euler-bernoulli", "timoshenko"))
    if not (0.0 < s.discrete.dt_factor < 1.0):
        raise SceneError(f"discrete.dt_factor: must be in (0, 1) (fraction of the critical step), "
                         f"got {s.discrete.dt_factor}")
    _positive("discrete.coupling_tolerance", s.discrete.coupling_tolerance)
    if s.discrete.coupling_passes < 1:
        raise SceneError(f"discrete.coupling_passes: must be >= 1, got {s.discrete.coupling_passes}")
    if s.output.every < 0:
        raise SceneError(f"output.every: must be >= 0, got {s.output.every}")
    if s.model in SWELLING_MODELS:
        from .theory.swelling import NoEquilibrium, check_equilibrium
        try:
            check_equilibrium(s)
        except NoEquilibrium as err:
            raise SceneError(str(err)) from None
    return s


# models whose reference state and result come from the swelling theory
SWELLING_MODELS = ("statistical", "chemo-electro-mechanical", "discrete-element")


def _bath_ions(species) -> None:
    """Ions per formula unit of the bath salt: given for all species or derived for one
    binary salt; positive; the formula unit electroneutral (sum z n = 0)."""
    from .theory.donnan import salt_stoichiometry
    for i, sp in enumerate(species):
        if sp.stoichiometry is not None:
            _positive(f"species[{i}].stoichiometry", sp.stoichiometry)
    try:
        n = salt_stoichiometry(species)
    except ValueError as err:
        raise SceneError(str(err)) from None
    charge = sum(sp.z * ni for sp, ni in zip(species, n))
    if abs(charge) > 1e-12 * sum(abs(sp.z) * ni for sp, ni in zip(species, n)):
        parts = ", ".join(f"{sp.name} {ni:g} x ({sp.z:+d})" for sp, ni in zip(species, n))
        raise SceneError(f"species.stoichiometry: the bath salt is not electroneutral "
                         f"(sum z n = {charge:g}: {parts}); change the stoichiometry of "
                         + ", ".join(sp.name for sp in species))
