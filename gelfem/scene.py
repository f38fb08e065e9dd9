"""Scene files: TOML (SI units, 1 mol/m^3 = 1 mM) parsed into frozen, validated dataclasses.

No dolfinx here. Every bad value raises :class:`SceneError` with one line naming the key
and what is allowed; the command line turns it into exit status 2.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

MODELS = (
    "statistical",
    "electroneutral",
    "porous-media",
    "chemo-electric",
    "chemo-electro-mechanical",
    "discrete-element",
    "auto",
)
# (the built-in levels; ``gelfem.levels`` is the registry that validation reads)
ASK_ITEMS = ("equilibrium", "kinetics", "deformation", "double_layer")
SYMMETRIES = {1: ("none", "half"), 2: ("none", "half", "quarter"), 3: ("none", "half", "quarter", "eighth")}


MAX_SCENE_BYTES = 1 << 20


class SceneError(ValueError):
    """A scene value that is not allowed; the message names the key."""


@dataclass(frozen=True)
class Species:
    name: str
    z: int  # valence
    D: float  # diffusivity, m^2/s
    stoichiometry: float | None = None  # ions per formula unit of the bath salt (None: binary salt)


@dataclass(frozen=True)
class Geometry:
    dim: int = 2
    bath: tuple[float, ...] = (0.015, 0.015)  # side lengths, m
    gel: tuple[float, ...] = (0.005, 0.005)  # side lengths, m, centred in the bath
    symmetry: str = "quarter"
    interface_size: float | None = None  # first cell at the interface, m (None: Debye/4)
    bulk_size: float | None = None  # largest cell, m (None: smallest gel side / 25)
    growth: float = 1.15  # geometric growth of cells away from the interface
    cells: str = "quad"  # "quad" (hex in 3D; tensor product) or "simplex"
    mesh: str | None = None  # an existing .msh file instead of building one


@dataclass(frozen=True)
class Gel:
    fixed_charge: float = 2.0  # mol/m^3 of bound anions (valence -1) in the initial bath state
    shear_modulus: float = 1.0e4  # Pa, network shear modulus G of the prepared state
    network: str = "neo-hookean"  # "neo-hookean" G/2 (I1-3-2 ln J) | "flory-rehner" G/2 (I1-3-ln J)
    chi: float = 0.5  # Flory-Huggins interaction parameter
    polymer_fraction: float = 0.02  # polymer volume fraction of the prepared (stress-free) state
    solvent_molar_volume: float = 1.8e-5  # m^3/mol (water)
    poisson_ratio: float = 0.3  # small-strain nu of the drained network (DE lattice, mechanics)
    permeability: float = 1.0e-14  # m^4/(N s), Darcy k of the solvent (porous-media level)


@dataclass(frozen=True)
class Bath:
    salt_initial: float = 2.0  # mol/m^3 of the salt's formula unit before t = 0 (1 mM CaCl2 =
    salt: float = 1.0  # 1 mM Ca2+ + 2 mM Cl-); after t = 0


@dataclass(frozen=True)
class Physics:
    temperature: float = 293.0
    relative_permittivity: float = 80.0
    permittivity_scaling: float = 1.0  # >1 widens the Debye layer by sqrt(scaling): reported, never silent
    swell_fixed_charge: bool = True  # statistical model: dilute c_A by swelling (False: hold c_A0)


@dataclass(frozen=True)
class Time:
    end: float = 500.0
    scheme: str = "dG1"
    dt_initial: float = 1e-3
    dt_max: float = 100.0
    tolerance: float = 2e-3  # target jump of log c (or c~) at a slab start (local error)
    max_slabs: int = 400
    adaptive: bool = True  # false: equal slabs of dt_initial (reproducible sequences)
    # slab lengths are dt_initial * dt_ratio^k: every new length costs an LU factorisation,
    # so a larger factor means fewer of them and more slabs shorter than the ideal length
    # (measured, 2D Darcy swelling gel: 4 against 2, 20 against 35 factorisations, 97
    # against 70 slabs, 12 % less time; the runs' histories agree to 7.5e-4 of their change)
    dt_ratio: int = 2


KRONECKER_MODELS = ("chemo-electric", "chemo-electro-mechanical")


@dataclass(frozen=True)
class Numerics:
    variable: str = "log"  # "log" (positivity) or "concentration"
    degree: int = 1
    solver: str = "lu"  # "lu" (MUMPS), "iterative" (FGMRES + fieldsplit, fem.fieldsplit) or
    # "kronecker" (dG(1) Debye-resolved levels: GMRES + one spatial LU, fem.slab_kronecker)
    coupling: str = "monolithic"  # "staggered" only as a demonstration of failure
    lumped: bool = True  # vertex quadrature for mass and charge terms
    reuse_factorisation: bool = True  # modified Newton: keep the LU (slabs and the equilibrium)
    predictor: bool = True  # gel + bath levels: Newton starts from the last slab continued
    # Newton stops (PETSc SNES: any one suffices). The residual norm is not uniform across the
    # Debye-layer rows (tiny cells): for slabs far below 1 ms (the double layer relaxing right
    # after the bath exchange) 1e-11 stops far from the solution; use 1e-14 / 1e-12 / 1e-12
    # there (the runner warns). Adaptive runs from 1 ms on are converged with the defaults.
    newton_rtol: float = 1e-10
    newton_atol: float = 1e-11
    newton_stol: float = 1e-9  # relative size of the last Newton update
    newton_max_it: int = 25
    # porous-media level: c of the pressure stabilisation d_t (c h^2/M Grad m) . Grad q of its
    # P1-P1 pair (0: off; 1/4 is Aguilar et al.'s monotone value in 1D). It makes the
    # iterative solver's counts bounded under refinement and costs the early transient an
    # O(c h) solvent volume (fem.porous_media.stabilisation, README)
    pressure_stabilisation: float = 0.0
    petsc: tuple[tuple[str, Any], ...] = ()  # extra PETSc options, applied after the defaults

    @property
    def factor_package(self) -> str:
        """The LU package asked of PETSc: MUMPS unless ``petsc`` names another (in lower case:
        ``_petsc_options`` writes it so)."""
        return str(dict(self.petsc).get("pc_factor_mat_solver_type", "mumps"))


@dataclass(frozen=True)
class Mechanics:
    boundary: str = "free"  # "free" (symmetry planes only), "walls" (gel faces x = +-gel/2 on
    # frictionless walls) or "clamped" (those faces glued)
    couple_ions: bool = True
    eigen_pressure: float = 0.0  # Pa, prescribed pressure (for verification with couple_ions = false)
    # chemo-electro-mechanical level: "instant" (quasi-static, the solvent follows at once:
    # trapped ions swell the gel at t = 0+) or "darcy" (the solvent permeates the gel with
    # gel.permeability, fem.solvent.SolventFlow; the bath's solvent at rest)
    solvent: str = "instant"


@dataclass(frozen=True)
class Discrete:
    beam: str = "euler-bernoulli"
    damping: float = 0.9  # fraction of the lowest mode's critical damping (relaxation)
    chem_steps: int = 40
    coupling_tolerance: float = 1e-9  # relative volume change that ends the chemo-mechanical passes
    coupling_passes: int = 1  # most passes per chemical step (1: staggered, the geometry lags
    # a step; more passes converge the coupling, ~0.2 s each)
    dt_factor: float = 0.5  # mechanical step as a fraction of the critical step


@dataclass(frozen=True)
class Auto:
    tolerance: float = 1e-2  # relative error that model = "auto" may leave out


@dataclass(frozen=True)
class Output:
    xdmf: bool = True
    png: bool = True
    every: int = 1  # write fields every n-th slab (0: only first and last)
    checkpoint_every: int = 25  # checkpoint (for --resume) every n-th slab (0: only when stopped)
    checkpoint_seconds: float = 0.0  # also after this much wall time since the last one (0: off;
    # such a resume repeats the run only to the Newton tolerance)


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
    ask: tuple[str, ...] | None = None  # what the user wants answered (model = "auto")
    source: str = "<scene>"

    def with_(self, **sections) -> "Scene":
        """A copy with whole sections or sub-keys replaced: ``scene.with_(time={"end": 1.0})``."""
        new = {}
        for key, value in sections.items():
            old = getattr(self, key)
            new[key] = replace(old, **value) if isinstance(value, dict) else value
        return validate(replace(self, **new))


# ---------------------------------------------------------------- parsing
_SECTIONS = {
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


def _type_name(t) -> str:
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(t, str(t))


def _coerce(key: str, value, default, annotation: str):
    """Check one value against the type of its default / annotation."""
    if "tuple[float" in annotation:
        if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        ):
            raise SceneError(f"{key}: must be a list of numbers (m), got {_short(value)}")
        return tuple(_float(key, v) for v in value)
    if "tuple[tuple" in annotation:
        return _petsc_options(key, value)
    if annotation.startswith("float") or isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SceneError(f"{key}: must be a number, got {_short(value)}")
        return _float(key, value)
    if annotation.startswith("bool"):
        if not isinstance(value, bool):
            raise SceneError(f"{key}: must be true or false, got {_short(value)}")
        return value
    if annotation.startswith("int"):
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{key}: must be an integer, got {_short(value)}")
        return value
    if annotation.startswith("str"):
        if not isinstance(value, str):
            raise SceneError(f"{key}: must be a string, got {_short(value)}")
        return value
    return value


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _name(key) -> str:
    """A key as typed when it is a plain name, else quoted and cut."""
    return key if isinstance(key, str) and re.fullmatch(r"[A-Za-z0-9_-]{1,40}", key) else _short(key)


def _float(key: str, value) -> float:
    try:
        return float(value)
    except OverflowError:
        raise SceneError(f"{key}: {_short(value)} is too large for a number") from None


_PETSC_KEY = re.compile(r"[a-z][a-z0-9_]{0,79}")


def _petsc_options(key: str, value) -> tuple[tuple[str, Any], ...]:
    """[numerics.petsc]: option names (without the leading dash or prefix) and scalar values;
    whether PETSc accepts the values is checked before the run (``gelfem.guard``)."""
    if not isinstance(value, dict):
        raise SceneError(f"{key}: must be a table of PETSc options, got {_short(value)}")
    out = []
    for name, v in value.items():
        if not isinstance(name, str) or not _PETSC_KEY.fullmatch(name):
            raise SceneError(
                f"{key}.{_name(name)}: not a PETSc option name (lower case letters, "
                "digits and _, e.g. snes_linesearch_type)"
            )
        if isinstance(v, float) and not math.isfinite(v):
            raise SceneError(f"{key}.{name}: must be finite, got {v!r}")
        if not isinstance(v, (str, int, float, bool)) or (isinstance(v, int) and abs(v) > 2**31 - 1):
            raise SceneError(
                f"{key}.{name}: must be a string, a number (32-bit for integers) "
                f"or true/false, got {_short(v)}"
            )
        if isinstance(v, str) and not re.fullmatch(r"[A-Za-z0-9_.+-]{1,80}", v):
            raise SceneError(f"{key}.{name}: {_short(v)} is not a PETSc option value")
        if name.endswith("mat_solver_type") and isinstance(v, str):
            # PETSc finds a factor package in any case, but SuperLU_DIST's clean-up compares
            # the name as written: "SUPERLU_DIST" factorised, then failed (error 77) at MatDestroy
            v = v.lower()
        out.append((name, v))
    return tuple(sorted(out))


def _section(name: str, cls, table) -> Any:
    if not isinstance(table, dict):
        raise SceneError(f"[{name}]: must be a table")
    known = {f.name: f for f in fields(cls)}
    kwargs = {}
    for key, value in table.items():
        if key not in known:
            raise SceneError(f"{name}.{_name(key)}: unknown key; allowed: {', '.join(known)}")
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
                raise SceneError(
                    f"species[{i}].{_name(key)}: unknown key; allowed: name, z, D, stoichiometry"
                )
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


def _ask(value) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise SceneError(f"ask: must be a list of names from {', '.join(ASK_ITEMS)}, got {_short(value)}")
    return tuple(value)


def parse(data: dict, source: str = "<scene>") -> Scene:
    """Build a validated :class:`Scene` from a TOML dictionary."""
    from . import levels

    if "model" not in data:
        raise SceneError(f"model: missing; allowed: {', '.join(levels.names())}")
    model = data["model"]
    if not isinstance(model, str):
        raise SceneError(f"model: {_short(model)} is not known; allowed: {', '.join(levels.names())}")
    levels.get(model)
    kwargs: dict[str, Any] = {"model": model, "source": source}
    for key, value in data.items():
        if key == "model":
            continue
        if key == "species":
            kwargs["species"] = _species(value)
        elif key == "ask":
            kwargs["ask"] = _ask(value)
        elif key in _SECTIONS:
            kwargs[key] = _section(key, _SECTIONS[key], value)
        else:
            raise SceneError(
                f"{_name(key)}: unknown key; allowed: model, species, ask, {', '.join(_SECTIONS)}"
            )
    geometry = kwargs.get("geometry")
    if geometry is not None and "dim" in data["geometry"]:
        dim = geometry.dim
        g = data["geometry"]
        # paper defaults cut to the dimension when not given
        kwargs["geometry"] = replace(
            geometry,
            bath=geometry.bath if "bath" in g else Geometry.bath[:1] * dim if dim != 2 else Geometry.bath,
            gel=geometry.gel if "gel" in g else Geometry.gel[:1] * dim if dim != 2 else Geometry.gel,
            symmetry=geometry.symmetry if "symmetry" in g else ("half" if dim == 1 else "quarter"),
        )
    return validate(Scene(**kwargs))


def usable_path(key: str, path: str | Path) -> None:
    """Exit 2 (SceneError naming ``key``) when the system refuses even to look at ``path``: a
    name part longer than the file system allows, a loop of links, a part not searchable.
    A path that does not exist (yet) is left to the caller."""
    try:
        os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return
    except OSError as err:
        raise SceneError(f"{key}: {path} cannot be used ({err.strerror})") from None


def load(path: str | Path) -> Scene:
    """Read and validate a scene file."""
    path = Path(path)
    usable_path("scene file", path)
    if not path.is_file():
        raise SceneError(f"scene file: {path} does not exist or is not a file")
    try:
        if path.stat().st_size > MAX_SCENE_BYTES:
            raise SceneError(f"scene file: {path} is larger than {MAX_SCENE_BYTES // 1024} kB; not a scene")
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as err:
        raise SceneError(
            f"scene file: {path} is not UTF-8 text (byte {err.start}); scene files are TOML in UTF-8"
        ) from None
    except OSError as err:
        raise SceneError(f"scene file: {path} cannot be read ({err.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"scene file: {path} is not valid TOML ({err})") from None
    except RecursionError:
        raise SceneError(f"scene file: {path} is nested too deeply to be a scene") from None
    scene = parse(data, source=str(path.resolve()))
    if scene.geometry.mesh is not None and not Path(scene.geometry.mesh).is_absolute():
        mesh = (path.parent / scene.geometry.mesh).resolve()
        scene = replace(scene, geometry=replace(scene.geometry, mesh=str(mesh)))
    return scene


# ---------------------------------------------------------------- overrides
def override(scene: Scene, overrides: dict | None) -> Scene:
    """A copy with dotted keys replaced, checked like the file: ``{"bath.salt": 0.5,
    "output.png": False, "model": "statistical", "species": [{...}, ...]}``."""
    if overrides is not None and not isinstance(overrides, dict):
        raise SceneError(f"overrides: must be a dict of dotted scene keys, got {_short(overrides)}")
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
            elif head == "ask":
                top["ask"] = _ask(value)
            elif head in _SECTIONS and isinstance(value, dict):
                sections.setdefault(head, {}).update(value)
            else:
                raise SceneError(
                    f"{key}: unknown key; allowed: model, species, ask, "
                    f"{', '.join(f'{s}.<key>' for s in _SECTIONS)}"
                )
        elif head in _SECTIONS:
            sections.setdefault(head, {})[rest] = value
        else:
            raise SceneError(
                f"{key}: unknown key; allowed: model, species, ask, "
                f"{', '.join(f'{s}.<key>' for s in _SECTIONS)}"
            )
    new = dict(top)
    if "model" in new:
        from . import levels

        levels.get(new["model"])
    for name, table in sections.items():
        cls = _SECTIONS[name]
        checked = _section(name, cls, table)  # names and types, like the file
        new[name] = replace(getattr(scene, name), **{k: getattr(checked, k) for k in table})
    return validate(replace(scene, **new))


# ---------------------------------------------------------------- validation
# Physical bounds: beyond them the numbers overflow (Debye lengths of 0, infinite cells) or
# describe no gel in water; each message names the key and the allowed range.
BOUNDS = {
    "geometry.bath": (1e-9, 10.0, "m"),
    "geometry.interface_size": (1e-12, 10.0, "m"),
    "geometry.bulk_size": (1e-12, 10.0, "m"),
    "gel.fixed_charge": (0.0, 1e5, "mol/m^3 (pure water is 5.5e4 mol/m^3)"),
    "gel.shear_modulus": (1e-6, 1e11, "Pa"),
    "gel.chi": (-10.0, 10.0, "(Flory-Huggins parameter)"),
    "gel.solvent_molar_volume": (1e-7, 1e-1, "m^3/mol"),
    "gel.permeability": (1e-30, 1.0, "m^4/(N s) (Darcy k = intrinsic permeability / viscosity)"),
    "bath.salt_initial": (1e-6, 1e5, "mol/m^3"),
    "bath.salt": (1e-6, 1e5, "mol/m^3"),
    "species.D": (1e-30, 1.0, "m^2/s"),
    "species.stoichiometry": (1e-6, 100.0, "(ions per formula unit of the bath salt)"),
    "physics.temperature": (1.0, 1e4, "K"),
    "physics.relative_permittivity": (1.0, 1e4, ""),
    "physics.permittivity_scaling": (1e-6, 1e20, "(Debye length widened by its square root)"),
    "time.end": (1e-15, 1e12, "s"),
    "time.dt_initial": (1e-18, 1e12, "s"),
    "time.dt_max": (1e-18, 1e12, "s"),
    "time.tolerance": (1e-12, 10.0, ""),
    "numerics.newton_rtol": (1e-300, 1.0, ""),
    "numerics.newton_atol": (1e-300, 1.0, ""),
    "numerics.newton_stol": (1e-300, 1.0, ""),
    "numerics.pressure_stabilisation": (0.0, 100.0, "(c of c h^2 / M; 1/4 is the monotone value)"),
    "mechanics.eigen_pressure": (-1e9, 1e9, "Pa"),
    "discrete.damping": (1e-6, 10.0, "(fraction of the critical damping; 1 is critical)"),
    "output.checkpoint_seconds": (0.0, 1e9, "s"),
}
INT_BOUNDS = {
    "species.z": (-8, 8),
    "time.max_slabs": (1, 10**7),
    "time.dt_ratio": (2, 16),
    "numerics.newton_max_it": (1, 1000),
    "discrete.chem_steps": (1, 10**5),
    "output.every": (0, 10**9),
    "output.checkpoint_every": (0, 10**9),
}


def check_charged_species(s: Scene) -> None:
    """Charged mobile species with both signs (Donnan, Poisson, electroneutrality)."""
    for i, sp in enumerate(s.species):
        if sp.z == 0:
            raise SceneError(f"species[{i}].z: mobile species must be charged (z != 0)")
    zs = [sp.z for sp in s.species]
    if not (any(z > 0 for z in zs) and any(z < 0 for z in zs)):
        raise SceneError("species.z: need at least one cation (z > 0) and one anion (z < 0)")
    _bath_ions(s.species)


SOLVENT_MODELS = ("instant", "darcy")
DARCY_MODELS = ("chemo-electro-mechanical", "porous-media", "auto")


def check_porous_media(s: Scene) -> None:
    """The porous-media level: symmetry planes hold the gel in place; free or walls."""
    g = s.geometry
    full = {1: "half", 2: "quarter", 3: "eighth"}[g.dim]
    if g.symmetry != full:
        raise SceneError(
            f"geometry.symmetry: the porous-media level needs {full!r} for dim = {g.dim} "
            f"(symmetry planes hold the gel in place), got {g.symmetry!r}"
        )
    _choice("mechanics.boundary (porous-media)", s.mechanics.boundary, ("free", "walls"))


def _positive(key: str, value: float, allow_zero: bool = False) -> None:
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise SceneError(f"{key}: must be {'>= 0' if allow_zero else '> 0'} and finite, got {value!r}")


def _within(key: str, value: float, bound: str | None = None) -> None:
    """``value`` finite and inside BOUNDS[bound or key] (lower bound 0 means >= 0, else > 0)."""
    lo, hi, unit = BOUNDS[bound or key]
    if not (math.isfinite(value) and lo <= value <= hi):
        low = "0 <=" if lo == 0 else f"{lo:g} <="
        raise SceneError(
            f"{key}: must be finite and {low} {key.split('.')[-1]} <= {hi:g} {unit}, got {value!r}".rstrip()
        )


def _int_within(key: str, value: int, bound: str | None = None) -> None:
    lo, hi = INT_BOUNDS[bound or key]
    if not lo <= value <= hi:
        raise SceneError(f"{key}: must be an integer from {lo} to {hi}, got {_short(value)}")


def _choice(key: str, value, allowed) -> None:
    if value not in allowed:
        raise SceneError(f"{key}: {_short(value)} is not allowed; allowed: {', '.join(map(str, allowed))}")


def minimum_slabs(t, equal: bool = False) -> int:
    """Fewest slabs that reach time.end: equal slabs of dt_initial (``equal``: the staggered
    stepper), or (adaptive) growing from dt_initial by time.dt_ratio f per slab (the
    controller's largest growth) to dt_max and then dt_max."""
    if equal or not t.adaptive or t.dt_max <= t.dt_initial:
        dt = t.dt_initial if (equal or not t.adaptive) else min(t.dt_initial, t.dt_max)
        return max(1, math.ceil(t.end / dt * (1 - 1e-12)))
    f = t.dt_ratio
    n_ramp = math.ceil(math.log2(t.dt_max / t.dt_initial) / math.log2(f) - 1e-12)
    t_ramp = t.dt_initial * (f**n_ramp - 1.0) / (f - 1)
    if t_ramp >= t.end:
        return max(1, math.ceil(math.log2(t.end / t.dt_initial * (f - 1) + 1.0) / math.log2(f) - 1e-12))
    return n_ramp + max(1, math.ceil((t.end - t_ramp) / t.dt_max * (1 - 1e-12)))


def _validate_geometry(s: Scene) -> None:
    g = s.geometry
    _choice("geometry.dim", g.dim, (1, 2, 3))
    for key, sides in (("geometry.bath", g.bath), ("geometry.gel", g.gel)):
        if len(sides) != g.dim:
            raise SceneError(f"{key}: needs {g.dim} side lengths for dim = {g.dim}, got {len(sides)}")
        for v in sides:
            _within(key, v, "geometry.bath")
    for i, (b, gl) in enumerate(zip(g.bath, g.gel)):
        if not gl < b:
            raise SceneError(
                f"geometry.gel: side {i} ({gl} m) must be smaller than the bath side ({b} m), "
                "the gel sits inside the bath"
            )
    _choice("geometry.symmetry", g.symmetry, SYMMETRIES[g.dim])
    _choice("geometry.cells", g.cells, ("simplex", "quad", "hex"))
    for key in ("interface_size", "bulk_size"):
        if getattr(g, key) is not None:
            _within(f"geometry.{key}", getattr(g, key))
    if not (1.0 < g.growth <= 3.0):
        raise SceneError(f"geometry.growth: must be in (1, 3], got {g.growth}")
    if g.mesh is not None and not g.mesh.strip():
        raise SceneError("geometry.mesh: must name a .msh file, got an empty string")


def _validate_gel(s: Scene) -> None:
    gel = s.gel
    for key in ("fixed_charge", "shear_modulus", "chi", "solvent_molar_volume", "permeability"):
        _within(f"gel.{key}", getattr(gel, key))
    if not (0.0 < gel.polymer_fraction < 1.0):
        raise SceneError(f"gel.polymer_fraction: must be in (0, 1), got {gel.polymer_fraction}")
    _choice("gel.network", gel.network, ("neo-hookean", "flory-rehner"))
    if not (-1.0 < gel.poisson_ratio < 0.5):
        raise SceneError(f"gel.poisson_ratio: must be in (-1, 0.5), got {gel.poisson_ratio}")


def _validate_auto(s: Scene) -> None:
    """``ask`` (what model = "auto" answers) and ``[auto]``."""
    if s.ask is not None:
        for item in s.ask:
            _choice("ask", item, ASK_ITEMS)
        if not s.ask and s.model == "auto":
            raise SceneError(f"ask: model = \"auto\" needs at least one of {', '.join(ASK_ITEMS)}")
    elif s.model == "auto":
        raise SceneError(f"ask: missing; model = \"auto\" needs a list from {', '.join(ASK_ITEMS)}")
    _positive("auto.tolerance", s.auto.tolerance)


def _validate_bath(s: Scene) -> None:
    _within("bath.salt_initial", s.bath.salt_initial)
    _within("bath.salt", s.bath.salt)


def _validate_species(s: Scene) -> None:
    names = [sp.name for sp in s.species]
    if len(set(names)) != len(names):
        raise SceneError(f"species.name: names must be unique, got {names}")
    for i, sp in enumerate(s.species):
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_+-]{0,15}", sp.name):
            raise SceneError(
                f"species[{i}].name: {_short(sp.name)} is not allowed; 1-16 letters, "
                "digits, _, + or -, starting with a letter (e.g. \"Na\")"
            )
        _within(f"species[{i}].D", sp.D, "species.D")
        _int_within(f"species[{i}].z", sp.z, "species.z")
    if len(s.species) > 8:
        raise SceneError(f"species: at most 8 mobile species, got {len(s.species)}")


