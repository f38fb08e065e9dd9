"""Issue 14: output directories, signals, checkpoints and resume, errors under MPI.

Runs are tiny 1D scenes (~800 equal-ish slabs in ~3 s) so that a signal can arrive mid-run."""

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import PYTHON, ROOT, mpi_env, run_cli
from hostile import BASE_1D, STATISTICAL, cli, one_error_line, replace

# 50 s of the 1D demo at dt_max = 0.1 s: ~800 slabs, a checkpoint every 100
LONG_1D = replace(
    replace(
        replace(BASE_1D, "end = 3000.0", "end = 50.0"), "dt_max = 400.0", "dt_max = 0.1\nmax_slabs = 1000"
    ),
    "every = 5",
    "every = 200\ncheckpoint_every = 100\npng = false",
)
PHYSICAL = ("final_time", "donnan_potential", "interface_potential", "min_concentration", "steps")


def _scene(tmp_path, text=LONG_1D, name="s.toml"):
    f = tmp_path / name
    f.write_text(text)
    return f


def _summary(out):
    return json.loads((out / "summary.json").read_text())


def _rows(out):
    with open(out / "history.csv") as fh:
        return list(csv.reader(fh))


def _start(args):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [PYTHON, "-m", "gelfem.cli", *map(str, args)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_rows(out, n, proc, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if proc.poll() is not None:
            pytest.fail(f"run ended before {n} rows: {proc.communicate()}")
        try:
            if len(_rows(out)) > n:
                return
        except (OSError, csv.Error):
            pass
        time.sleep(0.02)
    pytest.fail("no progress")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run."""
    d = tmp_path_factory.mktemp("ref")
    f = _scene(d)
    p = run_cli(["run", f, "--out", d / "out"], timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    return _summary(d / "out"), _rows(d / "out")


def _close(a, b, rel):
    for k in PHYSICAL:
        assert b[k] == pytest.approx(a[k], rel=rel, abs=0), k
    for k in ("gel_center", "gel_mean"):
        for sp in a[k]:
            assert b[k][sp] == pytest.approx(a[k][sp], rel=rel, abs=0), (k, sp)


# ---------------------------------------------------------------- output directories
def test_out_must_be_usable_directory(tmp_path):
    f = _scene(tmp_path, STATISTICAL)
    afile = tmp_path / "afile"
    afile.write_text("x")
    cases = [
        ("run", "", "empty string"),
        ("run", afile, "is not a directory"),
        ("run", afile / "sub", "is a file"),
        ("run", "/proc/self", "not writable"),
        ("run", "/proc/gelfem-out", "cannot be created"),
        ("curves", afile, "is not a directory"),
    ]
    for cmd, out, text in cases:
        rc, _, err = cli(cmd, f, "--out", out)
        assert rc == 2 and text in one_error_line(err), (cmd, out, err)
    rc, _, err = cli("mesh", _scene(tmp_path, BASE_1D, "m.toml"), "--out", tmp_path)
    assert rc == 2 and "is a directory" in one_error_line(err)
    (tmp_path / "o" / "summary.json").mkdir(parents=True)
    rc, _, err = cli("run", f, "--out", tmp_path / "o")
    assert rc == 2 and "summary.json" in one_error_line(err)


def test_directory_in_use_and_earlier_run_cleared(tmp_path):
    f = _scene(tmp_path, STATISTICAL)
    out = tmp_path / "o"
    out.mkdir()
    for name in (
        "fields.h5",
        "fields.xdmf",
        "particles.xdmf",
        "history.csv",
        "summary.json",
        "fields000003.pvtu",
    ):
        (out / name).write_text("old run")
    (out / "notes.txt").write_text("the user's")
    sleeper = subprocess.Popen(["sleep", "60"])
    try:
        (out / ".gelfem.lock").write_text(f"{sleeper.pid}\n")
        rc, _, err = cli("run", f, "--out", out)
        assert rc == 2 and f"is in use by pid {sleeper.pid}" in one_error_line(err)
        assert (out / "fields.h5").exists()  # nothing touched
    finally:
        sleeper.kill()
        sleeper.wait()
    rc, _, err = cli("run", f, "--out", out)  # stale lock (dead pid) is taken over
    assert rc == 0, err
    left = sorted(p.name for p in out.iterdir())
    assert left == ["notes.txt", "summary.json"], left
    assert _summary(out)["model"] == "statistical"


def test_second_run_into_busy_directory(tmp_path):
    f = _scene(tmp_path)
    out = tmp_path / "o"
    first = _start(["run", f, "--out", out])
    try:
        _wait_rows(out, 5, first)
        p = run_cli(["run", f, "--out", out], timeout=120)
        assert p.returncode == 2
        assert f"is in use by pid {first.pid}" in one_error_line(p.stderr)
    finally:
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=120)


# ---------------------------------------------------------------- early stops
def test_max_slabs_reached_is_incomplete_exit_3(tmp_path):
    text = replace(
        replace(LONG_1D, "dt_max = 0.1\nmax_slabs = 1000", "dt_max = 10.0\nmax_slabs = 20"),
        "end = 50.0",
        "end = 50.0",
    )
    f = _scene(tmp_path, text)
    rc, _, err = cli("check", f)
    assert rc == 0, err  # reachable in principle at dt_max
    p = run_cli(["run", f, "--out", tmp_path / "o"], timeout=300)
    assert p.returncode == 3, p.stderr[-2000:]
    assert "Traceback" not in p.stderr
    s = _summary(tmp_path / "o")
    assert s["status"] == "incomplete" and "time.max_slabs" in s["reason"]
    assert s["final_time"] < 50.0 and s["steps"] == 20


def _caught(sig) -> bool:
    """The kernel's view (/proc/self/status SigCgt): a handler is installed for ``sig``."""
    for line in open("/proc/self/status"):
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (sig - 1) & 1)
    raise AssertionError("no SigCgt")


def test_gmsh_keeps_the_signal_handlers():
    """Gmsh's Python API sets SIGINT to the default action (gmsh 4.8 at import, restored only
    to the handler of import time; gmsh 4.13 in initialize(), never restored): measured to
    make SIGINT kill a run on Debian 13 (return code -2). Every Gmsh session keeps ours."""
    from gelfem import stop
    from gelfem.geometry.build import gmsh_session

    stop.install()
    try:
        mine = signal.getsignal(signal.SIGINT)
        for _ in range(2):  # the first session imports and initialises gmsh, the second again
            with gmsh_session():
                assert signal.getsignal(signal.SIGINT) is mine and _caught(signal.SIGINT)
            assert signal.getsignal(signal.SIGINT) is mine and _caught(signal.SIGINT)
            assert signal.getsignal(signal.SIGTERM) is mine and _caught(signal.SIGTERM)
    finally:
        stop.uninstall()


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_cleanly_and_resume_finishes(sig, code, tmp_path, reference):
    import h5py

    f = _scene(tmp_path)
    out = tmp_path / "o"
    proc = _start(["run", f, "--out", out])
    _wait_rows(out, 150, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err[-2000:]
    assert "Traceback" not in err
    last = [ln for ln in err.splitlines() if ln.startswith("gelfem:")]
    assert last == [
        f"gelfem: interrupted at t = {_summary(out)['final_time']:.6g} s; resume with "
        f"gelfem run {f} --out {out} --resume"
    ], err[-2000:]
    s = _summary(out)
    assert s["status"] == "interrupted" and 0 < s["final_time"] < 50.0
    rows = _rows(out)
    assert len(rows) == s["steps"] + 2  # header, t = 0, one per slab
    with h5py.File(out / "fields.h5", "r") as h5:  # closed and readable
        assert len(h5["Function"].keys()) > 0
    assert (out / "fields.xdmf").stat().st_size > 0
    assert not (out / ".gelfem.lock").exists()
    p = run_cli(["run", f, "--out", out, "--resume"], timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    ref, ref_rows = reference
    done = _summary(out)
    assert done["status"] == "complete"
    # resumed with a fresh Jacobian where the uninterrupted run reused one: the same slabs,
    # values equal to the Newton tolerance (measured 1e-11 relative)
    _close(ref, done, 1e-9)
    rows = _rows(out)
    assert [r[0] for r in rows] == [r[0] for r in ref_rows]  # no duplicated or missing rows


def test_kill_then_resume_equals_uninterrupted_run(tmp_path, reference):
    """kill -9 after a periodic checkpoint: fields up to the last output step and the
    checkpoint are readable; --resume ends with the uninterrupted run's summary (1e-10) and
    history, row for row."""
    import h5py

    f = _scene(tmp_path)
    out = tmp_path / "o"
    proc = _start(["run", f, "--out", out])
    _wait_rows(out, 330, proc)  # past the checkpoints at 100, 200, 300 slabs and an output
    proc.kill()
    proc.communicate(timeout=60)
    with h5py.File(out / "fields.h5", "r") as h5:
        assert len(h5["Function"].keys()) > 0
    p = run_cli(["run", f, "--out", out, "--resume"], timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "resuming from" in p.stdout
    ref, ref_rows = reference
    done = _summary(out)
    _close(ref, done, 1e-10)
    for k in ("newton_iterations", "linear_solves"):
        assert done[k] == ref[k], k
    rows = _rows(out)
    assert len(rows) == len(ref_rows)
    for a, b in zip(rows[1:], ref_rows[1:]):
        assert [float(v) for v in a] == pytest.approx([float(v) for v in b], rel=1e-9, abs=1e-300)


def test_checkpoint_by_wall_time(tmp_path):
    """checkpoint_seconds alone (no slab period): a checkpoint appears while the run goes on,
    and a killed run resumes from it to the uninterrupted values - to the accuracy of the
    modified Newton only (measured 1e-6 relative in the potentials): the uninterrupted run
    kept an old Jacobian where the resumed one starts afresh."""
    text = replace(LONG_1D, "checkpoint_every = 100", "checkpoint_every = 0\ncheckpoint_seconds = 0.2")
    f = _scene(tmp_path, text)
    p = run_cli(["run", f, "--out", tmp_path / "ref"], timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    reference = _summary(tmp_path / "ref"), _rows(tmp_path / "ref")
    out = tmp_path / "o"
    proc = _start(["run", f, "--out", out])
    _wait_rows(out, 300, proc)
    assert (out / "checkpoint.npz").is_file()
    proc.kill()
    proc.communicate(timeout=60)
    p = run_cli(["run", f, "--out", out, "--resume"], timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    _close(reference[0], _summary(out), 1e-5)
    assert len(_rows(out)) == len(reference[1])


def test_resume_refuses_a_different_scene_or_no_checkpoint(tmp_path):
    f = _scene(tmp_path)
    out = tmp_path / "o"
    proc = _start(["run", f, "--out", out])
    _wait_rows(out, 120, proc)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=120)
    g = _scene(tmp_path, replace(LONG_1D, "salt = 1.0", "salt = 0.5"), "g.toml")
    p = run_cli(["run", g, "--out", out, "--resume"], timeout=300)
    assert p.returncode == 2
    assert one_error_line(p.stderr).startswith("gelfem: error: bath.salt: differs from the checkpoint")
    rc, _, err = cli("run", f, "--out", tmp_path / "empty", "--resume")
    assert rc == 2 and "no checkpoint" in one_error_line(err)


CEM_1D = """model = "chemo-electro-mechanical"
[geometry]
dim = 1
bath = [0.015]
gel = [0.005]
symmetry = "half"
growth = 1.3
bulk_size = 2.5e-4
[time]
end = 80.0
tolerance = 1e-2
dt_max = 0.1
max_slabs = 2000
[output]
png = false
every = 50
checkpoint_every = 100
"""


def _numbers(a, b, where=""):
    """Every number of summary a in summary b (nested), relative differences."""
    out = []
    if isinstance(a, dict):
        for k in a:
            if k not in ("wall_time", "timings", "memory_peak"):  # seconds and bytes, not results
                out += _numbers(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (int, float)) and not isinstance(a, bool):
        out.append((where, abs(a - b) / max(abs(a), 1e-300)))
    return out


def _drop_last_step(xml: str) -> str:
    """The XDMF of one output step less (the good copy kept before that step was written)."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(xml)
    for series in root.iter("Grid"):
        if series.get("GridType") == "Collection":
            series.remove(list(series)[-1])
    return ET.tostring(root, encoding="unicode")


def test_a_cut_xdmf_without_its_good_copy_stops_resume_with_one_line(tmp_path):
    """Nothing to restore from: --resume says which file and what to do, exit 3."""
    f = _scene(tmp_path, CEM_1D)
    out = tmp_path / "o"
    proc = _start(["run", f, "--out", out])
    _wait_rows(out, 760, proc)
    proc.kill()
    proc.communicate(timeout=60)
    (out / "fields.xdmf").write_text("")
    (out / "fields.xdmf.good").unlink()
    p = run_cli(["run", f, "--out", out, "--resume"], timeout=600)
    assert p.returncode == 3, p.stderr[-2000:]
    assert "Traceback" not in p.stderr
    assert p.stderr.strip().splitlines()[-1] == (
        f"gelfem: run stopped: --resume: {(out / 'fields.xdmf').resolve()} is cut (not XDMF) and "
        "fields.xdmf.good is missing; run again without --resume"
    )


@pytest.mark.parametrize("xml", ["as left", "cut while saved"])
def test_swelling_gel_killed_after_an_output_resumes_exactly(tmp_path, xml):
    """The mechanical model (profiles, .pvd beside the XDMF): killed after an output step
    that follows its last checkpoint; the resumed run does not write that step again (HDF5
    refuses a second dataset at one time) and ends with the uninterrupted summary. "cut
    while saved": the kill came while dolfinx rewrote the XML in place (once in CI, at the
    final output), leaving it empty and that step's last dataset written; the resumed run
    takes the last good copy and writes the step again whole."""
    import h5py

    f = _scene(tmp_path, CEM_1D)
    p = run_cli(["run", f, "--out", tmp_path / "ref"], timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    out = tmp_path / "o"
    proc = _start(["run", f, "--out", out])
    _wait_rows(out, 760, proc)  # checkpoint at 700, fields at 750
    proc.kill()
    proc.communicate(timeout=60)
    if xml == "cut while saved":  # as at step 750: its datasets in the HDF5, the XML empty
        good = (out / "fields.xdmf.good").read_text()
        assert good == (out / "fields.xdmf").read_text()
        (out / "fields.xdmf").write_text("")
        with h5py.File(out / "fields.h5", "r") as h5:
            psi = h5["Function"]["psi [V]"]
            assert len(psi.keys()) == len(set(re.findall(r'<Time Value="([^"]+)"', good)))
        (out / "fields.xdmf.good").write_text(_drop_last_step(good))
    p = run_cli(["run", f, "--out", out, "--resume"], timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    ref, done = _summary(tmp_path / "ref"), _summary(out)
    worst = max(_numbers(ref, done), key=lambda x: x[1])
    assert worst[1] < 1e-10, worst
    with h5py.File(out / "fields.h5", "r") as h5:
        n_done = len(h5["Function"]["psi [V]"].keys())
    with h5py.File(tmp_path / "ref" / "fields.h5", "r") as h5:
        assert n_done == len(h5["Function"]["psi [V]"].keys())
    assert (out / "profiles.csv").read_text() == (tmp_path / "ref" / "profiles.csv").read_text()
    assert not (out / "checkpoint.npz").exists()  # complete: nothing to resume


# ---------------------------------------------------------------- MPI
def _mpirun(args, timeout=180):
    cmd = ["mpirun", "-n", "2", "--oversubscribe", PYTHON, "-m", "gelfem.cli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=mpi_env())


@pytest.mark.mpi
def test_errors_at_start_end_every_rank(tmp_path):
    """Errors that used to leave rank 1 at a barrier: one line, exit 2, no hang."""
    bad = tmp_path / "garbage.msh"
    bad.write_text("garbage\n")
    f = _scene(tmp_path, replace(BASE_1D, "[geometry]", f'[geometry]\nmesh = "{bad}"'))
    afile = tmp_path / "afile"
    afile.write_text("x")
    for args, text in (
        (["run", f, "--out", tmp_path / "o"], "geometry.mesh"),
        (["run", _scene(tmp_path, BASE_1D, "g.toml"), "--out", afile], "--out"),
    ):
        p = _mpirun(args)
        assert p.returncode == 2, p.stderr[-3000:]
        lines = [ln for ln in p.stderr.splitlines() if ln.startswith("gelfem:")]
        assert len(lines) == 1 and text in lines[0], p.stderr[-3000:]
        assert "Traceback" not in p.stderr


@pytest.mark.mpi
def test_resume_on_two_ranks(tmp_path, reference):
    """A serial checkpoint continued on 2 ranks (values matched by node coordinates)."""
    f = _scene(tmp_path)
    out = tmp_path / "o"
    proc = _start(["run", f, "--out", out])
    _wait_rows(out, 120, proc)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=120)
    p = _mpirun(["run", f, "--out", out, "--resume"], timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stdout.count("resuming from") == 1
    _close(reference[0], _summary(out), 1e-7)
    assert [r[0] for r in _rows(out)][:3] == [r[0] for r in reference[1]][:3]


def _mpirun_start(args):
    cmd = ["mpirun", "-n", "2", "--oversubscribe", PYTHON, "-m", "gelfem.cli", *map(str, args)]
    return subprocess.Popen(cmd, env=mpi_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _ranks(launcher) -> list[int]:
    """The pids of the gelfem ranks started by ``launcher`` (mpirun/prterun's children)."""
    p = subprocess.run(["pgrep", "-P", str(launcher.pid)], capture_output=True, text=True)
    pids = [int(v) for v in p.stdout.split()]
    return [q for q in pids if "gelfem.cli" in Path(f"/proc/{q}/cmdline").read_text(errors="replace")]


@pytest.mark.mpi
@pytest.mark.parametrize("which", ["one rank", "every rank"])
def test_sigterm_to_the_ranks_under_mpirun(which, tmp_path, reference):
    """SIGTERM to the ranks (one is enough: the stop flag is collective at slab boundaries):
    every rank stops at the same slab, one line, the summary and the checkpoint written once,
    mpirun's exit code is the ranks' 143; --resume on 2 ranks finishes the run.
    (A signal to mpirun itself is not reliable: OpenMPI 4 and 5 SIGKILL the ranks about 1 s
    after passing SIGTERM on, before a slab longer than that ends - measured, README.)"""
    f = _scene(tmp_path)
    out = tmp_path / "o"
    proc = _mpirun_start(["run", f, "--out", out])
    _wait_rows(out, 150, proc)
    ranks = _ranks(proc)
    assert len(ranks) == 2, ranks
    for pid in ranks[:1] if which == "one rank" else ranks:
        os.kill(pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err[-3000:]
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.startswith("gelfem:")]
    s = _summary(out)
    assert lines == [
        f"gelfem: interrupted at t = {s['final_time']:.6g} s; resume with gelfem run {f} --out {out} --resume"
    ], err[-3000:]
    assert s["status"] == "interrupted" and len(_rows(out)) == s["steps"] + 2
    assert (out / "checkpoint.npz").is_file() and not (out / ".gelfem.lock").exists()
    p = _mpirun(["run", f, "--out", out, "--resume"], timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    _close(reference[0], _summary(out), 1e-7)
    assert [r[0] for r in _rows(out)] == [r[0] for r in reference[1]]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))


def test_a_checkpoint_without_a_newer_scene_key_holds_its_default():
    """A checkpoint written before a scene key existed resumes when the scene leaves that key
    at its default, and refuses it when the scene sets another value."""
    import dataclasses

    from gelfem.checkpoints import compare_scenes, scene_record
    from gelfem.scene import SceneError, parse

    s = parse({"model": "porous-media", "geometry": {"dim": 1}})
    old = {k: v for k, v in scene_record(s).items() if k != "numerics.pressure_stabilisation"}
    compare_scenes(old, s)
    other = dataclasses.replace(s, numerics=dataclasses.replace(s.numerics, pressure_stabilisation=0.25))
    with pytest.raises(SceneError, match="numerics.pressure_stabilisation: differs"):
        compare_scenes(old, other)
