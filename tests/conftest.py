"""Shared test fixtures: markers, MPI helper, cleanup after each test (as dolfinx's suite)."""

from __future__ import annotations

import gc
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from closed_forms import terzaghi_degree  # noqa: F401  (tests import it from here too)

ROOT = Path(__file__).resolve().parents[1]
PYTHON = sys.executable


def toml_key(k) -> str:
    return json.dumps(str(k), ensure_ascii=False)


def toml_value(v) -> str:
    """One TOML value (tests only): booleans, 64-bit integers, floats with inf/nan, strings,
    arrays and inline tables."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v) if abs(v) < 2**63 else repr(float(v))  # TOML integers are 64-bit
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def scene_toml(d: dict) -> str:
    """A scene dict as TOML (the subset scenes use): top-level values, tables of scalars,
    lists and inline tables of scalars ([numerics] petsc = {...}), and arrays of tables (a
    list of dicts: [[species]])."""

    def table(head, v):
        return f"{head}\n" + "\n".join(f"{kk} = {toml_value(vv)}" for kk, vv in v.items())

    def tables_of(v):
        return isinstance(v, list) and bool(v) and all(isinstance(t, dict) for t in v)

    top = [f"{k} = {toml_value(v)}" for k, v in d.items() if not isinstance(v, dict) and not tables_of(v)]
    tables = [table(f"[{k}]", v) for k, v in d.items() if isinstance(v, dict)]
    tables += [table(f"[[{k}]]", t) for k, v in d.items() if tables_of(v) for t in v]
    return "\n".join(top) + "\n\n" + "\n\n".join(tables) + "\n"


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", help="run tests marked slow")
    parser.addoption("--benchmark", action="store_true", help="run benchmarks")


def _listed(name: str) -> tuple[str, ...]:
    """The entries of tests/<name> (node ids or files, '#' comments)."""
    lines = (ln.split("#")[0].strip() for ln in (ROOT / "tests" / name).read_text().splitlines())
    return tuple(ln for ln in lines if ln)


# marker -> the entries of its list: "heavy" (the longest: the container run leaves them out)
# and "quick" (the development subset, pytest -m quick: under 3 min on 2 cores, tests/README.md)
LISTS = {"heavy": _listed("heavy.txt"), "quick": _listed("quick.txt")}
HEAVY = LISTS["heavy"]
SEEN: set = set()  # (marker, entry) pairs that named a collected test
FILES_SEEN: set = set()


def pytest_itemcollected(item):
    """Markers "heavy" and "quick" from tests/heavy.txt and tests/quick.txt (a node id, a test
    with all its parameters, or a file for its whole module), before -m selects."""
    FILES_SEEN.add(item.nodeid.split("::")[0])
    for marker, entries in LISTS.items():
        for h in entries:
            if item.nodeid == h or item.nodeid.startswith(h + "::") or item.nodeid.startswith(h + "["):
                item.add_marker(getattr(pytest.mark, marker))
                SEEN.add((marker, h))


def pytest_collection_finish(session):
    """An entry of tests/heavy.txt or tests/quick.txt in a collected file that names no test
    is a typo (or a renamed test), not a silent no-op (checked unless single tests were asked
    for)."""
    if any("::" in a for a in session.config.args):
        return
    for marker, entries in LISTS.items():
        stale = [h for h in entries if h.split("::")[0] in FILES_SEEN and (marker, h) not in SEEN]
        if stale:
            raise pytest.UsageError(f"tests/{marker}.txt names no collected test: {', '.join(stale)}")


@pytest.hookimpl(trylast=True)  # after -k / -m deselection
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
    # a "background" test (the suite in the other Debian release, ~25 min in a container) is
    # checked last; its process starts with the first test (``_start_background``), so that
    # the two suites share the cores instead of running one after the other (CI's wall time:
    # the longer of the two, not their sum). Nothing starts at collection (--collect-only,
    # a collection error or an empty selection start nothing).
    later = [i for i in items if "background" in i.keywords and not i.get_closest_marker("skip")]
    for item in later:
        items.remove(item)
        items.append(item)
    SELECTED_BACKGROUND[:] = later


SELECTED_BACKGROUND: list = []  # the selected "background" tests, not yet started
BACKGROUND: dict = {}  # node id -> (module, what its start_in_background() returned)


@pytest.fixture(scope="session", autouse=True)
def _start_background():
    """Start the processes of the selected "background" tests when the first test sets up."""
    for item in SELECTED_BACKGROUND:
        BACKGROUND.setdefault(item.nodeid, (item.module, item.module.start_in_background()))
    yield


def pytest_sessionfinish(session, exitstatus):
    """An interrupted or failed session leaves no background process behind."""
    for module, (proc, _) in BACKGROUND.values():
        module.stop(proc)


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


def run_mpi(
    args, n: int = 2, timeout: int = 900, cwd=None, check: bool = True
) -> subprocess.CompletedProcess:
    """Run ``python args...`` under ``mpirun -n n``; raise with its output on failure (unless
    ``check`` is false: then the caller judges the exit status)."""
    cmd = ["mpirun", "-n", str(n), "--oversubscribe", PYTHON, *map(str, args)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=mpi_env(), cwd=cwd)
    if check and p.returncode != 0:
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


# the X server under xvfb-run, not ParaView or gelfem's files: in full CI runs (loaded
# machine) pvpython aborted in vtkXOpenGLRenderWindow::CreateAWindow, and passed alone; once
# three immediate attempts in a row failed so (stop 29), so the attempts are spaced out
X_SERVER_FAILURES = ("CreateAWindow", "cannot open display", "bad X server connection")


def summaries_serial_and_two_ranks(tmp_path, d: dict, name: str = "scene") -> tuple[dict, dict]:
    """The summary.json of the scene dict ``d`` run by the command line on one rank and under
    ``mpirun -n 2`` (directories ser/ and par/ of tmp_path)."""
    import json

    f = tmp_path / f"{name}.toml"
    f.write_text(scene_toml(d))
    p = run_cli(["run", f, "--out", tmp_path / "ser"])
    assert p.returncode == 0, p.stderr[-2000:]
    run_mpi(["-m", "gelfem.cli", "run", f, "--out", tmp_path / "par"])
    return tuple(json.loads((tmp_path / k / "summary.json").read_text()) for k in ("ser", "par"))


def run_pvpython(args, attempts: int = 5) -> subprocess.CompletedProcess:
    """pvpython under a fresh xvfb-run X server; a run whose X server gave it no window is
    repeated after a pause (2, 4, 8, 16 s; up to ``attempts`` in all), any other failure is
    returned as it is. Xvfb's own messages go to the captured stdout."""
    for k in range(attempts):
        if k:
            time.sleep(2.0**k)
        p = subprocess.run(
            ["xvfb-run", "-a", "-e", "/dev/stdout", "-s", "-screen 0 1024x768x24", "pvpython"]
            + [str(a) for a in args],
            capture_output=True,
            text=True,
            timeout=300,
        )
        if p.returncode == 0 or not any(f in p.stdout + p.stderr for f in X_SERVER_FAILURES):
            return p
    return p


@pytest.fixture
def in_ci() -> bool:
    return bool(os.environ.get("CI"))
