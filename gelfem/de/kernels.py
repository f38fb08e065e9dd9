"""Which discrete-element force kernel runs: the numpy one (always there, the reference in
tests) or the Numba-compiled one (gelfem/de/compiled.py, the same formulas as one loop over
beams). Chosen here only, once per integrator:

  GELFEM_DE_KERNEL = auto   (default) compiled when Numba imports, else numpy
                   = numpy  force the numpy kernel
                   = numba  require the compiled kernel (an error when Numba is missing)

Numba comes from Debian (python3-numba, installed by docker/install.sh), matched there to
Debian's numpy on both supported releases; a machine without it runs the numpy path."""

from __future__ import annotations

import functools
import os

from ..scene import SceneError

ENV = "GELFEM_DE_KERNEL"
CHOICES = ("auto", "numpy", "numba")


@functools.lru_cache(maxsize=1)
def numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:  # not installed, or built against another numpy
        return False
    return True


def choose(kernel: str | None = None) -> str:
    """'numpy' or 'numba' from ``kernel`` (else the environment variable, else 'auto')."""
    asked = (kernel or os.environ.get(ENV) or "auto").strip().lower()
    if asked not in CHOICES:
        raise SceneError(f"{ENV}: unknown kernel {asked!r}; allowed: " + ", ".join(CHOICES))
    if asked == "numpy":
        return "numpy"
    if numba_available():
        return "numba"
    if asked == "numba":
        raise SceneError(f"{ENV}=numba: Numba is not installed (Debian: python3-numba); allowed: auto, numpy")
    return "numpy"


def compiled():
    """The module of compiled kernels (imports Numba; compiles on first call of each)."""
    from . import compiled as mod

    return mod
