"""Shared test fixtures: markers, MPI helper, cleanup after each test (as dolfinx's suite)."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYTHON = sys.executable


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", help="run tests marked slow")
    parser.addoption("--benchmark", action="store_true", help="run benchmarks")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if (
            "slow" in item.keywords
            and not config.getoption("--runslow")
            and not os.environ.get("GELFEM_RUNSLOW")
        ):
            item.add_marker(pytest.mark.skip(reason="slow: use --runslow"))
        if "benchmark" in item.keywords and not config.getoption("--benchmark"):
            item.add_marker(pytest.mark.skip(reason="benchmark: use --benchmark"))


@pytest.fixture(autouse=True)
def _collect():
    yield
    gc.collect()
    try:
        from mpi4py import MPI

        MPI.COMM_WORLD.barrier()
    except ImportError:
        pass


def mpi_env() -> dict:
    env = dict(os.environ)
    env.update(
        OMPI_ALLOW_RUN_AS_ROOT="1",
        OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
        OMPI_MCA_btl_tcp_if_include="lo",
        OMPI_MCA_rmaps_base_oversubscribe="1",
        PYTHONPATH=str(ROOT),
    )
    return env


def run_mpi(args, n: int = 2, timeout: int = 900, cwd=None) -> subprocess.CompletedProcess:
    """Run ``python args...`` under ``mpirun -n n``; raise with its output on failure."""
    cmd = ["mpirun", "-n", str(n), "--oversubscribe", PYTHON, *map(str, args)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=mpi_env(), cwd=cwd)
    if p.returncode != 0:
        raise AssertionError(f"mpirun failed ({p.returncode}):\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}")
    return p


def run_cli(args, timeout: int = 900, cwd=None) -> subprocess.CompletedProcess:
    """Run the gelfem command line in a fresh interpreter (serial)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        [PYTHON, "-m", "gelfem.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=cwd,
    )


@pytest.fixture
def in_ci() -> bool:
    return bool(os.environ.get("CI"))
