"""Issue 38 item 1: a full disk loses nothing. On a small tmpfs (where this machine lets the
test mount one; skipped elsewhere, the fault switch of test_faults.py covers every write
there) a run stops at its first failed write with one line naming the file and the space,
exit 3 (or exit 2 at the start when the output clearly will not fit), every file readable;
after space is freed ``--resume`` ends with the uninterrupted result. Under mpirun -n 2 the
same, and neither rank hangs (they hung at 100 % CPU before)."""

from __future__ import annotations

import json
import subprocess

import pytest

from conftest import PYTHON, ROOT, mpi_env, run_cli
from hostile import cli, one_error_line
from readable import unreadable
from test_faults import _one_line, _rows, _same_run
from tiny import CE_1D, EN_1D


def _mount(where, size: str) -> bool:
    where.mkdir(parents=True, exist_ok=True)
    p = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True
    )
    return p.returncode == 0


@pytest.fixture
def disk(tmp_path):
    """A mount point for small tmpfs file systems (unmounted afterwards)."""
    mounted = []

    def make(size: str, name: str = "disk"):
        where = tmp_path / name
        if not _mount(where, size):
            pytest.skip("mount -t tmpfs is not allowed here (the fault switch covers full disks)")
        mounted.append(where)
        return where

    def grow(where, size: str):
        subprocess.run(["mount", "-o", f"remount,size={size}", str(where)], check=True)

    make.grow = grow
    yield make
    for where in mounted:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    f = d / "s.toml"
    f.write_text(CE_1D)
    p = run_cli(["run", f, "--out", d / "out"], timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    return f, json.loads((d / "out" / "summary.json").read_text()), _rows(d / "out")


@pytest.mark.parametrize("size", ["4k", "130k", "150k", "170k"])
def test_full_disk_stops_cleanly_and_resume_finishes(size, disk, reference):
    f, ref_summary, ref_rows = reference
    where = disk(size)
    out = where / "o"
    p = run_cli(["run", f, "--out", out], timeout=600)
    assert p.returncode in (2, 3), p.stderr[-2000:]
    _one_line(p.stderr)
    if p.returncode == 2:  # refused at the start: the output clearly does not fit
        assert "MB free, the run's output needs" in p.stderr
        return
    assert "No space left on device" in p.stderr or "free there" in p.stderr, p.stderr
    assert unreadable(out) == {}
    disk.grow(where, "50m")
    again = ["--resume"] if (out / "checkpoint.npz").is_file() else []
    p = run_cli(["run", f, "--out", out, *again], timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    _same_run(out, ref_summary, ref_rows)


def test_full_disk_of_a_gel_only_level_and_the_de_level(disk, tmp_path):
    """The gel-only writer and the discrete elements' mesh.msh (meshio read back a cut file,
    ValueError; once a segmentation fault) on a disk that fills during the run."""
    from tiny import DE_2D

    for level, text, size in (("en", EN_1D, "100k"), ("de", DE_2D, "150k")):
        f = tmp_path / f"{level}.toml"
        f.write_text(text)
        out = disk(size, level) / "o"
        p = run_cli(["run", f, "--out", out], timeout=600)
        assert p.returncode in (2, 3), (level, p.stderr[-2000:])
        _one_line(p.stderr)
        assert not out.is_dir() or unreadable(out) == {}


@pytest.mark.mpi
def test_full_disk_under_mpirun_ends_both_ranks(disk, reference):
    """mpirun -n 2 on a full disk: both ranks end within the timeout with exit 3 and one
    gelfem line, the files readable; --resume on 2 ranks finishes equal to the serial run."""
    f, ref_summary, ref_rows = reference
    where = disk("160k")
    out = where / "o"
    cmd = [
        "mpirun",
        "-n",
        "2",
        "--oversubscribe",
        PYTHON,
        "-m",
        "gelfem.cli",
        "run",
        str(f),
        "--out",
        str(out),
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=mpi_env(), cwd=ROOT)
    assert p.returncode in (2, 3), p.stderr[-3000:]
    assert "Traceback" not in p.stderr
    assert len([ln for ln in p.stderr.splitlines() if ln.startswith("gelfem:")]) == 1, p.stderr[-3000:]
    if p.returncode == 3:
        assert unreadable(out) == {}
        disk.grow(where, "50m")
        again = ["--resume"] if (out / "checkpoint.npz").is_file() else []
        p = subprocess.run(cmd + again, capture_output=True, text=True, timeout=600, env=mpi_env(), cwd=ROOT)
        assert p.returncode == 0, p.stderr[-3000:]
        _same_run(out, ref_summary, ref_rows)


def test_output_that_clearly_does_not_fit_is_refused_at_the_start(tmp_path, monkeypatch):
    """From the size estimate (fields per step times steps): exit 2 before any mesh, naming
    the space (free space set by the test, not the machine's)."""
    from gelfem import outfile

    f = tmp_path / "s.toml"
    f.write_text(CE_1D)
    monkeypatch.setattr(outfile, "free_bytes", lambda path: 2.0e4)
    rc, _, err = cli("run", f, "--out", tmp_path / "o")
    line = one_error_line(err)
    assert rc == 2 and "0.02 MB free, the run's output needs ~0.1" in line, line
    import gelfem
    from gelfem.scene import SceneError

    with pytest.raises(SceneError, match="out: .* MB free"):
        gelfem.run(f, out=tmp_path / "api")


def test_error_text_names_the_file_and_the_space(tmp_path):
    """(the one line a full disk gives)"""
    import errno

    from gelfem import outfile

    outfile.expect(3.2e6)
    text = outfile.describe(tmp_path / "fields.h5", OSError(errno.ENOSPC, "No space left on device"))
    outfile.expect(None)
    assert text.startswith(f"cannot write {tmp_path / 'fields.h5'}: No space left on device (")
    assert "free there; the run's output needs ~3.2 MB)" in text
