"""Physical constants, reference scales and nondimensionalisation.

x = L x~, t = (L^2/D_ref) t~, c = c_ref c~, psi = (RT/F) phi, sigma = RT c_ref sigma~.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

FARADAY = 96485.33212  # C/mol
GAS_CONSTANT = 8.314462618  # J/(mol K)
VACUUM_PERMITTIVITY = 8.8541878128e-12  # F/m


def thermal_voltage(temperature: float) -> float:
    """RT/F in volts."""
    return GAS_CONSTANT * temperature / FARADAY


def debye_length(ionic_strength: float, temperature: float, relative_permittivity: float) -> float:
    """Debye length (m) for ionic strength I = 1/2 sum z^2 c (mol/m^3)."""
    eps = relative_permittivity * VACUUM_PERMITTIVITY
    return math.sqrt(eps * GAS_CONSTANT * temperature / (2.0 * FARADAY**2 * ionic_strength))


@dataclass(frozen=True)
class Scales:
    """Reference scales of a scene: length L (m), concentration c_ref (mol/m^3), D_ref (m^2/s)."""

    length: float
    concentration: float
    diffusivity: float
    temperature: float
    permittivity: float  # absolute, F/m (including any declared scaling)

    @property
    def time(self) -> float:
        return self.length**2 / self.diffusivity

    @property
    def potential(self) -> float:
        return thermal_voltage(self.temperature)

    @property
    def pressure(self) -> float:
        return GAS_CONSTANT * self.temperature * self.concentration

    @property
    def ell2(self) -> float:
        """Squared nondimensional Debye parameter eps RT / (F^2 c_ref L^2)."""
        return (
            self.permittivity
            * GAS_CONSTANT
            * self.temperature
            / (FARADAY**2 * self.concentration * self.length**2)
        )
