"""Issue 38 item 8: the fault-injection switch (``GELFEM_FAULTS``, gelfem.faults) drives every
level through every output path. A fault-free run records every injection point it passes
(``GELFEM_FAULTS_TRACE``); then each distinct point (a file written, a collective, a Newton
solve) gets its fault in turn: the n-th write fails with ENOSPC (and one with EIO), the n-th
collective raises, the n-th Newton solve and all later ones diverge. After each: exit 2 or 3,
one line, no traceback, every file readable, and ``--resume`` (a new run where no checkpoint
was written yet) ends equal to the uninterrupted run to 1e-8. The runs are in-process (the
command line's main), one tiny scene per level (tests/tiny.py).

Points are aimed after the first checkpoint where they recur there (so that --resume has
something to continue), else at their first occurrence. ``COVERED`` collects the points
driven; the module's last test checks their number."""

from __future__ import annotations

import csv
import json

import pytest

from hostile import cli
from readable import unreadable
from test_resume_levels import COUNTS, _numbers
from tiny import SCENES

COVERED: dict[str, list] = {}
COUNT_COLUMNS = ("newton_iterations", "jacobians")  # (a resumed run refactors its Jacobian)


def _run(monkeypatch, *argv, fault=None, trace=None):
    for var, value in (("GELFEM_FAULTS", fault), ("GELFEM_FAULTS_TRACE", trace)):
        if value is None:
            monkeypatch.delenv(var, raising=False)
        else:
            monkeypatch.setenv(var, str(value))
    return cli(*argv)


def _points(trace_file) -> list[tuple[str, int, str]]:
    return [
        (k, int(n), label) for k, n, label in (ln.split(" ", 2) for ln in trace_file.read_text().splitlines())
    ]


def aims(points) -> list[str]:
    """GELFEM_FAULTS values: every distinct (kind, label) once, after the first checkpoint
    where it recurs there; the Newton solves also at the first (the equilibrium); one EIO."""
    first_ckpt = next((i for i, p in enumerate(points) if p[2] == "checkpoint.npz"), len(points))
    chosen = {}
    for i, (kind, n, label) in enumerate(points):
        if (kind, label) not in chosen or (i > first_ckpt and chosen[(kind, label)][0] <= first_ckpt):
            chosen[(kind, label)] = (i, n)
    out = [f"{k}:{n}" + (":ENOSPC" if k == "write" else "") for (k, _), (_, n) in chosen.items()]
    if any(p[0] == "newton" for p in points):
        out.append("newton:1")
    later = [n for i, (k, n, _) in enumerate(points) if k == "write" and i > first_ckpt]
    if later:
        out.append(f"write:{later[0]}:EIO")
    return list(dict.fromkeys(out))


def _one_line(err: str) -> None:
    assert "Traceback" not in err and "HDF5-DIAG" not in err and "Exception ignored" not in err, err[-3000:]
    lines = [ln for ln in err.splitlines() if ln.startswith("gelfem:")]
    assert len(lines) == 1, err[-3000:]


def _rows(out):
    if not (out / "history.csv").is_file():
        return []
    with open(out / "history.csv") as fh:
        return list(csv.reader(fh))


def _same_run(out, ref_summary, ref_rows) -> None:
    done = json.loads((out / "summary.json").read_text())
    assert done["status"] == "complete"
    worst = max((d for d in _numbers(ref_summary, done) if d[1] not in COUNTS), default=(0, ""))
    assert worst[0] < 1e-8, worst
    rows = _rows(out)
    assert len(rows) == len(ref_rows) and rows[:1] == ref_rows[:1]
    keep = [j for j, name in enumerate(ref_rows[0] if ref_rows else []) if name not in COUNT_COLUMNS]
    for a, b in zip(rows[1:], ref_rows[1:]):
        assert [float(a[j]) for j in keep] == pytest.approx([float(b[j]) for j in keep], rel=1e-8, abs=1e-300)


@pytest.mark.parametrize("level", list(SCENES))
def test_every_injected_fault_ends_cleanly_and_resumes(level, tmp_path, monkeypatch):
    f = tmp_path / "scene.toml"
    f.write_text(SCENES[level])
    ref, trace = tmp_path / "ref", tmp_path / "trace.txt"
    rc, _, err = _run(monkeypatch, "run", f, "--out", ref, trace=trace)
    assert rc == 0, err[-3000:]
    ref_summary, ref_rows = json.loads((ref / "summary.json").read_text()), _rows(ref)
    points = _points(trace)
    for k, fault in enumerate(aims(points)):
        out = tmp_path / f"o{k}"
        rc, _, err = _run(monkeypatch, "run", f, "--out", out, fault=fault)
        assert rc in (2, 3), (fault, rc, err[-3000:])
        _one_line(err)
        assert unreadable(out) == {}, fault
        if (out / "summary.json").is_file():
            assert json.loads((out / "summary.json").read_text())["status"] == "incomplete"
        again = ("--resume",) if (out / "checkpoint.npz").is_file() else ()
        rc, _, err = _run(monkeypatch, "run", f, "--out", out, *again)
        assert rc == 0, (fault, err[-3000:])
        _same_run(out, ref_summary, ref_rows)
        COVERED.setdefault(level, []).append((fault, bool(again)))