def _validate_level(s: Scene) -> None:
    """The level's checks and its blocks' (e.g. charged species)."""
    from . import levels

    levels.get(s.model).validate(s)


def _validate_physics(s: Scene) -> None:
    for key in ("temperature", "relative_permittivity", "permittivity_scaling"):
        _within(f"physics.{key}", getattr(s.physics, key))


def _validate_time(s: Scene) -> None:
    t = s.time
    for key in ("end", "dt_initial", "dt_max", "tolerance"):
        _within(f"time.{key}", getattr(t, key))
    _choice("time.scheme", t.scheme, ("dG0", "dG1", "dG2"))
    _int_within("time.max_slabs", t.max_slabs)
    _int_within("time.dt_ratio", t.dt_ratio)


def _validate_numerics(s: Scene) -> None:
    from . import levels

    n, t = s.numerics, s.time
    _choice("numerics.variable", n.variable, ("log", "concentration"))
    _choice("numerics.degree", n.degree, (1, 2))
    _choice("numerics.solver", n.solver, ("lu", "iterative", "kronecker"))
    _choice("numerics.coupling", n.coupling, ("monolithic", "staggered"))
    couplings = levels.get(s.model).couplings
    if n.coupling not in couplings:
        raise SceneError(
            f"numerics.coupling: the {s.model} model is {' or '.join(couplings)} only, got {n.coupling!r}"
        )
    models = (*KRONECKER_MODELS, "auto")  # auto: "lu" unless it picks one of them
    if n.solver == "kronecker" and (t.scheme != "dG1" or s.model not in models or n.coupling != "monolithic"):
        raise SceneError(
            "numerics.solver: \"kronecker\" preconditions the dG(1) slab of a monolithic "
            f"{' or '.join(KRONECKER_MODELS)} run; got time.scheme = {t.scheme!r}, "
            f"model = {s.model!r}, numerics.coupling = {n.coupling!r} (use \"lu\")"
        )
    for key in ("newton_rtol", "newton_atol", "newton_stol"):
        _within(f"numerics.{key}", getattr(n, key))
    _int_within("numerics.newton_max_it", n.newton_max_it)
    _within("numerics.pressure_stabilisation", n.pressure_stabilisation)
    if n.pressure_stabilisation > 0 and s.model not in ("porous-media", "auto"):
        raise SceneError(
            "numerics.pressure_stabilisation: only the porous-media model has it (its P1-P1 "
            f"displacement and solvent); model = {s.model!r} takes 0"
        )


