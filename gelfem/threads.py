"""One BLAS thread per MPI rank.

Debian's OpenBLAS (the pthread build, used by MUMPS's dense kernels and by numpy) starts a
thread per core it may run on. OpenMPI binds each rank to one core for up to 2 ranks (then
OpenBLAS starts one thread by itself), but to a socket beyond 2 ranks, and not at all with
``--bind-to none`` or under other launchers: P ranks then run P x cores busy threads. With
more than one rank, gelfem limits BLAS to one thread per rank (threadpoolctl, at run time:
numpy may have loaded BLAS before gelfem). A thread count the user set in the environment
(OPENBLAS_NUM_THREADS, OMP_NUM_THREADS, MKL_NUM_THREADS) is kept; a serial run keeps every
core for BLAS (so a plain ``gelfem run`` already uses 2 cores in MUMPS on this machine).
"""

from __future__ import annotations

import os

USER_KEYS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_limits: list = []  # the active limit (kept for the life of the process)


def one_per_rank(comm) -> bool:
    """Limit BLAS to one thread if ``comm`` has more than one rank; True if limited here."""
    if comm is None or comm.size == 1 or _limits or any(k in os.environ for k in USER_KEYS):
        return False
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a dependency; without it BLAS keeps its threads
        return False
    _limits.append(threadpool_limits(limits=1, user_api="blas"))
    return True