def test_curves_faults_end_cleanly(tmp_path, monkeypatch):
    """`gelfem curves` (the statistical theory's CSV and PNG): every write point fails
    cleanly; the command run again writes the same CSV files."""
    f = tmp_path / "scene.toml"
    f.write_text(SCENES["statistical"])
    ref, trace = tmp_path / "ref", tmp_path / "trace.txt"
    rc, _, err = _run(monkeypatch, "curves", f, "--out", ref, trace=trace)
    assert rc == 0, err
    for k, fault in enumerate(aims(_points(trace))):
        out = tmp_path / f"o{k}"
        rc, _, err = _run(monkeypatch, "curves", f, "--out", out, fault=fault)
        assert rc == 3, (fault, err)
        _one_line(err)
        assert unreadable(out) == {}
        assert _run(monkeypatch, "curves", f, "--out", out)[0] == 0
        for name in ("salt_curve.csv", "fixed_charge_curve.csv"):
            assert (out / name).read_text() == (ref / name).read_text()
        COVERED.setdefault("curves", []).append((fault, False))


def test_the_sweep_covered_every_level_and_kind():
    """(runs after the sweep) every level had its write faults, the time-stepping levels
    their collective and Newton faults too; the number of points is said in the output."""
    if len(COVERED) < len(SCENES) + 1:
        pytest.skip("the sweep did not run in this session")
    total = sum(len(v) for v in COVERED.values())
    print(
        f"\nfault injection: {total} points driven, each recovered: "
        + ", ".join(f"{level} {len(v)} ({sum(r for _, r in v)} resumed)" for level, v in COVERED.items())
    )
    for level, driven in COVERED.items():
        kinds = {fault.split(":")[0] for fault, _ in driven}
        assert "write" in kinds, level
        if level not in ("statistical", "curves"):
            assert "collective" in kinds, level
        if level not in ("statistical", "curves", "discrete-element"):
            assert "newton" in kinds and any(r for _, r in driven), level


