"""gelfem: chemically stimulated polyelectrolyte gels on several scales.

Levels (cheapest first): statistical theory (``gelfem.theory``), chemo-electric
space-time finite elements (``gelfem.fem``), discrete elements (``gelfem.de``).
Importing the package does no work: no dolfinx, no PETSc.
"""

__version__ = "0.1.0"