def _validate_slab_count(s: Scene) -> None:
    """A finite element run must be able to reach time.end within time.max_slabs."""
    from . import levels

    t = s.time
    if not levels.get(s.model).finite_element:
        return
    equal = s.numerics.coupling == "staggered"
    need = minimum_slabs(t, equal)
    if need > t.max_slabs:
        step = (
            f"equal slabs of time.dt_initial = {t.dt_initial:g} s"
            if equal or not t.adaptive
            else f"time.dt_max = {t.dt_max:g} s"
        )
        raise SceneError(
            f"time.end / time.max_slabs: reaching time.end = {t.end:g} s takes at "
            f"least {need} slabs at {step}, more than time.max_slabs = "
            f"{t.max_slabs}; raise time.dt_max or time.max_slabs, or lower time.end"
        )


def _validate_mechanics(s: Scene) -> None:
    m = s.mechanics
    _choice("mechanics.boundary", m.boundary, ("free", "walls", "clamped"))
    _choice("mechanics.solvent", m.solvent, SOLVENT_MODELS)
    if m.solvent == "darcy" and s.model not in DARCY_MODELS:
        raise SceneError(
            f"mechanics.solvent: \"darcy\" is for model = {' or '.join(DARCY_MODELS)}, "
            f"got model = {s.model!r} (no deforming gel)"
        )
    _within("mechanics.eigen_pressure", m.eigen_pressure)
    if m.eigen_pressure != 0.0 and m.couple_ions:
        raise SceneError(
            "mechanics.eigen_pressure: only used with mechanics.couple_ions = false "
            f"(got {m.eigen_pressure} Pa with the ions coupled)"
        )


