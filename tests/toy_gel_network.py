"""A gel-only level from outside the package, in one file: the electroneutral gel with its
network's mechanics and no solvent flow (the solvent follows at once: quasi-static), composed
of the package's blocks and registered through the registry alone."""

from gelfem import levels
from gelfem.fem.blocks.electroneutral import ElectrochemicalTransport, Electroneutrality
from gelfem.fem.blocks.network import NetworkMechanics

GEL_NETWORK = levels.Level(
    "toy-gel-network",
    "gel",
    (ElectrochemicalTransport(), Electroneutrality(), NetworkMechanics()),
    description="electroneutral gel + network, the solvent instant (no Darcy flow)",
    answers=("equilibrium", "kinetics", "deformation"),
    auto_candidate=False,
    swelling_theory=True,
)
