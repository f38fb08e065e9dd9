"""Scene files: TOML (SI units, 1 mol/m^3 = 1 mM) parsed into frozen, validated dataclasses.

No dolfinx here. Every bad value raises :class:`SceneError` with one line naming the key
and what is allowed; the command line turns it into exit status 2.
"""

from __future__ import annotations

import difflib
import math
import os
import re
import tomllib
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from .scene_spec import (  # noqa: F401 (the scene's definitions, used as scene.X)
    ASK_ITEMS,
    BOUNDS,
    INT_BOUNDS,
    SECTIONS as _SECTIONS,
    SOLVENT_MODELS,
    STEADY_LIMIT,
    SYMMETRIES,
    Auto,
    Bath,
    Discrete,
    Electrode,
    Gel,
    Geometry,
    Mechanics,
    Numerics,
    Output,
    Physics,
    SceneError,
    Species,
    Time,
    choices,
)

MAX_SCENE_BYTES = 1 << 20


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
    electrodes: tuple[Electrode, ...] = ()  # [[electrodes]] (gelfem.electrodes)
    source: str = "<scene>"

    def with_(self, **sections) -> "Scene":
        """A copy with whole sections or sub-keys replaced: ``scene.with_(time={"end": 1.0})``;
        the keys and values are checked like a file's (SceneError naming the key)."""
        known = [f.name for f in fields(Scene)]
        new = {}
        for key, value in sections.items():
            if key not in known:
                raise _unknown(_name(key), key, known)
            if key in _SECTIONS and isinstance(value, dict):
                checked = _section(key, _SECTIONS[key], value)  # names and types, like the file
                value = replace(getattr(self, key), **{k: getattr(checked, k) for k in value})
            new[key] = value
        return validate(replace(self, **new))


# ---------------------------------------------------------------- parsing


def _type_name(t) -> str:
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(t, str(t))


def _coerce(key: str, value, default, annotation: str):
    """Check one value against the type of its default / annotation."""
    if value is None and "None" in annotation:
        return None  # (a Scene built in Python; TOML has no null)
    if "tuple[tuple[float" in annotation:
        from .electrodes import table_points

        return table_points(key, value)
    if "tuple[float" in annotation:
        return _sides(key, value)
    if "tuple[tuple" in annotation:
        return _petsc_options(key, value)
    if annotation.startswith("float") or isinstance(default, float):
        return _real(key, value)
    kind = next((k for k in ("bool", "int", "str") if annotation.startswith(k)), None)
    return _SCALARS[kind](key, value) if kind else value


def _sides(key: str, value) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
    ):
        unit = BOUNDS[key][2].split()[0] if key in BOUNDS else "m"
        raise SceneError(f"{key}: must be a list of numbers ({unit}), got {_short(value)}")
    return tuple(_float(key, v) for v in value)


