"""Statistical theory (numpy/scipy only): Donnan equilibrium, Poisson-Boltzmann interface,
Flory-Rehner swelling. Also the oracles every other level is tested against."""

from .donnan import DonnanState, donnan_1to1, donnan_state, osmotic_pressure  # noqa: F401
from .poisson_boltzmann import interface_potential, pb_profile  # noqa: F401
from .swelling import BathIons, Material, equilibrium_stretch, swelling_ratio  # noqa: F401