def _validate_discrete(s: Scene) -> None:
    d = s.discrete
    _choice("discrete.beam", d.beam, ("euler-bernoulli", "timoshenko"))
    if not (0.0 < d.dt_factor < 1.0):
        raise SceneError(
            f"discrete.dt_factor: must be in (0, 1) (fraction of the critical step), got {d.dt_factor}"
        )
    _within("discrete.damping", d.damping)
    _int_within("discrete.chem_steps", d.chem_steps)
    _positive("discrete.coupling_tolerance", d.coupling_tolerance)
    if not 1 <= d.coupling_passes <= 1000:
        raise SceneError(
            f"discrete.coupling_passes: must be an integer from 1 to 1000, got {d.coupling_passes}"
        )
    if s.model == "discrete-element" and s.geometry.dim == 1:
        raise SceneError(
            "geometry.dim: the discrete-element model needs dim = 2 or 3 (a lattice of particles), got 1"
        )


def _validate_output(s: Scene) -> None:
    _int_within("output.every", s.output.every)
    _int_within("output.checkpoint_every", s.output.checkpoint_every)
    _within("output.checkpoint_seconds", s.output.checkpoint_seconds)


def _validate_equilibrium(s: Scene) -> None:
    """The levels that swell need a swelling equilibrium (the statistical theory)."""
    if s.model not in SWELLING_MODELS:
        return
    from .theory.swelling import NoEquilibrium, check_equilibrium

    try:
        check_equilibrium(s)
    except NoEquilibrium as err:
        raise SceneError(str(err)) from None