def _mpirun(args, env_extra: dict, timeout: int = 600):
    import subprocess

    from conftest import PYTHON, ROOT, mpi_env

    env = {**mpi_env(), **env_extra}
    for var in ("GELFEM_FAULTS", "GELFEM_FAULTS_TRACE"):
        if var not in env_extra:
            env.pop(var, None)
    cmd = ["mpirun", "-n", "2", "--oversubscribe", PYTHON, "-m", "gelfem.cli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)


def mpi_aims(points0, points1) -> list[str]:
    """Under mpirun: rank 0's distinct write points (its own rows, the collective HDF5
    writes, the checkpoint) each on rank 0 alone, the first field write after the checkpoint
    on rank 1 alone, every distinct collective point (on both ranks: they count alike) and a
    later Newton solve on both."""
    out = [a + "@0" for a in aims(points0) if a.startswith("write") and "EIO" not in a]
    out += [a for a in aims(points0) if a.startswith(("collective", "newton")) and a != "newton:1"]
    ckpt = next((i for i, p in enumerate(points1) if p[2] == "checkpoint.npz"), 0)
    field = next((n for i, (k, n, label) in enumerate(points1) if i > ckpt and label == "fields.xdmf"), None)
    if field is not None:
        out.append(f"write:{field}:ENOSPC@1")
    return out


@pytest.mark.mpi
def test_injected_faults_under_mpirun_end_both_ranks(tmp_path):
    """mpirun -n 2: a fault on one rank or on both ends both with exit 3 and one line, no hang
    (the timeout), readable files; --resume on 2 ranks ends equal to the uninterrupted run."""
    f = tmp_path / "scene.toml"
    f.write_text(SCENES["chemo-electric"])
    ref, trace = tmp_path / "ref", tmp_path / "trace.txt"
    p = _mpirun(["run", f, "--out", ref], {"GELFEM_FAULTS_TRACE": str(trace)})
    assert p.returncode == 0, p.stderr[-3000:]
    ref_summary, ref_rows = json.loads((ref / "summary.json").read_text()), _rows(ref)
    points0, points1 = _points(trace), _points(trace.with_name(trace.name + ".rank1"))
    for k, fault in enumerate(mpi_aims(points0, points1)):
        out = tmp_path / f"o{k}"
        p = _mpirun(["run", f, "--out", out], {"GELFEM_FAULTS": fault}, timeout=300)
        assert p.returncode == 3, (fault, p.stderr[-3000:])
        assert "Traceback" not in p.stderr and "HDF5-DIAG" not in p.stderr, (fault, p.stderr[-3000:])
        assert len([ln for ln in p.stderr.splitlines() if ln.startswith("gelfem:")]) == 1, (fault, p.stderr)
        assert not out.exists() or unreadable(out) == {}, fault  # (the start-up checks' collective)
        again = ["--resume"] if (out / "checkpoint.npz").is_file() else []
        p = _mpirun(["run", f, "--out", out, *again], {})
        assert p.returncode == 0, (fault, p.stderr[-3000:])
        _same_run(out, ref_summary, ref_rows)
        COVERED.setdefault("chemo-electric (mpirun -n 2)", []).append((fault, bool(again)))


LONELY = """
import sys
from mpi4py import MPI
from gelfem.collective import leave
world = MPI.COMM_WORLD
ending = world.Dup()
if world.rank == 1:
    leave(ending, 3, "gelfem: run stopped on rank 1: (its failure)")
else:
    world.barrier()  # waits for rank 1 forever: the collective a lonely failure never joins
"""


@pytest.mark.mpi
def test_a_failure_on_one_rank_alone_ends_both_within_seconds(tmp_path):
    """A rank that failed alone (its peers wait in a collective it will never join) says its
    line and ends every rank (MPI_Abort with its exit status) after collective.LEAVE_SECONDS,
    instead of leaving them there forever."""
    import subprocess
    import time

    from conftest import PYTHON, ROOT, mpi_env
    from gelfem.collective import LEAVE_SECONDS

    script = tmp_path / "lonely.py"
    script.write_text(LONELY)
    t0 = time.time()
    cmd = ["mpirun", "-n", "2", "--oversubscribe", PYTHON, str(script)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=mpi_env(), cwd=ROOT)
    assert p.returncode == 3, p.stderr[-3000:]
    assert "gelfem: run stopped on rank 1: (its failure)" in p.stderr
    assert LEAVE_SECONDS <= time.time() - t0 < 120 + LEAVE_SECONDS


def test_the_switch_reads_its_faults_and_refuses_malformed_ones(tmp_path, monkeypatch):
    from gelfem import faults

    assert faults.parse("write:5:EIO@1, collective:7,newton:2:once") == (
        faults.Fault("write", 5, "EIO", 1),
        faults.Fault("collective", 7, "", None),
        faults.Fault("newton", 2, "once", None),
    )
    for bad in ("write:0", "disk:3", "write:2:ENOPE", "newton:2@1", "collective:x"):
        with pytest.raises(ValueError, match="GELFEM_FAULTS"):
            faults.parse(bad)
    f = tmp_path / "s.toml"
    f.write_text(SCENES["statistical"])
    rc, _, err = _run(monkeypatch, "check", f, fault="write:zero")
    assert rc == 2 and err.startswith("gelfem: error: GELFEM_FAULTS: 'write:zero'")


@pytest.mark.slow
def test_a_half_written_form_cache_entry_stops_with_one_line(tmp_path, monkeypatch):
    """A compile that a killed run left unfinished (FFCx's .c file, no library and no ready
    marker) makes the next run wait for it, then time out: exit 3 and one line that names
    the file to remove, no traceback. The cache is a fresh one of this test's
    (XDG_CACHE_HOME)."""
    from pathlib import Path

    from conftest import run_cli
    from tiny import EN_1D

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    scene = tmp_path / "en.toml"
    scene.write_text(EN_1D.replace("end = 2.0", "end = 0.01") + "png = false\nxdmf = false\n")
    assert run_cli(["run", scene, "--out", tmp_path / "a"]).returncode == 0
    sources = list(Path(tmp_path / "cache").rglob("libffcx_forms_*.c"))
    assert sources
    for c in sources:  # as a process killed while compiling leaves them: no library, no marker
        c.write_text("")
        for made in [*c.parent.glob(c.stem + "*.so"), c.with_suffix(".c.cached")]:
            made.unlink(missing_ok=True)
    p = run_cli(["run", scene, "--out", tmp_path / "b"])
    assert p.returncode == 3 and "Traceback" not in p.stderr, p.stderr[-2000:]
    lines = [x for x in p.stderr.splitlines() if x.startswith("gelfem: run stopped:")]
    assert len(lines) == 1 and "JIT compilation timed out" in lines[0], p.stderr[-2000:]
    assert str(tmp_path / "cache") in lines[0]  # the file to remove
