"""One BLAS thread per MPI rank (gelfem.threads): under mpirun every rank of a gelfem run has
one OpenBLAS thread, even when numpy loaded BLAS first; a serial run is left alone. Read back
from the loaded BLAS library itself (threadpoolctl's view of the process), not from gelfem.
OpenMPI binds each rank to a core for up to 2 ranks (OpenBLAS then starts one thread by
itself), to a socket beyond: the test unbinds (--bind-to none), as a node with more ranks is."""

import os
import subprocess
import sys

import pytest

from conftest import PYTHON, mpi_env

pytest.importorskip("threadpoolctl")

SCRIPT = """
import numpy  # loads OpenBLAS before gelfem is imported
from mpi4py import MPI
from threadpoolctl import threadpool_info

import gelfem
from gelfem import scene

def blas():
    return max(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")

before = blas()
gelfem.run(scene.parse({"model": "statistical", "bath": {"salt_initial": 2.0, "salt": 1.0}}))
if MPI.COMM_WORLD.rank == 0:
    print("THREADS", before, blas())
"""


def _threads(tmp_path, n):
    f = tmp_path / "threads.py"
    f.write_text(SCRIPT)
    mpirun = ["mpirun", "-n", str(n), "--bind-to", "none", PYTHON]
    cmd = [sys.executable, str(f)] if n == 1 else [*mpirun, str(f)]
    p = subprocess.run(cmd, capture_output=True, text=True, env=mpi_env(), timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    line = next(x for x in p.stdout.splitlines() if x.startswith("THREADS"))
    return tuple(int(v) for v in line.split()[1:])


@pytest.mark.mpi
def test_two_ranks_run_one_blas_thread_each(tmp_path):
    if "OPENBLAS_NUM_THREADS" in os.environ:
        pytest.skip("the user's OPENBLAS_NUM_THREADS is kept")
    assert _threads(tmp_path, 2)[1] == 1


def test_serial_keeps_blas_threads(tmp_path):
    before, after = _threads(tmp_path, 1)
    assert after == before
    if (os.cpu_count() or 1) > 1 and "OPENBLAS_NUM_THREADS" not in os.environ:
        assert after > 1  # OpenBLAS's default: a thread per core