# one validator per section, in the order their messages take precedence
VALIDATORS = (
    _validate_geometry,
    _validate_gel,
    _validate_auto,
    _validate_bath,
    _validate_species,
    _validate_level,
    _validate_physics,
    _validate_time,
    _validate_numerics,
    _validate_slab_count,
    _validate_mechanics,
    _validate_discrete,
    _validate_output,
    _validate_equilibrium,
)


def validate(s: Scene) -> Scene:
    """Check every value of a scene (each section's validator in turn); the scene itself."""
    for check in VALIDATORS:
        check(s)
    return s


# models whose reference state and result come from the swelling theory
SWELLING_MODELS = ("statistical", "chemo-electro-mechanical", "discrete-element")


def _bath_ions(species) -> None:
    """Ions per formula unit of the bath salt: given for all species or derived for one
    binary salt; positive; the formula unit electroneutral (sum z n = 0)."""
    from .theory.donnan import salt_stoichiometry

    for i, sp in enumerate(species):
        if sp.stoichiometry is not None:
            _within(f"species[{i}].stoichiometry", sp.stoichiometry, "species.stoichiometry")
    try:
        n = salt_stoichiometry(species)
    except ValueError as err:
        raise SceneError(str(err)) from None
    charge = sum(sp.z * ni for sp, ni in zip(species, n))
    if abs(charge) > 1e-12 * sum(abs(sp.z) * ni for sp, ni in zip(species, n)):
        parts = ", ".join(f"{sp.name} {ni:g} x ({sp.z:+d})" for sp, ni in zip(species, n))
        raise SceneError(
            f"species.stoichiometry: the bath salt is not electroneutral "
            f"(sum z n = {charge:g}: {parts}); change the stoichiometry of "
            + ", ".join(sp.name for sp in species)
        )