def _real(key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(f"{key}: must be a number, got {_short(value)}")
    return _float(key, value)


def _bool(key: str, value) -> bool:
    if not isinstance(value, bool):
        raise SceneError(f"{key}: must be true or false, got {_short(value)}")
    return value


def _int(key: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SceneError(f"{key}: must be an integer, got {_short(value)}")
    if abs(value) >= 2**63:
        raise SceneError(f"{key}: must be a 64-bit integer, got {_short(value)}")
    return value


def _str(key: str, value) -> str:
    if not isinstance(value, str):
        raise SceneError(f"{key}: must be a string, got {_short(value)}")
    if "\x00" in value:
        raise SceneError(f"{key}: must not contain a NUL byte, got {_short(value)}")
    return value


_SCALARS = {"bool": _bool, "int": _int, "str": _str}


def _short(value) -> str:
    if isinstance(value, int) and abs(value) > 10**40:
        return f"an integer of about {int(abs(value).bit_length() * math.log10(2)) + 1} digits"
    try:
        text = repr(value)
    except ValueError:  # it holds an integer beyond Python's 4300 digits
        return "a value holding an integer of over 4300 digits"
    return text if len(text) <= 60 else text[:57] + "..."


def _name(key) -> str:
    """A key as typed when it is a plain name, else quoted and cut."""
    return key if isinstance(key, str) and re.fullmatch(r"[A-Za-z0-9_-]{1,40}", key) else _short(key)


def did_you_mean(word, allowed) -> str:
    """ " (did you mean 'x'?)" for the closest of ``allowed`` to a mistyped ``word`` (difflib),
    or "" when none is close."""
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, [str(c) for c in allowed], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _unknown(shown: str, word, allowed) -> SceneError:
    """The error of an unknown key ``shown`` (``word``: its last part, matched against
    ``allowed``)."""
    allowed = list(allowed)
    return SceneError(f"{shown}: unknown key{did_you_mean(word, allowed)}; allowed: {', '.join(allowed)}")


def _dotted(key) -> str:
    """A dotted key as typed when it is plain, else quoted and cut."""
    return key if isinstance(key, str) and re.fullmatch(r"[A-Za-z0-9_.-]{1,80}", key) else _short(key)


def _float(key: str, value) -> float:
    try:
        return float(value)
    except OverflowError:
        raise SceneError(f"{key}: {_short(value)} is too large for a number") from None


_PETSC_KEY = re.compile(r"[a-z][a-z0-9_]{0,79}")


def _petsc_options(key: str, value) -> tuple[tuple[str, Any], ...]:
    """[numerics.petsc]: option names (without the leading dash or prefix) and scalar values;
    whether PETSc accepts the values is checked before the run (``gelfem.guard``)."""
    if isinstance(value, tuple) and all(isinstance(p, tuple) and len(p) == 2 for p in value):
        value = dict(value)  # a Scene built in Python holds the sorted pairs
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
        if isinstance(v, str) and not re.fullmatch(r"[A-Za-z0-9_.+:-]{0,80}", v):
            raise SceneError(f"{key}.{name}: {_short(v)} is not a PETSc option value")
        if name.endswith("mat_solver_type") and isinstance(v, str):
            # PETSc finds a factor package in any case, but SuperLU_DIST's clean-up compares
            # the name as written: "SUPERLU_DIST" factorised, then failed (error 77) at MatDestroy
            v = v.lower()
        out.append((name, v))
    return tuple(sorted(out))


def _time_table(table: dict) -> dict:
    """``end = "steady"``: the time cap (``steady_limit``) as the end, and ``steady`` set; a
    numeric end given alone means that time (``steady`` off unless it is given too)."""
    if "end" not in table:
        return table
    out = dict(table)
    if table["end"] == "steady":
        limit = table.get("steady_limit", STEADY_LIMIT)
        out.update(end=limit, steady=True, steady_limit=limit)
    else:
        out.setdefault("steady", False)
    return out


def _section(name: str, cls, table) -> Any:
    if not isinstance(table, dict):
        raise SceneError(f"[{name}]: must be a table")
    if name == "time":
        table = _time_table(table)
    known = {f.name: f for f in fields(cls)}
    kwargs = {}
    for key, value in table.items():
        if key not in known:
            raise _unknown(f"{name}.{_name(key)}", key, known)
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
                raise _unknown(f"species[{i}].{_name(key)}", key, ("name", "z", "D", "stoichiometry"))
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


def _electrodes(value) -> tuple[Electrode, ...]:
    from .electrodes import parse_electrodes

    return parse_electrodes(value, _section)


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
        elif key == "electrodes":
            kwargs["electrodes"] = _electrodes(value)
        elif key in _SECTIONS:
            kwargs[key] = _section(key, _SECTIONS[key], value)
        else:
            raise _unknown(_name(key), key, ("model", "species", "ask", "electrodes", *_SECTIONS))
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
    if geometry is not None:
        kwargs["geometry"] = _shape_defaults(kwargs["geometry"], data["geometry"])
    return validate(Scene(**kwargs))


# geometry.gel of a shape when not given (the box's is Geometry.gel cut to the dimension)
SHAPE_GELS = {"sphere": (0.005,), "cylinder": (0.005, 0.005), "strip": (0.005, 0.0005, 0.0025)}


def _shape_defaults(geometry: Geometry, given: dict) -> Geometry:
    """A shape's default extents; simplex cells unless quad is given in 2D (Gmsh recombines
    the graded triangles: the discrete elements' Hrennikoff cells); hex is an error."""
    if geometry.shape not in SHAPE_GELS:
        return geometry
    cells = given.get("cells", "simplex")
    _check_shape_cells(geometry, cells)
    gel = geometry.gel
    if "gel" not in given:
        gel = SHAPE_GELS[geometry.shape]
        gel = gel[: geometry.dim] if geometry.shape == "strip" else gel
    return replace(geometry, gel=gel, cells=cells)


def _check_shape_cells(geometry: Geometry, cells: str) -> None:
    """Simplices, or (Gmsh) 2D triangles recombined into quads / 3D tetrahedra subdivided into
    hexahedra: "quad" and "hex" name the same in 3D, as on the box."""
    if cells == "simplex" or cells == "quad" or (cells == "hex" and geometry.dim == 3):
        return
    raise SceneError(
        f"geometry.cells: the {geometry.shape} (dim = {geometry.dim}) is meshed with simplices or "
        f"quadrilaterals; allowed: simplex, quad"
    )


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
    except ValueError:  # a NUL byte in the name
        raise SceneError(f"{key}: {_short(str(path))} cannot be used (it contains a NUL byte)") from None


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
    except ValueError:  # Python's 4300-digit limit on an integer (not a TOMLDecodeError)
        raise SceneError(
            f"{_huge_integer_key(text)}: an integer of over 4300 digits is not a scene value"
        ) from None
    scene = parse(data, source=str(path.resolve()))
    for key in ("mesh", "geo"):
        given = getattr(scene.geometry, key)
        if given is not None and not Path(given).is_absolute():
            resolved = str((path.parent / given).resolve())
            scene = replace(scene, geometry=replace(scene.geometry, **{key: resolved}))
    return scene


def _huge_integer_key(text: str) -> str:
    """The dotted key (``section.key``) of the first integer of over 4300 digits in TOML text:
    the last ``key =`` at or before it under the last ``[table]`` header."""
    table, key = "", "scene file"
    for line in text.splitlines():
        head = re.match(r"\s*\[+\s*([A-Za-z0-9_.-]+)\s*\]+", line)
        if head:
            table = head.group(1)
            continue
        assign = re.match(r"\s*([A-Za-z0-9_.-]+)\s*=", line)
        if assign:
            key = f"{table}.{assign.group(1)}" if table else assign.group(1)
        if re.search(r"\d{4301}", line.replace("_", "")):
            return key
    return key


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
            elif head == "electrodes":
                top["electrodes"] = _electrodes(value)
            elif head in _SECTIONS:
                if not isinstance(value, dict):
                    raise SceneError(f"{head}: must be a dict of {head} keys, got {_short(value)}")
                sections.setdefault(head, {}).update(value)
            else:
                raise _unknown_override(key)
        elif head in _SECTIONS:
            sections.setdefault(head, {})[rest] = value
        else:
            raise _unknown_override(key)
    new = dict(top)
    if "model" in new:
        from . import levels

        levels.get(new["model"])
    for name, table in sections.items():
        cls = _SECTIONS[name]
        table = _time_table(table) if name == "time" else table
        checked = _section(name, cls, table)  # names and types, like the file
        new[name] = replace(getattr(scene, name), **{k: getattr(checked, k) for k in table})
    return validate(replace(scene, **new))


def _unknown_override(key) -> SceneError:
    """An override key that names no section: the closest dotted key, the sections allowed."""
    dotted = ["model", "species", "ask"]
    dotted += [f"{name}.{f.name}" for name, cls in _SECTIONS.items() for f in fields(cls)]
    hint = did_you_mean(str(key), dotted)
    return SceneError(
        f"{_dotted(key)}: unknown key{hint}; allowed: model, species, ask, "
        f"{', '.join(f'{s}.<key>' for s in _SECTIONS)}"
    )


# ---------------------------------------------------------------- types (a Scene built in Python)
def _typed_section(name: str, cls, value):
    """A section object with every value checked (and converted) as the file's would be."""
    if not isinstance(value, cls):
        raise SceneError(
            f"{name}: must be a gelfem.scene.{cls.__name__} (or, in Scene.with_ and overrides, "
            f"a dict of {name} keys), got {_short(value)}"
        )
    changes = {}
    for f in fields(cls):
        v = getattr(value, f.name)
        default = f.default if f.default is not MISSING else None
        checked = _coerce(f"{name}.{f.name}", v, default, str(f.type))
        if checked is not v:
            changes[f.name] = checked
    return replace(value, **changes) if changes else value


def _typed_species(value) -> tuple[Species, ...]:
    if not isinstance(value, (tuple, list)) or not value:
        raise SceneError(f"species: must be a non-empty tuple of gelfem.scene.Species, got {_short(value)}")
    out = []
    for i, sp in enumerate(value):
        if not isinstance(sp, Species):
            raise SceneError(f"species[{i}]: must be a gelfem.scene.Species(name, z, D), got {_short(sp)}")
        out.append(_typed_section(f"species[{i}]", Species, sp))
    return tuple(out)


def _typed_electrodes(value) -> tuple[Electrode, ...]:
    if not isinstance(value, (tuple, list)):
        raise SceneError(f"electrodes: must be a tuple of gelfem.scene.Electrode, got {_short(value)}")
    out = []
    for i, e in enumerate(value):
        if not isinstance(e, Electrode):
            raise SceneError(
                f"electrodes[{i}]: must be a gelfem.scene.Electrode(boundary, kind), got {_short(e)}"
            )
        out.append(_typed_section(f"electrodes[{i}]", Electrode, e))
    return tuple(out)


def _typed(s: Scene) -> Scene:
    """The scene with every field's type checked as a file's would be (lists of numbers
    become tuples, a dict of PETSc options its sorted pairs); SceneError naming the key."""
    if not isinstance(s, Scene):
        raise SceneError(f"scene: must be a gelfem.scene.Scene, got {type(s).__name__}")
    if not isinstance(s.model, str):
        raise SceneError(f"model: must be a string, got {_short(s.model)}")
    if not isinstance(s.source, str):
        raise SceneError(f"source: must be a string, got {_short(s.source)}")
    changes: dict[str, Any] = {n: _typed_section(n, cls, getattr(s, n)) for n, cls in _SECTIONS.items()}
    changes["species"] = _typed_species(s.species)
    changes["electrodes"] = _typed_electrodes(s.electrodes)
    if s.ask is not None:
        changes["ask"] = _ask(s.ask)
    return replace(s, **changes)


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


def check_ask(s: Scene) -> None:
    """A level that chooses the level (model = "auto") needs to know what is asked."""
    if s.ask is None:
        raise SceneError(f"ask: missing; model = {s.model!r} needs a list from {', '.join(ASK_ITEMS)}")
    if not s.ask:
        raise SceneError(f"ask: model = {s.model!r} needs at least one of {', '.join(ASK_ITEMS)}")
    if "actuation" in s.ask and not s.electrodes:
        raise SceneError(
            "ask: actuation is the deformation under [[electrodes]], and the scene has none; add "
            "[[electrodes]] or ask for deformation"
        )


def check_porous_media(s: Scene) -> None:
    """The porous-media level: symmetry planes hold the gel in place (or the clamped end of a
    whole strip: the clamp passes solvent and ions like the other faces); free, walls or
    clamped-end."""
    g = s.geometry
    if s.mechanics.boundary == "clamped-end":
        return  # geometry checks it: a strip without symmetry planes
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
    if equal or not t.adaptive or t.longest <= t.dt_initial:
        dt = t.dt_initial if (equal or not t.adaptive) else min(t.dt_initial, t.longest)
        return max(1, math.ceil(t.end / dt * (1 - 1e-12)))
    f = t.dt_ratio
    n_ramp = math.ceil(math.log2(t.longest / t.dt_initial) / math.log2(f) - 1e-12)
    t_ramp = t.dt_initial * (f**n_ramp - 1.0) / (f - 1)
    if t_ramp >= t.end:
        return max(1, math.ceil(math.log2(t.end / t.dt_initial * (f - 1) + 1.0) / math.log2(f) - 1e-12))
    return n_ramp + max(1, math.ceil((t.end - t_ramp) / t.longest * (1 - 1e-12)))


def _validate_geometry(s: Scene) -> None:
    from .geometry.shapes import extents

    g = s.geometry
    _choice("geometry.dim", g.dim, choices("geometry.dim"))
    _validate_shape(g)
    for key, sides in (("geometry.bath", g.bath), ("geometry.gel", g.gel)):
        for v in sides:
            _within(key, v, "geometry.bath")
    for i, (b, gl) in enumerate(zip(g.bath, extents(g.shape, g.dim, g.gel))):
        if not gl < b:
            raise SceneError(
                f"geometry.gel: the gel's extent along axis {i} ({gl} m) must be smaller than the "
                f"bath side ({b} m), the gel sits inside the bath"
            )
    _choice("geometry.symmetry", g.symmetry, SYMMETRIES[g.dim])
    _choice("geometry.cells", g.cells, choices("geometry.cells"))
    for key in ("interface_size", "bulk_size"):
        if getattr(g, key) is not None:
            _within(f"geometry.{key}", getattr(g, key))
    if not (1.0 < g.growth <= 3.0):
        raise SceneError(f"geometry.growth: must be in (1, 3], got {g.growth}")
    if g.mesh is not None and not g.mesh.strip():
        raise SceneError("geometry.mesh: must name a .msh file, got an empty string")
    _validate_script(g)


EXTENTS = {"box": "side lengths", "sphere": "[diameter]", "cylinder": "[diameter, length]"}


def _validate_shape(g: Geometry) -> None:
    """geometry.shape and the number of its extents in geometry.gel; the bath's sides."""
    from .geometry.shapes import extent_counts

    _choice("geometry.shape", g.shape, choices("geometry.shape"))
    if g.shape != "box":
        _check_shape_cells(g, g.cells)
    if g.shape != "box" and g.dim == 1:
        raise SceneError(f"geometry.shape: {g.shape!r} needs geometry.dim = 2 or 3; allowed in 1D: box")
    if len(g.bath) != g.dim:
        raise SceneError(f"geometry.bath: needs {g.dim} side lengths for dim = {g.dim}, got {len(g.bath)}")
    counts = extent_counts(g.shape, g.dim)
    if len(g.gel) not in counts:
        strip = "[length, thickness]" if g.dim == 2 else "[length, thickness, width]"
        what = {**EXTENTS, "strip": strip}[g.shape]
        if g.shape == "box":
            what = f"{g.dim} side lengths"
        raise SceneError(
            f"geometry.gel: the {g.shape} (dim = {g.dim}) needs {' or '.join(map(str, counts))} "
            f"numbers ({what}), got {len(g.gel)}"
        )


def _validate_script(g: Geometry) -> None:
    """geometry.geo: a .geo file, not beside geometry.mesh or a shape."""
    if g.geo is None:
        return
    if not g.geo.strip() or not g.geo.endswith(".geo"):
        raise SceneError(f"geometry.geo: must name a Gmsh .geo script, got {_short(g.geo)}")
    if g.mesh is not None:
        raise SceneError("geometry.geo: give geometry.geo or geometry.mesh, not both")
    if g.shape != "box":
        raise SceneError(f"geometry.geo: the script is the shape; drop geometry.shape = {g.shape!r}")


def _validate_gel(s: Scene) -> None:
    gel = s.gel
    for key in ("fixed_charge", "shear_modulus", "chi", "solvent_molar_volume", "permeability"):
        _within(f"gel.{key}", getattr(gel, key))
    if not (0.0 < gel.polymer_fraction < 1.0):
        raise SceneError(f"gel.polymer_fraction: must be in (0, 1), got {gel.polymer_fraction}")
    _choice("gel.network", gel.network, choices("gel.network"))
    if not (-1.0 < gel.poisson_ratio < 0.5):
        raise SceneError(f"gel.poisson_ratio: must be in (-1, 0.5), got {gel.poisson_ratio}")


def _validate_auto(s: Scene) -> None:
    """``ask`` (what model = "auto" answers) and ``[auto]``."""
    for item in s.ask or ():
        _choice("ask", item, ASK_ITEMS)
    _positive("auto.tolerance", s.auto.tolerance)
    for t in s.auto.times:
        _within("auto.times", t)


def _validate_bath(s: Scene) -> None:
    _within("bath.salt_initial", s.bath.salt_initial)
    _within("bath.salt", s.bath.salt)
    if s.bath.transport is not None:
        _choice("bath.transport", s.bath.transport, choices("bath.transport"))
    if s.bath.unstirred_layer is not None:
        _within("bath.unstirred_layer", s.bath.unstirred_layer)
    _validate_other_bath(s)


def _validate_other_bath(s: Scene) -> None:
    """A second bath: its face and its salt together, a face of the whole bath's box."""
    b, g = s.bath, s.geometry
    if (b.other_face is None) != (b.other_salt is None):
        given, missing = (
            ("other_face", "other_salt") if b.other_salt is None else ("other_salt", "other_face")
        )
        raise SceneError(f"bath.{missing}: a second bath needs both; bath.{given} is given without it")
    _within("bath.other_pressure", b.other_pressure)
    _within("bath.other_current", b.other_current)
    if b.other_face is None:
        for name in ("other_pressure", "other_current"):
            if getattr(b, name) != 0:
                raise SceneError(f"bath.{name}: a second bath's value needs bath.other_face (and other_salt)")
        return
    _choice("bath.other_face", b.other_face, choices("bath.other_face")[: 2 * g.dim])
    _within("bath.other_salt", b.other_salt)
    if g.symmetry != "none":
        raise SceneError(
            f"bath.other_face: a second bath needs the whole domain, geometry.symmetry = \"none\" "
            f"(got {g.symmetry!r}: a symmetry plane is no bath)"
        )


def _validate_two_baths(s: Scene) -> None:
    """A second bath needs a level whose every block holds it (a bath on the mesh that does
    not move: its transport, potential and their face conditions), monolithic, LU."""
    from . import levels

    if s.bath.other_face is None:
        return
    if s.electrodes:
        raise SceneError(
            "bath.other_face: a second bath beside [[electrodes]] is not built (the electrodes' "
            "faces and the second bath's would share the outer boundary); use one or the other"
        )
    lv = levels.compose(s)
    if lv.domain != "gel+bath" or not lv.finite_element or not all(b.two_baths for b in lv.blocks):
        takes = (
            'chemo-electric, chemo-electro-mechanical with mechanics.solvent = "darcy", or '
            'electroneutral with bath.transport = "diffusion"'
        )
        raise SceneError(
            f"bath.other_face: a second bath is for a fixed gel between baths on the mesh ({takes}); "
            f"model = {s.model!r}{' with its bath stirred' if lv.domain == 'gel' else ''} cannot take it"
        )
    _check_other_drives(s, lv)
    n = s.numerics
    if n.coupling != "monolithic" or n.solver != "lu":
        raise SceneError(
            "bath.other_face: a second bath's face condition (zero net current) is solved monolithic "
            f"with LU; got numerics.coupling = {n.coupling!r}, numerics.solver = {n.solver!r}"
        )


def _check_other_drives(s: Scene, lv) -> None:
    """A pressure on the second bath needs a permeating solvent, a current the Debye-resolved
    face (its multiplier row carries the current)."""
    if s.bath.other_pressure != 0 and not any(b.permeates for b in lv.blocks):
        raise SceneError(
            f"bath.other_pressure: a pressure difference drives the solvent through the gel; model = "
            f"{s.model!r} has no permeating solvent (use chemo-electro-mechanical, "
            'mechanics.solvent = "darcy")'
        )
    if s.bath.other_current != 0 and lv.block("floating_face") is None:
        raise SceneError(
            f"bath.other_current: a current through the membrane is for the Debye-resolved levels "
            f"(chemo-electric, chemo-electro-mechanical); model = {s.model!r} holds zero current"
        )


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


def _validate_electrodes(s: Scene) -> None:
    from .electrodes import validate_electrodes

    validate_electrodes(s)


def _validate_level(s: Scene) -> None:
    """The level's checks and its blocks' (e.g. charged species)."""
    from . import levels

    levels.get(s.model).validate(s)


def _validate_physics(s: Scene) -> None:
    for key in ("temperature", "relative_permittivity", "permittivity_scaling"):
        _within(f"physics.{key}", getattr(s.physics, key))


def _validate_time(s: Scene) -> None:
    t = s.time
    for key in ("end", "dt_initial", "dt_max", "tolerance", "steady_tolerance", "steady_limit"):
        if getattr(t, key) is not None:
            _within(f"time.{key}", getattr(t, key))
    _choice("time.scheme", t.scheme, choices("time.scheme"))
    _int_within("time.max_slabs", t.max_slabs)
    _int_within("time.dt_ratio", t.dt_ratio)


def _validate_numerics(s: Scene) -> None:
    from . import levels

    n, level = s.numerics, levels.get(s.model)
    _choice("numerics.variable", n.variable, choices("numerics.variable"))
    _choice("numerics.degree", n.degree, choices("numerics.degree"))
    _validate_displacement_degree(n)
    _choice("numerics.solver", n.solver, choices("numerics.solver"))
    _choice("numerics.coupling", n.coupling, choices("numerics.coupling"))
    if n.coupling not in level.couplings:
        raise SceneError(
            f"numerics.coupling: the {s.model} model is {' or '.join(level.couplings)} only, "
            f"got {n.coupling!r}"
        )
    _validate_solver(s, level)
    for key in ("newton_rtol", "newton_atol", "newton_stol"):
        _within(f"numerics.{key}", getattr(n, key))
    _int_within("numerics.newton_max_it", n.newton_max_it)
    _within("numerics.pressure_stabilisation", n.pressure_stabilisation)
    if n.pressure_stabilisation > 0 and not level.takes_darcy:
        raise SceneError(
            "numerics.pressure_stabilisation: only a level with a Darcy solvent has it (its "
            f"P1-P1 displacement and solvent); model = {s.model!r} takes 0"
        )


def _validate_displacement_degree(n) -> None:
    if n.displacement_degree is None:
        return
    _choice("numerics.displacement_degree", n.displacement_degree, choices("numerics.displacement_degree"))
    if n.displacement_degree < n.degree:
        raise SceneError(
            f"numerics.displacement_degree: must be at least numerics.degree = {n.degree}, "
            f"got {n.displacement_degree}"
        )
    if n.displacement_degree != n.degree and n.solver == "kronecker":
        raise SceneError(
            "numerics.displacement_degree: the kronecker solver needs one element for every "
            f"field (numerics.degree = {n.degree}); use numerics.solver = \"lu\" or \"iterative\""
        )


def _validate_solver(s: Scene, level) -> None:
    """The solver is one the level takes (kronecker: a monolithic dG(1) run)."""
    from . import levels

    n, t = s.numerics, s.time
    if n.solver not in level.solvers:
        takes = [lv.name for lv in levels.by_cost(lambda lv: n.solver in lv.solvers and lv.finite_element)]
        raise SceneError(
            f"numerics.solver: {n.solver!r} is not for model = {s.model!r}; it takes "
            f"{', '.join(level.solvers)} ({n.solver!r} is for {', '.join(takes)})"
        )
    if n.solver == "kronecker" and (t.scheme != "dG1" or n.coupling != "monolithic"):
        raise SceneError(
            "numerics.solver: \"kronecker\" preconditions the dG(1) slab of a monolithic run; "
            f"got time.scheme = {t.scheme!r}, numerics.coupling = {n.coupling!r} (use \"lu\")"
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
            else f"time.dt_max = {t.longest:g} s"
        )
        raise SceneError(
            f"time.end / time.max_slabs: reaching time.end = {t.end:g} s takes at "
            f"least {need} slabs at {step}, more than time.max_slabs = "
            f"{t.max_slabs}; raise time.dt_max or time.max_slabs, or lower time.end"
        )


def _validate_mechanics(s: Scene) -> None:
    from . import levels

    m = s.mechanics
    _choice("mechanics.boundary", m.boundary, choices("mechanics.boundary"))
    if m.boundary == "clamped-end" and s.geometry.symmetry != "none":
        raise SceneError(
            f"mechanics.boundary: \"clamped-end\" holds the face x = -gel/2 of the whole gel; "
            f"it needs geometry.symmetry = \"none\", got {s.geometry.symmetry!r}"
        )
    _choice("mechanics.solvent", m.solvent, choices("mechanics.solvent"))
    if m.solvent == "darcy" and not levels.get(s.model).takes_darcy:
        darcy = [lv.name for lv in levels.by_cost(lambda lv: lv.takes_darcy)]
        raise SceneError(
            f"mechanics.solvent: \"darcy\" is for model = {' or '.join(darcy)}, "
            f"got model = {s.model!r} (no deforming gel)"
        )
    _within("mechanics.eigen_pressure", m.eigen_pressure)
    lv = levels.compose(s)
    if m.maxwell_stress and not (lv.is_deforming and lv.resolves_debye and lv.domain == "gel+bath"):
        raise SceneError(
            "mechanics.maxwell_stress: the electric stress needs a resolved potential (its double "
            f"layer) and a deforming gel + bath: model = chemo-electro-mechanical; got model = {s.model!r}"
        )
    if m.eigen_pressure != 0.0 and m.couple_ions:
        raise SceneError(
            "mechanics.eigen_pressure: only used with mechanics.couple_ions = false "
            f"(got {m.eigen_pressure} Pa with the ions coupled)"
        )


def _validate_discrete(s: Scene) -> None:
    d = s.discrete
    _choice("discrete.beam", d.beam, choices("discrete.beam"))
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


def _validate_output(s: Scene) -> None:
    _int_within("output.every", s.output.every)
    _int_within("output.checkpoint_every", s.output.checkpoint_every)
    _within("output.checkpoint_seconds", s.output.checkpoint_seconds)


def _validate_equilibrium(s: Scene) -> None:
    """The levels that swell need a swelling equilibrium (the statistical theory)."""
    from . import levels

    level = levels.get(s.model)
    if not level.swelling_theory:
        return
    from .theory.swelling import NoEquilibrium, check_equilibrium

    try:
        # the homogeneous theory may hold c_A0 (physics.swell_fixed_charge = false)
        check_equilibrium(s, s.physics.swell_fixed_charge if level.homogeneous else True)
    except NoEquilibrium as err:
        raise SceneError(str(err)) from None


# one validator per section, in the order their messages take precedence
VALIDATORS = (
    _validate_geometry,
    _validate_gel,
    _validate_auto,
    _validate_bath,
    _validate_species,
    _validate_electrodes,
    _validate_level,
    _validate_two_baths,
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
    """Check the types and then every value of a scene (each section's validator in turn);
    the scene, its values in the types a file gives (a Scene built in Python is checked as
    a file is)."""
    s = _typed(s)
    for check in VALIDATORS:
        check(s)
    return s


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
