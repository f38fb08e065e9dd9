"""gelfem: chemically stimulated polyelectrolyte gels on several scales.

Levels (cheapest first): statistical theory (``gelfem.theory``), chemo-electric
space-time finite elements (``gelfem.fem``), discrete elements (``gelfem.de``); the registry
``gelfem.levels`` maps each scene ``model`` to its level. ``gelfem.run(path_or_scene,
out=None, overrides=None, progress=False)`` runs a scene and returns its summary.
Importing the package does no work: no dolfinx, no PETSc.
"""

__version__ = "0.1.0"


def run(path_or_scene, out=None, overrides=None, progress=False) -> dict:
    """Run a scene (TOML path or ``gelfem.scene.Scene``); see ``gelfem.api.run``."""
    from .api import run as _run

    return _run(path_or_scene, out, overrides, progress=progress)
