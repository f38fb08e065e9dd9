"""Issue 38 items 2 and 3: one lock for every writer, bad lock files, and output names that
are patterns (per-step VTK pieces) checked before the run like the fixed names."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import gelfem
from gelfem import outdir
from gelfem.scene import SceneError
from hostile import STATISTICAL, cli, one_error_line
from tiny import CEM_1D


@pytest.fixture
def scene(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(STATISTICAL)
    return f


@pytest.fixture
def live_pid():
    """The pid of a live process that is not this one (a sleeping child)."""
    p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    yield p.pid
    p.kill()
    p.wait()


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda lock: lock.mkdir(), "is not gelfem's lock file (a directory or other kind); remove it"),
        (lambda lock: lock.write_text("garbage\n"), "holds 'garbage', not a gelfem run's pid"),
        (lambda lock: lock.write_text(""), "holds '', not a gelfem run's pid"),
    ],
)
def test_a_bad_lock_file_is_one_line_and_exit_2(make, message, scene, tmp_path):
    """(a directory gave an IsADirectoryError traceback; other text was silently taken over)"""
    out = tmp_path / "o"
    out.mkdir()
    make(out / ".gelfem.lock")
    rc, _, err = cli("run", scene, "--out", out)
    assert rc == 2 and message in one_error_line(err)
    with pytest.raises(SceneError, match="out: .*" + message.split(" (")[0].replace("'", ".")):
        gelfem.run(scene, out=out)


@pytest.mark.parametrize("pid", ["99999999999999999999", "4194305", str(2**40)])
def test_a_lock_of_a_pid_that_cannot_exist_is_replaced(pid, scene, tmp_path):
    """(the 20-digit pid gave an OverflowError in outdir._alive)"""
    out = tmp_path / "o"
    out.mkdir()
    (out / ".gelfem.lock").write_text(pid + "\n")
    rc, _, err = cli("run", scene, "--out", out)
    assert rc == 0, err
    assert not (out / ".gelfem.lock").exists()


def test_the_api_takes_the_command_lines_lock(scene, tmp_path, live_pid):
    """gelfem.run(scene, out=D) ran straight through a live command-line run's lock (which
    then died in HDF5); now both refuse a directory another run holds, and the API's own
    lock is there while it runs and gone after."""
    out = tmp_path / "o"
    out.mkdir()
    (out / ".gelfem.lock").write_text(f"{live_pid}\n")
    with pytest.raises(SceneError, match=f"out: .* is in use by pid {live_pid}"):
        gelfem.run(scene, out=out)
    rc, _, err = cli("run", scene, "--out", out)
    assert rc == 2 and f"is in use by pid {live_pid}" in one_error_line(err)
    (out / ".gelfem.lock").unlink()
    seen = []
    real = outdir.OutDir.release

    def release(self):
        seen.append(self.lock is not None and self.lock.read_text().strip() == str(os.getpid()))
        real(self)

    outdir.OutDir.release = release
    try:
        s = gelfem.run(scene, out=out)
    finally:
        outdir.OutDir.release = real
    assert s["swelling_ratio"] > 1 and seen == [True] and not (out / ".gelfem.lock").exists()


@pytest.mark.parametrize(
    "name", ["fields000003.pvtu", "fields_p0_000001.vtu", "fields_from_25_p0_000002.vtu"]
)
def test_a_directory_at_a_per_step_output_name_is_refused(name, tmp_path):
    """(fields000003.pvtu/ gave an IsADirectoryError then an HDF5 error; fields_p0_000001.vtu/
    made the run skip that file silently and exit 0)"""
    f = tmp_path / "s.toml"
    f.write_text(CEM_1D)
    out = tmp_path / "o"
    (out / name).mkdir(parents=True)
    (out / "fields.old").mkdir()  # a user's directory of another name stays allowed
    rc, _, err = cli("run", f, "--out", out)
    assert rc == 2 and f"{out / name} is a directory; the run writes files named" in one_error_line(err)
    with pytest.raises(SceneError, match=f"out: .*{name} is a directory"):
        gelfem.run(f, out=out)
