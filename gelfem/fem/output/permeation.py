"""The solvent's flux through a membrane between two baths (``bath.other_face`` with the Darcy
solvent): history ``solvent_flux [m/s]``, summary ``solvent_flux``.

The flux is the gel's mean of the Darcy flux w = -k K (grad mu_w + sum_a c_a grad mu_a)
along the second bath's axis (towards its face positive), per reference area. At steady state
it is the flux through every section: in 1D the P1 solvent equation makes the mean of w over
each cell the same in every cell (its rows are differences of neighbouring cells' means), so
the gel's mean is that flux exactly; in a transient it is the mean of a flux that varies.
"""

from __future__ import annotations

from .hooks import Output
from . import probes


class SolventFlux(Output):
    order = 46

    def __init__(self, block) -> None:
        self.block = block  # the DarcySolvent whose law the flux is

    def _forms(self, run):
        def make():
            from ... import compat
            from ..blocks.base import GEL
            from ..problem import FACES

            prob = run.prob
            axis, side = FACES[prob.scene.bath.other_face]
            dx = prob.measures().dx(GEL)
            flux = compat.form(side * self.block.mean_flux(prob, axis) * dx)
            return flux, compat.form(prob.in_gel * prob.measures().dx(GEL))

        return run.cached("membrane_solvent_flux", make)

    def flux(self, run) -> float:
        flux, volume = self._forms(run)
        return probes.integrate(flux, run.comm) / probes.integrate(volume, run.comm)

    def columns(self, run):
        return ["solvent_flux [m/s]"]

    def values(self, run):
        return [self.flux(run)]

    def summary(self, run):
        return {"solvent_flux": self.flux(run)}
