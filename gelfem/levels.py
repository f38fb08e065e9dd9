"""The model registry: ``model = "..."`` in a scene -> its :class:`Level`.

Importable without dolfinx (scene validation and the command line read it).

Design, for whoever adds a level
--------------------------------
* A **level** is a frozen composition: a name, a domain (``"gel+bath"``: the gel in its
  bath, or ``"gel"``: the gel alone), the field **blocks** it couples, how it runs (the
  dotted path of a runner ``run(scene, out, **kw) -> dict``), whether that runner is a serial
  numpy code (statistical theory, discrete elements: rank 0 computes under mpirun), the
  couplings it accepts (``numerics.coupling``), scene checks of its own and whether it can
  continue a stopped run (``resumable``: its runner writes ``checkpoint.npz`` and takes
  ``resume=True``; ``gelfem run --resume`` refuses the others with exit 2).
* A **block** (``gelfem.fem.blocks.Block``, null-object defaults for every hook) owns its
  fields and says, for the mixed space and the solver:
    - ``fields(scene)``: (name, components) of its fields, e.g. ``(("phi", 1),)``; every
      field is Lagrange of ``numerics.degree`` in one blocked element (``fem.layout``);
    - ``setup(scene, mesh, scales)``: its per-problem data (-> ``prob.parts[name]``);
    - ``steady(prob, U, V, m)`` and ``slab(prob, Us, Vs, old, sl, dt, m, src)``: its
      residual terms (U, V split by field name: ``U["phi"]``; absent fields are absent,
      so ``U.get("phi")`` is None on a level without a potential);
    - ``dirichlet(prob, space, copies)``, ``set_bath(prob, salt)``, ``initial(prob, start)``;
    - ``validate(scene)`` (raise ``SceneError``) and ``outputs(prob)``: output hooks
      (``gelfem.fem.outputs.Output``: history columns, summary values, files).
  Other blocks' fields are read by name only; deformation enters through
  ``prob.pullback(U)`` (identity without a field "d").
* The FE runner (``gelfem.fem.runner.run``) drives any FE level the same way: mesh
  (cached by the Python API), ``Problem`` from the blocks (``fem.chemo_electric.build``),
  equilibrium with the initial bath (Newton on the sum of the blocks' ``steady`` terms, from
  the blocks' ``initial`` values), the bath exchanged at t = 0, then the stepper chosen by
  ``numerics.coupling`` (``STEPPERS``: monolithic dG(q) slabs on the sum of the blocks'
  ``slab`` terms, or staggered) yields slabs to the output hooks (start / slab / finish /
  summary), and one summary builder (``gelfem.summary``) adds the fixed keys.

Adding a level = one file defining its blocks (if new) and one call::

    from gelfem import levels
    from gelfem.fem.blocks import IonTransport
    levels.register(levels.Level("diffusion", "gel+bath", (IonTransport(),)))

(built-in levels are listed in ``_builtin`` below; tests/test_toy_level.py registers one
from outside the package).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from .fem.blocks import Block
    from .scene import Scene

FE_RUNNER = "gelfem.fem.runner:run"


@dataclass(frozen=True)
class Level:
    name: str
    domain: str = "gel+bath"  # "gel+bath" | "gel"
    blocks: tuple = ()  # gelfem.fem.blocks.Block instances, in layout order
    runner: str = FE_RUNNER  # "module:function", imported when the level runs
    serial: bool = False  # numpy runner: rank 0 computes under mpirun
    couplings: tuple[str, ...] = ("monolithic",)
    checks: tuple[Callable, ...] = ()  # scene -> None, raise SceneError
    description: str = ""
    resumable: bool = True  # its runner writes checkpoints and takes ``resume=True``

    def __post_init__(self) -> None:
        if self.domain not in ("gel+bath", "gel"):
            raise ValueError(f"Level {self.name}: domain must be 'gel+bath' or 'gel'")

    @property
    def finite_element(self) -> bool:
        return self.runner == FE_RUNNER

    def block(self, name: str) -> Block | None:
        """The block called ``name`` (None if the level has none)."""
        return next((b for b in self.blocks if b.name == name), None)

    def validate(self, scene: Scene) -> None:
        for check in self.checks:
            check(scene)
        for b in self.blocks:
            b.validate(scene)

    def load_runner(self) -> Callable:
        import importlib

        module, func = self.runner.split(":")
        return getattr(importlib.import_module(module), func)


_LEVELS: dict[str, Level] = {}


def _builtin() -> None:
    from .fem.blocks import IonTransport, NetworkMechanics, Poisson
    from .fem.solvent import SolventFlow
    from .scene import check_charged_species, check_porous_media

    for level in (
        Level(
            "statistical",
            "gel",
            (),
            "gelfem.theory.statistical:run",
            serial=True,
            checks=(check_charged_species,),
            description="Flory-Rehner + Donnan equilibrium swelling (numpy/scipy)",
            resumable=False,  # no time: nothing to continue
        ),
        Level(
            "chemo-electric",
            "gel+bath",
            (IonTransport(), Poisson()),
            couplings=("monolithic", "staggered"),
            description="Nernst-Planck + Poisson, space-time dG(q)",
        ),
        Level(
            "chemo-electro-mechanical",
            "gel+bath",
            (IonTransport(), Poisson(), NetworkMechanics(), SolventFlow()),
            description="the chemo-electric level coupled to the gel's displacement (and, with "
            "mechanics.solvent = \"darcy\", the solvent's permeation)",
        ),
        Level(
            "discrete-element",
            "gel",
            (),
            "gelfem.de.runner:run",
            serial=True,
            checks=(check_charged_species,),
            description="particles and Hrennikoff beams (numpy/scipy)",
        ),
        Level(
            "electroneutral",
            "gel",
            (),
            "gelfem.fem.gel_runner:run",
            checks=(check_charged_species,),
            description="the gel alone: Nernst-Planck, potential from electroneutrality, Donnan "
            "surface values (own runner: fem.gel_runner)",
        ),
        Level(
            "porous-media",
            "gel",
            (),
            "gelfem.fem.gel_runner:run",
            checks=(check_charged_species, check_porous_media),
            description="electroneutral gel + network + Darcy solvent (TPM), swelling kinetics",
        ),
        Level(
            "auto",
            "gel",
            (),
            "gelfem.auto:run",
            checks=(check_charged_species,),
            description="the cheapest level answering the scene's `ask` (gelfem.api resolves it)",
            resumable=False,  # resolved to a concrete level before it runs
        ),
    ):
        _LEVELS.setdefault(level.name, level)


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


def get(name: str) -> Level:
    """The level of a model name; SceneError naming ``model`` when it is not registered."""
    lv = levels().get(name)
    if lv is None:
        from .scene import SceneError, did_you_mean

        hint = did_you_mean(name, names())
        raise SceneError(f"model: {name!r} is not known{hint}; allowed: {', '.join(names())}")
    return lv
