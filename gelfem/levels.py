"""The model registry: ``model = "..."`` in a scene -> its :class:`Level`.

Importable without dolfinx (scene validation and the command line read it).

Design, for whoever adds a level
--------------------------------
* A **level** is a frozen composition: a name, a domain (``"gel+bath"``: the gel in its
  bath, or ``"gel"``: the gel alone), the field **blocks** it couples, and what it knows of
  itself: what it answers (``answers``: items of a scene's ``ask``), what it leaves out
  (``leaves_out``: names of ``gelfem.auto``'s estimates), its cost rank, whether it deforms,
  the solvers and couplings it takes, its reference level in ``gelfem compare``, its plot
  style, scene checks of its own, and whether it can continue a stopped run. auto, compare,
  bench, the guard and scene validation read these attributes; no other module keeps a table
  of model names.
* **Options** are choices made when the level is composed for a scene: ``options`` maps a
  scene key to {value: ``Variant``} (extra blocks, another domain), e.g.
  ``mechanics.solvent = "darcy"`` adds the Darcy solvent block. ``level.composed(scene)`` is
  the level with the scene's choices; ``compose(scene)`` that of the scene's model. Blocks
  never read such a flag themselves.
* A **block** (``gelfem.fem.blocks.base.Block``, null-object defaults for every hook) owns
  its fields (each with its element), residual terms, boundary conditions, start values,
  slab-control indicator and outputs (history columns, summary values, nodal fields).
* **One driver**: every level runs through its ``runner`` (``"module:function"``, called as
  ``run(scene, out, comm=, workspace=, resume=)``); the FE levels share ``gelfem.fem.driver``
  (equilibrium, bath exchange, the stepper of ``numerics.coupling`` yielding slabs to the
  output hooks, one summary builder), the discrete elements and the statistical theory have
  steppers of their own on the same pattern.

Adding a level = one file defining its blocks (if new) and one call::

    from gelfem import levels
    from gelfem.fem.blocks.ions import IonTransport
    levels.register(levels.Level("diffusion", "gel+bath", (IonTransport(),)))

(built-in levels are listed in ``_builtin`` below; tests/test_toy_level.py registers two from
outside the package).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from .scene import Scene

FE_RUNNER = "gelfem.fem.driver:run"
DOMAINS = ("gel+bath", "gel")


@dataclass(frozen=True)
class Variant:
    """What one value of an option adds to a level: blocks (after the level's own), optionally
    another domain, and what the level then leaves out besides its own ``leaves_out`` (names
    of ``gelfem.estimates``) and costs besides its ``cost`` (auto ranks the settings by it)."""

    blocks: tuple = ()
    domain: str | None = None
    leaves_out: tuple[str, ...] = ()
    cost: float = 0.0


@dataclass(frozen=True)
class Level:
    name: str
    domain: str = "gel+bath"  # "gel+bath" | "gel"
    blocks: tuple = ()  # gelfem.fem.blocks Block instances, in layout order
    runner: str = FE_RUNNER  # "module:function", imported when the level runs
    serial: bool = False  # numpy runner: rank 0 computes under mpirun
    couplings: tuple[str, ...] = ("monolithic",)
    checks: tuple[Callable, ...] = ()  # scene -> None, raise SceneError
    description: str = ""
    resumable: bool = True  # its runner writes checkpoints and takes ``resume=True``
    answers: tuple[str, ...] = ()  # items of a scene's ``ask`` the level answers
    leaves_out: tuple[str, ...] = ()  # what it omits (gelfem.auto's estimates by name)
    cost: int = 0  # rank: cheaper levels first (auto, compare's order)
    deforms: bool | None = None  # None: whether a block has the displacement "d"
    solvers: tuple[str, ...] = ("lu", "iterative")  # numerics.solver values it takes
    preconditioner: str | None = None  # fem.solvers.build.PRECONDITIONERS key ("iterative")
    kronecker_low_rank: bool = False  # kronecker: S factorised in MUMPS's low-rank factors
    references: tuple[str, ...] = ()  # gelfem compare: the levels its rows are compared with
    # (the first that ran)
    homogeneous: bool = False  # the gel as one homogeneous state (no fields): the theory
    style: dict = field(default_factory=dict)  # plot style (matplotlib: ls, marker, label)
    options: dict = field(default_factory=dict)  # scene key -> {value: Variant}
    swelling_theory: bool = False  # its reference state comes from the swelling equilibrium
    compare_overrides: Callable | None = None  # scene -> dict: what compare changes for it
    in_compare: bool = True  # gelfem compare runs it
    lattice: bool = False  # its mesh is a particle lattice (the discrete elements)
    auto_candidate: bool = True  # model = "auto" may choose it
    chooser: bool = False  # it chooses the level to run from the scene's ``ask`` (auto)

    def __post_init__(self) -> None:
        if self.domain not in DOMAINS:
            raise ValueError(f"Level {self.name}: domain must be 'gel+bath' or 'gel'")

    @property
    def finite_element(self) -> bool:
        return self.runner == FE_RUNNER

    @property
    def meshed(self) -> bool:
        """Whether the level runs on a mesh (finite elements, or a lattice built from one)."""
        return self.finite_element or self.lattice

    @property
    def is_deforming(self) -> bool:
        if self.deforms is not None:
            return self.deforms
        return any(b.deforms for b in self.blocks)

    @property
    def resolves_debye(self) -> bool:
        return any(b.resolves_debye for b in self.blocks)

    @property
    def fixed_domain(self) -> bool:
        """A finite element level on a domain that does not move."""
        return self.finite_element and not self.is_deforming

    def block(self, name: str):
        """The block called ``name`` (None if the level has none)."""
        return next((b for b in self.blocks if b.name == name), None)

    def option_values(self, key: str) -> tuple:
        return tuple(self.options.get(key, {}))

    @property
    def takes_darcy(self) -> bool:
        """Whether the solvent permeates (always, or with ``mechanics.solvent = "darcy"``)."""
        return "darcy" in self.option_values("mechanics.solvent") or any(b.permeates for b in self.blocks)

    def composed(self, scene: Scene) -> Level:
        """This level with the scene's choices of its options (blocks added, domain); a
        value None takes the option's first choice (the level's default)."""
        blocks, domain = self.blocks, self.domain
        for key, choices in self.options.items():
            value = _value(scene, key)
            variant = choices.get(next(iter(choices)) if value is None else value)
            if variant is None:
                continue
            blocks = blocks + tuple(variant.blocks)
            domain = variant.domain or domain
        if blocks is self.blocks and domain == self.domain:
            return self
        return replace(self, blocks=blocks, domain=domain, options={})

    def validate(self, scene: Scene) -> None:
        for key, choices in self.options.items():
            value = _value(scene, key)
            if value is not None and value not in choices:
                from .scene import SceneError

                allowed = ", ".join(map(str, choices))
                raise SceneError(f"{key}: {value!r} is not for model = {self.name!r}; allowed: {allowed}")
        for check in self.checks:
            check(scene)
        for b in self.composed(scene).blocks:
            b.validate(scene)

    def load_runner(self) -> Callable:
        import importlib

        module, func = self.runner.split(":")
        return getattr(importlib.import_module(module), func)


def _value(scene: Scene, key: str):
    section, _, name = key.partition(".")
    return getattr(getattr(scene, section), name)


_LEVELS: dict[str, Level] = {}


def _builtin() -> None:
    for level in (*_homogeneous_and_gel_levels(), *_gel_in_bath_levels(), *_other_levels()):
        _LEVELS.setdefault(level.name, level)


def _statistical_level(options) -> Level:
    from .scene import check_charged_species

    return Level(
        "statistical",
        "gel",
        (),
        "gelfem.theory.statistical:run",
        serial=True,
        checks=(check_charged_species,),
        description="Flory-Rehner + Donnan equilibrium swelling (numpy/scipy)",
        resumable=False,  # no time: nothing to continue
        answers=("equilibrium",),
        leaves_out=("electroneutrality", "homogeneous_state", "maxwell_stress"),
        cost=0,
        deforms=False,
        solvers=("lu", "iterative", "kronecker"),
        swelling_theory=True,
        homogeneous=True,
        options=options,
        style={"ls": "none", "marker": "s", "label": "statistical theory"},
    )


def _homogeneous_and_gel_levels() -> tuple[Level, ...]:
    from .fem.blocks.bath_electrodes import BathElectrodes
    from .fem.blocks.electroneutral import BathElectroneutrality, ElectrochemicalTransport, Electroneutrality
    from .fem.blocks.membrane import ReservoirFace
    from .fem.blocks.network import BathMeshMotion, NetworkMechanics
    from .fem.blocks.solvent import DarcySolvent
    from .scene import check_porous_media

    either = {"bath.transport": {"stirred": Variant(), "diffusion": Variant()}}  # nothing moves
    stirred = Variant(leaves_out=("stirred_bath",))  # Donnan values of the far bath on the surface
    bath = (BathElectroneutrality(), BathElectrodes())  # at rest on the mesh, reversible electrodes
    at_rest = {"stirred": stirred, "diffusion": Variant((*bath, ReservoirFace()), "gel+bath", cost=0.5)}
    moving = {"stirred": stirred, "diffusion": Variant((*bath, BathMeshMotion()), "gel+bath", cost=0.5)}
    return (
        _statistical_level(either),
        Level(
            "electroneutral",
            "gel",
            (ElectrochemicalTransport(), Electroneutrality()),
            description="the gel alone: Nernst-Planck, potential from electroneutrality, Donnan "
            "surface values",
            answers=("equilibrium", "kinetics"),
            leaves_out=("electroneutrality", "rigid_gel", "maxwell_stress"),
            cost=1,
            preconditioner="multiplier",
            options={"bath.transport": at_rest},
            references=("chemo-electric",),
            style={"ls": ":"},
        ),
        Level(
            "porous-media",
            "gel",
            (
                ElectrochemicalTransport(),
                Electroneutrality(),
                NetworkMechanics(switch_at_exchange=True),
                # Darcy without the electric body force: its k -> infinity limit is the
                # instant solvent's (tested); the electro-osmotic coupling is the full model's
                DarcySolvent(electro_osmosis=False),
            ),
            checks=(check_porous_media,),
            description="electroneutral gel + network + Darcy solvent (TPM), swelling kinetics",
            # actuation: with bath.transport = "diffusion" and reversible electrodes
            answers=("equilibrium", "kinetics", "deformation", "actuation"),
            leaves_out=("electroneutrality", "electro_osmosis", "maxwell_stress"),
            cost=2,
            preconditioner="porous",
            options={"bath.transport": moving},
            references=("statistical",),
            style={"ls": "-."},
        ),
    )


def _gel_in_bath_levels() -> tuple[Level, ...]:
    from .fem.blocks.electrodes import Electrodes
    from .fem.blocks.ions import IonTransport, Poisson
    from .fem.blocks.membrane import FloatingFace
    from .fem.blocks.network import BathMeshMotion, NetworkMechanics
    from .fem.blocks.solvent import DarcySolvent, InstantSolvent

    solvent = {
        # the k -> infinity limit of Darcy's law without the ions' forces on the fluid
        "instant": Variant((InstantSolvent(),), leaves_out=("instant_solvent", "electro_osmosis")),
        "darcy": Variant((DarcySolvent(),), cost=0.5),
    }
    on_mesh = {"diffusion": Variant()}  # the bath at rest on the mesh, its double layer resolved
    return (
        Level(
            "chemo-electric",
            "gel+bath",
            (IonTransport(), Poisson(), FloatingFace(), Electrodes()),
            couplings=("monolithic", "staggered"),
            description="Nernst-Planck + Poisson, space-time dG(q)",
            answers=("equilibrium", "kinetics", "double_layer"),
            leaves_out=("rigid_gel", "maxwell_stress"),
            cost=3,
            solvers=("lu", "iterative", "kronecker"),
            preconditioner="potential",
            kronecker_low_rank=True,
            options={"bath.transport": on_mesh},
            references=("electroneutral",),
            style={"ls": "-"},
        ),
        Level(
            "chemo-electro-mechanical",
            "gel+bath",
            # FloatingFace: a second bath (a membrane; with the Darcy solvent, its pressure)
            (IonTransport(), Poisson(), NetworkMechanics(), BathMeshMotion(), Electrodes(), FloatingFace()),
            description="the chemo-electric level coupled to the gel's displacement (and, with "
            'mechanics.solvent = "darcy", the solvent\'s permeation)',
            answers=("equilibrium", "kinetics", "deformation", "double_layer", "actuation"),
            leaves_out=("maxwell_stress",),  # auto leaves the (opt-in) Maxwell stress off
            cost=4,
            solvers=("lu", "iterative", "kronecker"),
            preconditioner="potential",
            options={"mechanics.solvent": solvent, "bath.transport": on_mesh},
            swelling_theory=True,
            references=("statistical",),
            style={"ls": "--"},
        ),
    )


def _other_levels() -> tuple[Level, ...]:
    from .scene import check_ask, check_charged_species

    return (
        Level(
            "discrete-element",
            "gel",
            (),
            "gelfem.de.runner:run",
            serial=True,
            checks=(check_charged_species, _check_lattice_dimension, _check_chemical_times),
            description="particles and Hrennikoff beams (numpy/scipy)",
            answers=("equilibrium", "kinetics", "deformation"),
            leaves_out=(
                "electroneutrality",
                "stirred_bath",
                "instant_solvent",
                "electro_osmosis",
                "maxwell_stress",
                "staggered_coupling",
            ),
            cost=5,
            deforms=True,
            solvers=("lu", "iterative", "kronecker"),
            swelling_theory=True,
            references=("statistical",),
            style={"ls": "none", "marker": "o", "label": "discrete elements"},
            compare_overrides=_lattice_overrides,
            options={"bath.transport": {"stirred": Variant()}},  # Donnan values at the surface
            lattice=True,
            auto_candidate=False,
        ),
        Level(
            "auto",
            "gel",
            (),
            "gelfem.auto:run",
            checks=(check_ask, check_charged_species),
            description="the cheapest level answering the scene's `ask` (gelfem.api resolves it)",
            resumable=False,  # resolved to a concrete level before it runs
            solvers=("lu", "iterative", "kronecker"),
            options={
                "mechanics.solvent": {"instant": Variant(), "darcy": Variant()},
                "bath.transport": {"stirred": Variant(), "diffusion": Variant()},
            },
            in_compare=False,
            auto_candidate=False,
            chooser=True,
        ),
    )


def _check_lattice_dimension(scene: Scene) -> None:
    if scene.geometry.dim == 1:
        from .scene import SceneError

        raise SceneError(
            "geometry.dim: the discrete-element model needs dim = 2 or 3 (a lattice of particles), got 1"
        )


def _lattice_overrides(scene: Scene) -> dict:
    """compare: the lattice takes the gel's cells of ``bulk_size`` without the Debye grading
    (particles nm apart would need a critical step of 1e-10 s), as quads."""
    g = scene.geometry
    bulk = g.bulk_size if g.bulk_size is not None else min(g.gel) / 25
    return {"geometry.interface_size": bulk, "geometry.bulk_size": bulk, "geometry.cells": "quad"}


def register(level: Level, replace: bool = False) -> Level:
    """Add a level to the registry (``replace``: overwrite one of the same name)."""
    levels()
    if level.name in _LEVELS and not replace:
        raise ValueError(f"level {level.name!r} is registered already")
    _LEVELS[level.name] = level
    return level


def unregister(name: str) -> None:
    """Remove a level (tests that register a toy level clean up with this)."""
    levels().pop(name, None)


def levels() -> dict[str, Level]:
    if not _LEVELS:
        _builtin()
    return _LEVELS


def names() -> tuple[str, ...]:
    return tuple(levels())


def by_cost(predicate: Callable[[Level], bool] = lambda lv: True) -> tuple[Level, ...]:
    """The registered levels that satisfy ``predicate``, cheapest first."""
    return tuple(sorted((lv for lv in levels().values() if predicate(lv)), key=lambda lv: lv.cost))


def get(name: str) -> Level:
    """The level of a model name; SceneError naming ``model`` when it is not registered."""
    lv = levels().get(name)
    if lv is None:
        from .scene import SceneError, did_you_mean

        hint = did_you_mean(name, names())
        raise SceneError(f"model: {name!r} is not known{hint}; allowed: {', '.join(names())}")
    return lv


def compose(scene: Scene) -> Level:
    """The scene's level composed with the scene's choices (``Level.composed``)."""
    return get(scene.model).composed(scene)


def _check_chemical_times(scene: Scene) -> None:
    """The DE chemical steps are spaced in advance up to time.end: no steady-state stop."""
    if scene.time.steady:
        from .scene import SceneError

        raise SceneError(
            'time.end: "steady" is for the finite element levels; the discrete-element model '
            "spaces its chemical steps up to a given end time: give time.end in s"
        )
